//! The simulated robot ("plant"): the continuous model integrated accurately, never the
//! controller's own Taylor map (docs/scenarios.md: the plant is never the controller's model).

use crate::error::{check_finite, Error};
use crate::model::{ActuatedUnicycle, ControlAffineModel};
use crate::taylor::check_period;

/// The exact solution of seed eq. 6 over `period` [s] with `u = [v, w]` and `eta` constant.
///
/// With `z = x + i y`: `z(T) = z0 + (v - i eta) e^{i th0} (e^{i w T} - 1) / (i w)`, written as a
/// chord of length `T sinc(w T / 2)` along the mean heading `th0 + w T / 2`, which is regular
/// at `w = 0`.
pub fn exact_unicycle_step(x: &[f64; 3], u: &[f64; 2], eta: f64, period: f64) -> [f64; 3] {
    let half_turn = 0.5 * u[1] * period;
    let chord = period * sinc(half_turn);
    let (s, c) = libm::sincos(x[2] + half_turn);
    [x[0] + chord * (u[0] * c + eta * s), x[1] + chord * (u[0] * s - eta * c), x[2] + u[1] * period]
}

/// `sin(a) / a`, with its series near zero.
fn sinc(a: f64) -> f64 {
    if a.abs() < 1e-4 {
        1.0 - a * a / 6.0
    } else {
        a.sin() / a
    }
}

/// The checks of one period's arguments: a valid `period`, finite `x`, `u` and `eta_samples`,
/// and `2 n + 1 >= 3` samples of `eta` (every half substep of `n` RK4 substeps).
pub fn check_period_arguments(x: &[f64], u: &[f64], eta_samples: &[f64], period: f64) -> Result<(), Error> {
    check_period(period)?;
    check_finite("state", x)?;
    check_finite("control", u)?;
    check_finite("eta_samples", eta_samples)?;
    if eta_samples.len() < 3 || eta_samples.len() % 2 == 0 {
        return Err(Error::Inconsistent {
            name: "eta_samples",
            reason: format!(
                "has {} entries: expected 2 n + 1 >= 3 (eta at every half substep)",
                eta_samples.len()
            ),
        });
    }
    Ok(())
}

