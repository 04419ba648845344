//! Continuous-time control-affine models with a disturbance (seed eq. 7, 26), and the two built
//! in: the skidding unicycle of eq. 6 and its skid-augmented form used by the estimator.
//!
//! State layout, written down once: the unicycle state is `[x_H, y_H, theta]` (m, m, rad) of
//! the axle midpoint H in the world frame (REP-103: yaw counter-clockwise from world x), the
//! input is `[v, w]` (m/s, rad/s), and the disturbance `eta` (m/s) is the skid velocity of
//! eq. 5: the lateral velocity of H, positive to the robot's right.

use crate::ring::Ring;
use crate::taylor::taylor_coefficients_by_jets;

/// `xdot = f(x) + sum_i g_i(x) u_i + H(x) eta` (seed eq. 7 with the disturbance of eq. 26),
/// with `N` states and `A` inputs.
///
/// The fields are generic over [`Ring`], so one definition gives values, exact Jacobians
/// (dual numbers) and exact Taylor coefficients (jets).
pub trait ControlAffineModel<const N: usize, const A: usize> {
    /// The drift `f(x)` of eq. 7.
    fn drift<R: Ring>(&self, x: &[R; N]) -> [R; N];

    /// The input fields `g_1(x) .. g_A(x)` of eq. 7, one array per input.
    fn input_fields<R: Ring>(&self, x: &[R; N]) -> [[R; N]; A];

    /// The disturbance field `H(x)` of eq. 26.
    fn disturbance_field<R: Ring>(&self, x: &[R; N]) -> [R; N];

    /// `f(x)`, `g_i(x)` and `H(x)` together; a model overrides this to share work between them.
    #[inline]
    fn fields<R: Ring>(&self, x: &[R; N]) -> Fields<R, N, A> {
        Fields { drift: self.drift(x), inputs: self.input_fields(x), disturbance: self.disturbance_field(x) }
    }

    /// The right-hand side `f(x) + sum_i g_i(x) u_i + H(x) eta` of eq. 7 / 26.
    #[inline]
    fn vector_field<R: Ring>(&self, x: &[R; N], u: &[R; A], eta: R) -> [R; N] {
        self.fields(x).combine(u, eta)
    }

    /// The Taylor coefficients `x_l = A^[l](x, u) / l!`, `l = 0 .. K-1`, of the flow under
    /// zero-order hold on `u` and `eta` (eq. 9). The default evaluates the recursion of eq. 9
    /// exactly with jets ([`taylor_coefficients_by_jets`]); a model whose Lie derivatives have a
    /// closed form may return that instead.
    #[inline]
    fn taylor_coefficients<R: Ring, const K: usize>(&self, x: &[R; N], u: &[R; A], eta: R) -> [[R; N]; K]
    where
        Self: Sized,
    {
        taylor_coefficients_by_jets::<Self, R, N, A, K>(self, x, u, eta)
    }
}

/// The three parts of a control-affine field evaluated at one state.
#[derive(Clone, Copy, Debug)]
pub struct Fields<R: Ring, const N: usize, const A: usize> {
    /// `f(x)`.
    pub drift: [R; N],
    /// `g_1(x) .. g_A(x)`.
    pub inputs: [[R; N]; A],
    /// `H(x)`.
    pub disturbance: [R; N],
}

impl<R: Ring, const N: usize, const A: usize> Fields<R, N, A> {
    /// `f + sum_i g_i u_i + H eta`.
    #[inline]
    pub fn combine(&self, u: &[R; A], eta: R) -> [R; N] {
        core::array::from_fn(|i| {
            let mut xdot = self.drift[i] + self.disturbance[i] * eta;
            for (g, &ui) in self.inputs.iter().zip(u) {
                xdot = xdot + g[i] * ui;
            }
            xdot
        })
    }
}

/// The differential-drive robot with skid, seed eq. 6:
/// `xdot = v cos th + eta sin th`, `ydot = v sin th - eta cos th`, `thdot = w`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SkiddingUnicycle;

