//! Online skid estimation: an extended Kalman filter over `[x_H, y_H, theta, eta, eta_rate]`
//! whose process model is the Taylor map (eq. 8-9) of the skid-augmented unicycle
//! ([`SkidAugmentedUnicycle`]) under the command the robot applied, and whose measurement is
//! the absolute pose.
//!
//! The skid velocity is the lateral velocity of H (eq. 5). Wheel encoders measure the wheels'
//! rotation and so cannot see it; a heading sensor cannot either. Only an absolute position
//! (a navigation fix, motion capture, GNSS) makes `eta` observable, through the difference
//! between where the model puts the robot and where it is. [`SkidEstimator::update`] therefore
//! needs the position; [`SkidEstimator::update_heading_only`] keeps `eta` at its last estimate
//! and lets its uncertainty grow while no position arrives.
//!
//! The skid is modelled as a random walk with a random-walk rate: `eta` and `eta_rate` each
//! receive white noise, so steps, ramps and slow oscillations of the skid are all tracked. The
//! estimate is limited to the known bound `|eta| <= rho` of seed eq. 5.

use nalgebra::{Matrix3, SMatrix, SVector, Vector3};

use crate::error::{check_finite, check_range, Error};
use crate::model::SkidAugmentedUnicycle;
use crate::output::wrap_angle;
use crate::ring::{Dual, Ring};
use crate::taylor::{check_period, taylor_map_of_order, TaylorMapFn};

type Vector5 = SVector<f64, 5>;
type Matrix5 = SMatrix<f64, 5, 5>;

/// Settings of the skid estimator; every field is validated by [`SkidEstimator::new`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EstimatorSettings {
    /// Sampling period `T` [s].
    pub period: f64,
    /// Truncation order `M` of the process model's Taylor map.
    pub order: usize,
    /// Standard deviation of the absolute position fix, per axis [m].
    pub position_noise: f64,
    /// Standard deviation of the heading measurement [rad].
    pub heading_noise: f64,
    /// How fast the skid itself wanders: spectral density of the noise on `eta`
    /// [m/s / sqrt(s)]. Default 0.02.
    pub eta_noise: f64,
    /// How fast the skid's rate wanders: spectral density of the noise on `eta_rate`
    /// [m/s^2 / sqrt(s)]. Default 0.05.
    pub eta_rate_noise: f64,
    /// Unmodelled motion of the pose (wheel slip along the track, ...): spectral density of
    /// the noise on x and y [m / sqrt(s)]. Default 0.002.
    pub position_process_noise: f64,
    /// Unmodelled turning: spectral density of the noise on the heading [rad / sqrt(s)].
    /// Default 0.002.
    pub heading_process_noise: f64,
    /// The known skid bound `rho` of eq. 5 [m/s]: the estimate stays in `[-rho, rho]`.
    pub rho: f64,
    /// Bound on the estimated skid rate [m/s^2]. Default `rho` per second.
    pub eta_rate_max: f64,
}

impl EstimatorSettings {
    /// Defaults for a sampling period, order, sensor noise and skid bound.
    pub fn new(period: f64, order: usize, position_noise: f64, heading_noise: f64, rho: f64) -> Self {
        Self {
            period,
            order,
            position_noise,
            heading_noise,
            eta_noise: 0.02,
            eta_rate_noise: 0.05,
            position_process_noise: 0.002,
            heading_process_noise: 0.002,
            rho,
            eta_rate_max: rho,
        }
    }

    fn validate(&self) -> Result<(), Error> {
        check_period(self.period)?;
        let positive = |x: f64| x > 0.0;
        let non_negative = |x: f64| x >= 0.0;
        check_range("position_noise", self.position_noise, "position_noise > 0 [m]", positive)?;
        check_range("heading_noise", self.heading_noise, "heading_noise > 0 [rad]", positive)?;
        check_range("eta_noise", self.eta_noise, "eta_noise >= 0", non_negative)?;
        check_range("eta_rate_noise", self.eta_rate_noise, "eta_rate_noise >= 0", non_negative)?;
        check_range(
            "position_process_noise",
            self.position_process_noise,
            "position_process_noise >= 0",
            non_negative,
        )?;
        check_range(
            "heading_process_noise",
            self.heading_process_noise,
            "heading_process_noise >= 0",
            non_negative,
        )?;
        check_range("rho", self.rho, "rho > 0 [m/s] (the skid bound of eq. 5)", positive)?;
        check_range("eta_rate_max", self.eta_rate_max, "eta_rate_max > 0 [m/s^2]", positive)
    }
}