/// One sampling period of the plant: the model integrated by classical fourth-order
/// Runge-Kutta over `n` equal substeps, with the input held (ZOH) and the disturbance
/// evaluated continuously.
///
/// `eta_samples[j]` is `eta(t_k + j h / 2)` for `j = 0..=2n`, `h = period / n`: every
/// time at which RK4 evaluates the field. Its length `2n + 1` sets `n`.
pub fn rk4_period<M, const N: usize, const A: usize>(
    model: &M,
    x: &[f64; N],
    u: &[f64; A],
    eta_samples: &[f64],
    period: f64,
) -> Result<[f64; N], Error>
where
    M: ControlAffineModel<N, A>,
{
    check_period_arguments(x, u, eta_samples, period)?;
    let substeps = (eta_samples.len() - 1) / 2;
    let h = period / substeps as f64;
    let mut state = *x;
    for step in 0..substeps {
        let (eta0, eta_mid, eta1) =
            (eta_samples[2 * step], eta_samples[2 * step + 1], eta_samples[2 * step + 2]);
        let k1 = model.vector_field(&state, u, eta0);
        let k2 = model.vector_field(&offset(&state, &k1, 0.5 * h), u, eta_mid);
        let k3 = model.vector_field(&offset(&state, &k2, 0.5 * h), u, eta_mid);
        let k4 = model.vector_field(&offset(&state, &k3, h), u, eta1);
        for i in 0..N {
            state[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
    }
    Ok(state)
}

/// What [`lagged_period`] returns: the pose, the wheels' speeds at the period's end and their
/// means over it.
pub type LaggedPeriod = ([f64; 3], [f64; 2], [f64; 2]);

/// One sampling period of a robot whose wheels lag ([`ActuatedUnicycle`]): the pose and the
/// wheels' speeds `[v, w]` at the period's start, the held command, `eta` as for
/// [`rk4_period`]. Returns the pose and the wheels' speeds at its end, and the mean wheel speeds
/// over it (what wheel encoders measure), exact for the lag.
pub fn lagged_period(
    pose: &[f64; 3],
    wheels: &[f64; 2],
    command: &[f64; 2],
    eta_samples: &[f64],
    period: f64,
    wheel_time_constant: f64,
) -> Result<LaggedPeriod, Error> {
    check_finite("wheels", wheels)?;
    if !(wheel_time_constant.is_finite() && wheel_time_constant > 0.0) {
        return Err(Error::OutOfRange {
            name: "wheel_time_constant",
            value: wheel_time_constant,
            expected: "a time constant > 0 [s]",
        });
    }
    let model = ActuatedUnicycle { tau: wheel_time_constant };
    let state = [pose[0], pose[1], pose[2], wheels[0], wheels[1]];
    let next = rk4_period(&model, &state, command, eta_samples, period)?;
    let mean = core::array::from_fn(|i| model.mean_speed(wheels[i], command[i], period));
    Ok(([next[0], next[1], next[2]], [next[3], next[4]], mean))
}

/// `x + h k`.
#[inline]
fn offset<const N: usize>(x: &[f64; N], k: &[f64; N], h: f64) -> [f64; N] {
    core::array::from_fn(|i| x[i] + h * k[i])
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::SkiddingUnicycle;

    #[test]
    fn rk4_with_constant_eta_converges_to_the_exact_solution_at_fourth_order() {
        let (x, u, eta, t) = ([0.2, -0.3, 0.7], [0.6, 1.9], 0.04, 0.1);
        let exact = exact_unicycle_step(&x, &u, eta, t);
        let error = |substeps: usize| {
            let samples = vec![eta; 2 * substeps + 1];
            let rk4 = rk4_period(&SkiddingUnicycle, &x, &u, &samples, t).unwrap();
            (0..3).map(|i| (rk4[i] - exact[i]).abs()).fold(0.0, f64::max)
        };
        let (coarse, fine) = (error(5), error(10));
        assert!(coarse < 1e-10, "5 substeps: {coarse}");
        // halving h divides the error by about 2^4
        assert!(fine < coarse / 12.0, "5 -> 10 substeps: {coarse} -> {fine}");
    }

    #[test]
    fn exact_step_is_regular_at_zero_turn_rate() {
        let x = [1.0, 2.0, 0.3];
        let straight = exact_unicycle_step(&x, &[0.5, 0.0], 0.0, 0.1);
        assert!((straight[0] - (1.0 + 0.05 * 0.3f64.cos())).abs() < 1e-15);
        assert!((straight[1] - (2.0 + 0.05 * 0.3f64.sin())).abs() < 1e-15);
        let nearly = exact_unicycle_step(&x, &[0.5, 1e-9], 0.0, 0.1);
        assert!((nearly[0] - straight[0]).abs() < 1e-12);
    }

    #[test]
    fn time_varying_eta_is_integrated_not_held() {
        // eta ramps 0 -> 0.1 over the period on a robot at rest heading 0: the lateral
        // displacement is -integral(eta) = -0.1 * T / 2.
        let n = 20;
        let samples: Vec<f64> = (0..=2 * n).map(|j| 0.1 * j as f64 / (2 * n) as f64).collect();
        let end = rk4_period(&SkiddingUnicycle, &[0.0; 3], &[0.0, 0.0], &samples, 0.1).unwrap();
        assert!((end[1] + 0.005).abs() < 1e-15);
    }

    #[test]
    fn lagged_wheels_approach_the_command_and_their_mean_is_what_the_pose_shows() {
        // from rest, a straight command of 0.4 m/s through a 50 ms lag, no turn, no skid
        let samples = vec![0.0; 41];
        let (pose, wheels, mean) =
            lagged_period(&[0.0; 3], &[0.0, 0.0], &[0.4, 0.0], &samples, 0.1, 0.05).unwrap();
        let expected_end = 0.4 * (1.0 - (-2.0f64).exp());
        // RK4 over 20 substeps of h = tau / 10: fourth order, about 1e-6 of the speed
        assert!((wheels[0] - expected_end).abs() < 1e-5, "{wheels:?}");
        // the distance run is the mean speed times the period
        assert!((pose[0] - mean[0] * 0.1).abs() < 1e-6, "{pose:?} {mean:?}");
        assert!(mean[0] < wheels[0] && mean[0] > 0.0);
        let e = lagged_period(&[0.0; 3], &[0.0; 2], &[0.4, 0.0], &samples, 0.1, 0.0).unwrap_err();
        assert!(e.to_string().starts_with("wheel_time_constant = 0"));
    }

    #[test]
    fn bad_sample_count_is_explained() {
        let e = rk4_period(&SkiddingUnicycle, &[0.0; 3], &[0.0; 2], &[0.0; 4], 0.1).unwrap_err();
        assert!(e.to_string().starts_with("eta_samples: has 4 entries"));
    }
}