impl ControlAffineModel<3, 2> for SkiddingUnicycle {
    #[inline]
    fn drift<R: Ring>(&self, _x: &[R; 3]) -> [R; 3] {
        [R::zero(); 3]
    }

    #[inline]
    fn input_fields<R: Ring>(&self, x: &[R; 3]) -> [[R; 3]; 2] {
        let (s, c) = x[2].sin_cos();
        [[c, s, R::zero()], [R::zero(), R::zero(), R::constant(1.0)]]
    }

    #[inline]
    fn disturbance_field<R: Ring>(&self, x: &[R; 3]) -> [R; 3] {
        let (s, c) = x[2].sin_cos();
        [s, -c, R::zero()]
    }

    /// Eq. 6 with one `sin_cos` of the heading for all three parts.
    #[inline]
    fn fields<R: Ring>(&self, x: &[R; 3]) -> Fields<R, 3, 2> {
        let (s, c) = x[2].sin_cos();
        let (o, one) = (R::zero(), R::constant(1.0));
        Fields { drift: [o; 3], inputs: [[c, s, o], [o, o, one]], disturbance: [s, -c, o] }
    }

    /// The closed form of eq. 9 for eq. 6. With `z = x_H + i y_H` and the heading turning at
    /// the constant rate `w`, `zdot = (v - i eta) e^{i th}` and every time derivative multiplies
    /// by `i w`: `A^[l]_z = (v - i eta) (i w)^{l-1} e^{i th}`, `A^[1]_th = w`, `A^[l]_th = 0`
    /// for `l >= 2`. So `x_l = x_{l-1} (i w) / l` for the position, one `sin_cos` in all.
    #[inline]
    fn taylor_coefficients<R: Ring, const K: usize>(&self, x: &[R; 3], u: &[R; 2], eta: R) -> [[R; 3]; K] {
        let mut coefficients = [[R::zero(); 3]; K];
        coefficients[0] = *x;
        if K > 1 {
            let (s, c) = x[2].sin_cos();
            // the velocity of H, (v - i eta) e^{i th}, eq. 6
            let (mut re, mut im) = (u[0] * c + eta * s, u[0] * s - eta * c);
            coefficients[1] = [re, im, u[1]];
            for (l, coefficient) in coefficients.iter_mut().enumerate().skip(2) {
                let turn = u[1].scale(1.0 / l as f64);
                (re, im) = (-(im * turn), re * turn);
                *coefficient = [re, im, R::zero()];
            }
        }
        coefficients
    }
}

/// Eq. 6 driven through wheels that lag: the speeds `v`, `w` the wheels deliver are states,
/// `[x_H, y_H, theta, v, w]` (m, m, rad, m/s, rad/s), and follow the command `u = [u_v, u_w]`
/// with the first-order lag `tau` of the wheels' speed loops:
/// `xdot = v cos th + eta sin th`, `ydot = v sin th - eta cos th`, `thdot = w`,
/// `vdot = (u_v - v) / tau`, `wdot = (u_w - w) / tau`. Control-affine (eq. 7) with the drift
/// `[.., w, -v / tau, -w / tau]` and the input fields `e_4 / tau`, `e_5 / tau`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ActuatedUnicycle {
    /// The wheels' time constant `tau` [s], `> 0`.
    pub tau: f64,
}

impl ControlAffineModel<5, 2> for ActuatedUnicycle {
    #[inline]
    fn drift<R: Ring>(&self, x: &[R; 5]) -> [R; 5] {
        let (s, c) = x[2].sin_cos();
        let rate = -1.0 / self.tau;
        [x[3] * c, x[3] * s, x[4], x[3].scale(rate), x[4].scale(rate)]
    }

    #[inline]
    fn input_fields<R: Ring>(&self, _x: &[R; 5]) -> [[R; 5]; 2] {
        let (o, gain) = (R::zero(), R::constant(1.0 / self.tau));
        [[o, o, o, gain, o], [o, o, o, o, gain]]
    }

    #[inline]
    fn disturbance_field<R: Ring>(&self, x: &[R; 5]) -> [R; 5] {
        let (s, c) = x[2].sin_cos();
        let o = R::zero();
        [s, -c, o, o, o]
    }