/// The estimate after one measurement.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SkidEstimate {
    /// The filtered pose `[x, y, theta]`.
    pub pose: [f64; 3],
    /// `eta` [m/s].
    pub eta: f64,
    /// `d eta / dt` [m/s^2].
    pub eta_rate: f64,
    /// Standard deviation of `eta` [m/s].
    pub eta_std: f64,
}

/// The extended Kalman filter of the module docs. Allocates nothing after construction.
#[derive(Clone, Debug)]
pub struct SkidEstimator {
    settings: EstimatorSettings,
    phi_dual: TaylorMapFn<SkidAugmentedUnicycle, Dual<5>, 5, 2>,
    process_noise: Matrix5,
    state: Option<Vector5>,
    covariance: Matrix5,
}

impl SkidEstimator {
    /// A filter with validated settings.
    pub fn new(settings: EstimatorSettings) -> Result<Self, Error> {
        settings.validate()?;
        let t = settings.period;
        let (qe, qr) = (settings.eta_noise.powi(2), settings.eta_rate_noise.powi(2));
        let mut q = Matrix5::zeros();
        q[(0, 0)] = settings.position_process_noise.powi(2) * t;
        q[(1, 1)] = q[(0, 0)];
        q[(2, 2)] = settings.heading_process_noise.powi(2) * t;
        // eta <- eta_rate <- white noise, plus white noise on eta (discretised exactly)
        q[(3, 3)] = qe * t + qr * t.powi(3) / 3.0;
        q[(3, 4)] = qr * t * t / 2.0;
        q[(4, 3)] = q[(3, 4)];
        q[(4, 4)] = qr * t;
        Ok(Self {
            settings,
            phi_dual: taylor_map_of_order(settings.order)?,
            process_noise: q,
            state: None,
            covariance: Matrix5::zeros(),
        })
    }

    /// The validated settings.
    pub fn settings(&self) -> &EstimatorSettings {
        &self.settings
    }

    /// Forgets the estimate; the next update starts the filter again.
    pub fn reset(&mut self) {
        self.state = None;
    }

    /// Predicts over the last period with the command the robot `applied` during it (`None` on
    /// the first call), then corrects with the measured `pose` (absolute position and heading).
    pub fn update(&mut self, pose: &[f64; 3], applied: Option<&[f64; 2]>) -> Result<SkidEstimate, Error> {
        self.measure(pose, applied, true)
    }

    /// As [`Self::update`] without a position: only the heading corrects the filter, so the
    /// skid is not observed and keeps its last estimate while its uncertainty grows.
    pub fn update_heading_only(
        &mut self,
        pose: &[f64; 3],
        applied: Option<&[f64; 2]>,
    ) -> Result<SkidEstimate, Error> {
        self.measure(pose, applied, false)
    }

    fn measure(
        &mut self,
        pose: &[f64; 3],
        applied: Option<&[f64; 2]>,
        with_position: bool,
    ) -> Result<SkidEstimate, Error> {
        check_finite("pose", pose)?;
        if let Some(u) = applied {
            check_finite("applied", u)?;
        }
        let s = self.settings;
        let (sp2, sh2) = (s.position_noise.powi(2), s.heading_noise.powi(2));
        let Some(mut z) = self.state else {
            // start at the measurement with no skid, uncertain by the skid bound
            let z0 = Vector5::new(pose[0], pose[1], pose[2], 0.0, 0.0);
            self.covariance = Matrix5::from_diagonal(&Vector5::new(
                sp2,
                sp2,
                sh2,
                s.rho.powi(2),
                s.eta_rate_max.powi(2),
            ));
            self.state = Some(z0);
            return Ok(self.estimate(&z0));
        };
        if let Some(u) = applied {
            self.predict(&mut z, u, with_position);
        }
        let residual = Vector3::new(pose[0] - z[0], pose[1] - z[1], wrap_angle(pose[2] - z[2]));
        let mut h = SMatrix::<f64, 3, 5>::zeros();
        let mut r = Matrix3::zeros();
        h[(2, 2)] = 1.0;
        r[(2, 2)] = sh2;
        let mut residual = residual;
        if with_position {
            h[(0, 0)] = 1.0;
            h[(1, 1)] = 1.0;
            r[(0, 0)] = sp2;
            r[(1, 1)] = sp2;
        } else {
            residual[0] = 0.0;
            residual[1] = 0.0;
            r[(0, 0)] = 1.0;
            r[(1, 1)] = 1.0;
        }
        let p = self.covariance;
        let innovation_covariance = h * p * h.transpose() + r;
        let Some(cholesky) = innovation_covariance.cholesky() else {
            return Err(Error::Inconsistent {
                name: "covariance",
                reason: "the innovation covariance lost positive definiteness".into(),
            });
        };
        let gain = p * h.transpose() * cholesky.inverse();
        z += gain * residual;
        let i_kh = Matrix5::identity() - gain * h;
        // Joseph form: stays symmetric positive definite under rounding
        self.covariance = i_kh * p * i_kh.transpose() + gain * r * gain.transpose();
        z[3] = z[3].clamp(-s.rho, s.rho);
        z[4] = z[4].clamp(-s.eta_rate_max, s.eta_rate_max);
        self.state = Some(z);
        Ok(self.estimate(&z))
    }

    /// `z <- Phi(z, u)`, `P <- F P F^T + Q` with `F` the exact Jacobian of the Taylor map.
    /// Without a position fix the skid and its rate are held (their part of `F` is the
    /// identity on themselves and their noise still grows).
    fn predict(&mut self, z: &mut Vector5, u: &[f64; 2], with_position: bool) {
        let zd: [Dual<5>; 5] = core::array::from_fn(|i| Dual::variable(z[i], i));
        let ud = u.map(Dual::constant);
        let next = (self.phi_dual)(&SkidAugmentedUnicycle, &zd, &ud, Dual::zero(), self.settings.period);
        let mut f = Matrix5::zeros();
        for i in 0..5 {
            for j in 0..5 {
                f[(i, j)] = next[i].eps[j];
            }
        }
        let mut predicted = Vector5::from_fn(|i, _| next[i].re);
        if !with_position {
            predicted[4] = 0.0;
            f[(3, 4)] = 0.0;
            f[(4, 4)] = 0.0;
        }
        *z = predicted;
        self.covariance = f * self.covariance * f.transpose() + self.process_noise;
    }

    fn estimate(&self, z: &Vector5) -> SkidEstimate {
        SkidEstimate {
            pose: [z[0], z[1], z[2]],
            eta: z[3],
            eta_rate: z[4],
            eta_std: self.covariance[(3, 3)].max(0.0).sqrt(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plant::exact_unicycle_step;

    fn settings() -> EstimatorSettings {
        EstimatorSettings::new(0.1, 3, 1e-4, 1e-4, 0.2)
    }

    #[test]
    fn constant_skid_is_found_from_exact_poses() {
        let mut estimator = SkidEstimator::new(settings()).unwrap();
        let (u, eta) = ([0.4, 0.3], 0.05);
        let mut x = [0.0, 0.0, 0.3];
        let mut estimate = estimator.update(&x, None).unwrap();
        for _ in 0..100 {
            x = exact_unicycle_step(&x, &u, eta, 0.1);
            estimate = estimator.update(&x, Some(&u)).unwrap();
        }
        assert!((estimate.eta - eta).abs() < 1e-4, "eta = {}", estimate.eta);
        assert!(estimate.eta_rate.abs() < 1e-3);
    }

    #[test]
    fn skid_is_unobservable_without_a_position() {
        let mut estimator = SkidEstimator::new(settings()).unwrap();
        let u = [0.4, 0.3];
        let mut x = [0.0, 0.0, 0.3];
        estimator.update(&x, None).unwrap();
        let mut estimate = estimator.update(&x, None).unwrap();
        for _ in 0..50 {
            x = exact_unicycle_step(&x, &u, 0.05, 0.1);
            estimate = estimator.update_heading_only(&x, Some(&u)).unwrap();
        }
        assert_eq!(estimate.eta, 0.0, "the heading alone says nothing about eta");
        assert!(estimate.eta_std > 0.1, "its uncertainty grows: {}", estimate.eta_std);
    }

    #[test]
    fn estimate_respects_the_skid_bound() {
        let mut estimator = SkidEstimator::new(EstimatorSettings { rho: 0.02, ..settings() }).unwrap();
        let u = [0.4, 0.0];
        let mut x = [0.0, 0.0, 0.0];
        estimator.update(&x, None).unwrap();
        for _ in 0..50 {
            x = exact_unicycle_step(&x, &u, 0.1, 0.1);
            let estimate = estimator.update(&x, Some(&u)).unwrap();
            assert!(estimate.eta.abs() <= 0.02);
        }
    }

    #[test]
    fn invalid_settings_are_named() {
        let e = SkidEstimator::new(EstimatorSettings { position_noise: 0.0, ..settings() }).unwrap_err();
        assert!(e.to_string().starts_with("position_noise = 0"));
        let e = SkidEstimator::new(EstimatorSettings { rho: -1.0, ..settings() }).unwrap_err();
        assert!(e.to_string().starts_with("rho = -1"));
    }
}