    #[inline]
    fn fields<R: Ring>(&self, x: &[R; 5]) -> Fields<R, 5, 2> {
        let (s, c) = x[2].sin_cos();
        let (o, rate, gain) = (R::zero(), -1.0 / self.tau, R::constant(1.0 / self.tau));
        Fields {
            drift: [x[3] * c, x[3] * s, x[4], x[3].scale(rate), x[4].scale(rate)],
            inputs: [[o, o, o, gain, o], [o, o, o, o, gain]],
            disturbance: [s, -c, o, o, o],
        }
    }

    /// The closed form of eq. 9 for the lagged wheels, one `sin_cos` in all. The speeds close
    /// their gap to the held command exponentially: `v_1 = (u_v - v) / tau` and
    /// `v_{l+1} = -v_l / (tau (l + 1))` after, `w` alike; the heading integrates `w`,
    /// `th_{l+1} = w_l / (l + 1)`. With `z = x_H + i y_H`, `zdot = a E` for `a = v - i eta`
    /// and `E = e^{i th}`, whose coefficients follow from `Edot = i thdot E`:
    /// `E_{l+1} = i / (l + 1) sum_{k=0..l} (k + 1) th_{k+1} E_{l-k}`, and
    /// `z_{l+1} = 1 / (l + 1) sum_{k=0..l} a_k E_{l-k}` (Cauchy products).
    #[inline]
    fn taylor_coefficients<R: Ring, const K: usize>(&self, x: &[R; 5], u: &[R; 2], eta: R) -> [[R; 5]; K] {
        let mut coefficients = [[R::zero(); 5]; K];
        coefficients[0] = *x;
        if K == 1 {
            return coefficients;
        }
        self.speed_and_heading_coefficients(&mut coefficients, u);
        // (k + 1) th_{k+1}: the coefficients of thdot
        let heading_rate: [R; K] = core::array::from_fn(|k| {
            if k + 1 < K {
                coefficients[k + 1][2].scale((k + 1) as f64)
            } else {
                R::zero()
            }
        });
        // E = e^{i th} as (re, im) pairs
        let (s, c) = x[2].sin_cos();
        let mut turn = [(R::zero(), R::zero()); K];
        turn[0] = (c, s);
        // one coefficient after another, each a sum of fixed length
        macro_rules! orders {
            ($($known:literal)*) => {
                $( if $known + 1 < K {
                    turn_and_position_coefficient::<R, K, $known>(&mut coefficients, &mut turn, &heading_rate, eta);
                } )*
            };
        }
        orders!(0 1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19);
        coefficients
    }
}

impl ActuatedUnicycle {
    /// The speeds' and the heading's Taylor coefficients (eq. 9 for the lagged wheels):
    /// `v_1 = (u_v - v) / tau`, `v_{l+1} = -v_l / (tau (l + 1))` after, `w` alike, and
    /// `th_{l+1} = w_l / (l + 1)`.
    #[inline]
    fn speed_and_heading_coefficients<R: Ring, const K: usize>(
        &self,
        coefficients: &mut [[R; 5]; K],
        u: &[R; 2],
    ) {
        let gain = 1.0 / self.tau;
        for l in 0..K - 1 {
            let next = 1.0 / (l + 1) as f64;
            let [.., v, w] = coefficients[l];
            // -x y = x (-y): the sign of v_{l+1} goes into the factor
            let (dv, dw, factor) = if l == 0 { (u[0] - v, u[1] - w, gain) } else { (v, w, -(gain * next)) };
            coefficients[l + 1][3] = dv.scale(factor);
            coefficients[l + 1][4] = dw.scale(factor);
            coefficients[l + 1][2] = w.scale(next);
        }
    }

    /// The mean of a wheel speed over `period` [s] that starts at `start` and follows the held
    /// command `target` with the lag `tau`: `target + (start - target) (tau / T) (1 - e^{-T/tau})`.
    pub fn mean_speed(&self, start: f64, target: f64, period: f64) -> f64 {
        target + (start - target) * self.tau / period * (1.0 - (-period / self.tau).exp())
    }

    /// The speed at the end of `period` from `start` towards the held `target`.
    pub fn end_speed(&self, start: f64, target: f64, period: f64) -> f64 {
        target + (start - target) * (-period / self.tau).exp()
    }
}

/// With the coefficients `0 ..= L` of `E = e^{i th}` (`turn`) and of the speeds and heading
/// known, `E_{L+1} = i / (L + 1) sum_{k=0..L} (k + 1) th_{k+1} E_{L-k}` and the position's
/// `z_{L+1} = 1 / (L + 1) (-i eta E_L + sum_{k=0..L} v_k E_{L-k})` (eq. 9, the Cauchy
/// products of [`ActuatedUnicycle`]'s closed form; `heading_rate[k] = (k + 1) th_{k+1}`).
#[inline(always)]
fn turn_and_position_coefficient<R: Ring, const K: usize, const L: usize>(
    coefficients: &mut [[R; 5]; K],
    turn: &mut [(R, R); K],
    heading_rate: &[R; K],
    eta: R,
) {
    let next = 1.0 / (L + 1) as f64;
    let (mut re, mut im) = (R::zero(), R::zero());
    // a_0 = v_0 - i eta, a_k = v_k after: the skid's part of z_{L+1} is -i eta E_L
    let (e_re, e_im) = turn[L];
    let (mut moved_re, mut moved_im) = (eta * e_im, -(eta * e_re));
    for k in 0..=L {
        let (e_re, e_im) = turn[L - k];
        let th = heading_rate[k];
        re = re + th * e_re;
        im = im + th * e_im;
        let v = coefficients[k][3];
        moved_re = moved_re + v * e_re;
        moved_im = moved_im + v * e_im;
    }
    // i (re + i im) = -im + i re
    turn[L + 1] = (im.scale(-next), re.scale(next));
    coefficients[L + 1][0] = moved_re.scale(next);
    coefficients[L + 1][1] = moved_im.scale(next);
}

/// Eq. 6 with the skid velocity and its first two time derivatives as states,
/// `[x_H, y_H, theta, eta, eta_rate, eta_accel]` (m, m, rad, m/s, m/s^2, m/s^3):
/// `etadot = eta_rate`, `eta_ratedot = eta_accel`, `eta_acceldot = 0` between samples. This
/// is the process model of the skid estimator; its Taylor map is the same discretization
/// (eq. 8-9) as the controller's.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SkidAugmentedUnicycle;

impl ControlAffineModel<6, 2> for SkidAugmentedUnicycle {
    #[inline]
    fn drift<R: Ring>(&self, x: &[R; 6]) -> [R; 6] {
        let (s, c) = x[2].sin_cos();
        [x[3] * s, -(x[3] * c), R::zero(), x[4], x[5], R::zero()]
    }

    #[inline]
    fn input_fields<R: Ring>(&self, x: &[R; 6]) -> [[R; 6]; 2] {
        let (s, c) = x[2].sin_cos();
        let o = R::zero();
        [[c, s, o, o, o, o], [o, o, R::constant(1.0), o, o, o]]
    }

    #[inline]
    fn disturbance_field<R: Ring>(&self, _x: &[R; 6]) -> [R; 6] {
        [R::zero(); 6]
    }

    #[inline]
    fn fields<R: Ring>(&self, x: &[R; 6]) -> Fields<R, 6, 2> {
        let (s, c) = x[2].sin_cos();
        let (o, one) = (R::zero(), R::constant(1.0));
        Fields {
            drift: [x[3] * s, -(x[3] * c), o, x[4], x[5], o],
            inputs: [[c, s, o, o, o, o], [o, o, one, o, o, o]],
            disturbance: [o; 6],
        }
    }

    /// The closed form of eq. 9 for this model. With `z = x_H + i y_H`,
    /// `zdot = a(t) E(t)` where `a(t) = v - i (eta + eta_rate t + eta_accel t^2 / 2)` and
    /// `E(t) = e^{i th(t)}` has the coefficients `e^{i th0} (i w)^n / n!`; the coefficients of
    /// `zdot` are the Cauchy product of the two, and `z_l` is coefficient `l - 1` over `l`.
    #[inline]
    fn taylor_coefficients<R: Ring, const K: usize>(&self, x: &[R; 6], u: &[R; 2], _eta: R) -> [[R; 6]; K] {
        let o = R::zero();
        let mut coefficients = [[o; 6]; K];
        coefficients[0] = *x;
        if K == 1 {
            return coefficients;
        }
        let (eta, rate, accel) = (x[3], x[4], x[5]);
        // a(t) = a0 + a1 t + a2 t^2 (complex: re, im)
        let a = [(u[0], -eta), (o, -rate), (o, -(accel.scale(0.5)))];
        let (s, c) = x[2].sin_cos();
        // E_n = e^{i th0} (i w)^n / n!, built up to n = K - 2
        let mut e = [(o, o); K];
        e[0] = (c, s);
        for n in 1..K - 1 {
            let turn = u[1].scale(1.0 / n as f64);
            let (re, im) = e[n - 1];
            e[n] = (-(im * turn), re * turn);
        }
        for (l, coefficient) in coefficients.iter_mut().enumerate().skip(1) {
            let m = l - 1;
            let (mut re, mut im) = (o, o);
            for (j, &(a_re, a_im)) in a.iter().enumerate().take(m.min(2) + 1) {
                let (e_re, e_im) = e[m - j];
                re = re + a_re * e_re - a_im * e_im;
                im = im + a_re * e_im + a_im * e_re;
            }
            let inv = 1.0 / l as f64;
            coefficient[0] = re.scale(inv);
            coefficient[1] = im.scale(inv);
        }
        coefficients[1][2] = u[1];
        coefficients[1][3] = rate;
        coefficients[1][4] = accel;
        if K > 2 {
            coefficients[2][3] = accel.scale(0.5);
        }
        coefficients
    }
}

impl SkidAugmentedUnicycle {
    /// `Phi_T^M` of this model (the same truncated series as its
    /// [`ControlAffineModel::taylor_coefficients`]) with its Jacobian with respect to the
    /// state, in closed form: with `e = e^{i th}`, `P_n = (i w)^n / n!` and
    /// `D_j = sum_{l=j+1..M} T^l / l P_{l-1-j}`, the position moves by
    /// `Delta = e (a0 D0 + a1 D1 + a2 D2)` (`a0 = v - i eta`, `a1 = -i eta_rate`,
    /// `a2 = -i eta_accel / 2`), so `dDelta/dth = i Delta`, `dDelta/deta = -i e D0`,
    /// `dDelta/deta_rate = -i e D1`, `dDelta/deta_accel = -i e D2 / 2`. The skid's own rows are
    /// its Taylor polynomial in `T`. This is what the estimator predicts with, every period.
    pub fn step_with_jacobian(
        &self,
        z: &[f64; 6],
        u: &[f64; 2],
        period: f64,
        order: usize,
    ) -> ([f64; 6], [[f64; 6]; 6]) {
        self.step_with_jacobian_at(z, libm::sincos(z[2]), u, period, order)
    }

    /// [`Self::step_with_jacobian`] with the heading's `(sin, cos)` given (`e` above), for a
    /// caller that has them.
    pub fn step_with_jacobian_at(
        &self,
        z: &[f64; 6],
        (s, c): (f64, f64),
        u: &[f64; 2],
        period: f64,
        order: usize,
    ) -> ([f64; 6], [[f64; 6]; 6]) {
        let (v, w) = (u[0], u[1]);
        let (eta, rate, accel) = (z[3], z[4], z[5]);
        // D_j as complex numbers (re, im)
        let mut d = [(0.0, 0.0); 3];
        let mut t_power = 1.0;
        let mut p = [(0.0f64, 0.0f64); 3]; // P_{l-1}, P_{l-2}, P_{l-3} as l advances
        let mut p_latest = (1.0, 0.0); // P_0
        for l in 1..=order {
            t_power *= period;
            if l > 1 {
                // P_{l-1} = P_{l-2} (i w) / (l - 1)
                let k = w / (l - 1) as f64;
                p_latest = (-p_latest.1 * k, p_latest.0 * k);
            }
            p = [p_latest, p[0], p[1]];
            let weight = t_power / l as f64;
            for (j, dj) in d.iter_mut().enumerate() {
                if l > j {
                    dj.0 += weight * p[j].0;
                    dj.1 += weight * p[j].1;
                }
            }
        }
        let times_e = |(re, im): (f64, f64)| (re * c - im * s, re * s + im * c);
        let times_minus_i = |(re, im): (f64, f64)| (im, -re);
        // a0 D0 + a1 D1 + a2 D2 with a0 = v - i eta, a1 = -i rate, a2 = -i accel / 2
        let sum = (
            v * d[0].0 + eta * d[0].1 + rate * d[1].1 + 0.5 * accel * d[2].1,
            v * d[0].1 - eta * d[0].0 - rate * d[1].0 - 0.5 * accel * d[2].0,
        );
        let delta = times_e(sum);
        let d_eta = times_e(times_minus_i(d[0]));
        let d_rate = times_e(times_minus_i(d[1]));
        let d_accel = times_e(times_minus_i((0.5 * d[2].0, 0.5 * d[2].1)));
        let next_eta = eta + period * rate + if order >= 2 { 0.5 * period * period * accel } else { 0.0 };
        let next =
            [z[0] + delta.0, z[1] + delta.1, z[2] + w * period, next_eta, rate + period * accel, accel];
        let mut jacobian = [[0.0; 6]; 6];
        for (i, row) in jacobian.iter_mut().enumerate() {
            row[i] = 1.0;
        }
        // d Delta / d th = i Delta
        jacobian[0][2] = -delta.1;
        jacobian[1][2] = delta.0;
        for (column, derivative) in [(3, d_eta), (4, d_rate), (5, d_accel)] {
            jacobian[0][column] = derivative.0;
            jacobian[1][column] = derivative.1;
        }
        jacobian[3][4] = period;
        jacobian[3][5] = if order >= 2 { 0.5 * period * period } else { 0.0 };
        jacobian[4][5] = period;
        (next, jacobian)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A model that keeps the trait's provided `fields`, to check the specialised one.
    struct GenericUnicycle;
    impl ControlAffineModel<3, 2> for GenericUnicycle {
        fn drift<R: Ring>(&self, x: &[R; 3]) -> [R; 3] {
            SkiddingUnicycle.drift(x)
        }
        fn input_fields<R: Ring>(&self, x: &[R; 3]) -> [[R; 3]; 2] {
            SkiddingUnicycle.input_fields(x)
        }
        fn disturbance_field<R: Ring>(&self, x: &[R; 3]) -> [R; 3] {
            SkiddingUnicycle.disturbance_field(x)
        }
    }

    #[test]
    fn eq6_specialised_field_equals_the_control_affine_sum() {
        let x = [0.3, -1.2, 2.1];
        let u = [0.7, -0.4];
        let fast = SkiddingUnicycle.vector_field(&x, &u, 0.05);
        let generic = GenericUnicycle.vector_field(&x, &u, 0.05);
        for i in 0..3 {
            assert!((fast[i] - generic[i]).abs() < 1e-15);
        }
    }

    #[test]
    fn eq5_constraint_violation_equals_eta() {
        // xdot sin th - ydot cos th = eta (eq. 5)
        let th: f64 = 0.8;
        let d = SkiddingUnicycle.vector_field(&[0.0, 0.0, th], &[0.5, 0.2], 0.07);
        assert!((d[0] * th.sin() - d[1] * th.cos() - 0.07).abs() < 1e-15);
    }

    #[test]
    fn augmented_model_reduces_to_eq6() {
        let x6 = [0.3, -1.2, 2.1, 0.05, 0.0, 0.0];
        let d6 = SkidAugmentedUnicycle.vector_field(&x6, &[0.7, -0.4], 0.0);
        let d3 = SkiddingUnicycle.vector_field(&[0.3, -1.2, 2.1], &[0.7, -0.4], 0.05);
        for i in 0..3 {
            assert!((d6[i] - d3[i]).abs() < 1e-15);
        }
    }
}
