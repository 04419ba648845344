//! Online skid estimation: an extended Kalman filter over
//! `[x_H, y_H, theta, eta, eta_rate, eta_accel]` whose process model is the Taylor map
//! (eq. 8-9) of the skid-augmented unicycle ([`SkidAugmentedUnicycle`]) under the command the
//! robot applied (or its measured odometry), and whose measurement is the absolute pose.
//!
//! The skid velocity is the lateral velocity of H (eq. 5). Wheel encoders measure the wheels'
//! rotation and so cannot see it; a heading sensor cannot either. Only an absolute position
//! (a navigation fix, motion capture, GNSS) makes `eta` observable, through the difference
//! between where the model puts the robot and where it is. [`SkidEstimator::update`] therefore
//! needs the position; [`SkidEstimator::update_heading_only`] keeps `eta` at its last estimate
//! and lets its uncertainty grow while no position arrives.
//!
//! The skid is modelled as a smooth signal: `eta` with its rate and acceleration, driven by
//! white noise on the acceleration's rate (jerk), plus white noise on `eta` and on its rate so
//! that steps and kinks are followed too. A model of second order follows a skid that rises
//! and falls (with the path's curvature, with the floor) with little lag even when noisy fixes
//! call for long averaging. The estimate is limited to the known bound `|eta| <= rho` of
//! seed eq. 5.
//!
//! The odometry's speed may be off by a scale (soft tyres roll on a smaller radius, wheels
//! creep): the robot moves `(1 + s) v` for an odometry speed `v`. The filter carries `s` as a
//! slow random walk, bounded by [`ODOMETRY_SCALE_MAX`], and predicts with the scaled speed;
//! with an IMU the yaw rate comes from the gyro, the speed still from the scaled odometry.
//! The position fixes make `s` observable along the track, the skid across it.

mod covariance;

use nalgebra::{SMatrix, SVector};

use self::covariance::{joseph, propagate, scale_pose_and_scale, Covariance, Keep, ProcessNoise, Transition};
use crate::consistency::{Consistency, Reliance, SKID_BANDWIDTH, SKID_BANDWIDTH_WITH_IMU};
use crate::error::{check_finite, Error};
use crate::model::SkidAugmentedUnicycle;
use crate::noise_floor::{LearnedNoise, NoiseFloor};
use crate::output::wrap_angle;

/// The position noise assumed until enough fixes have shown theirs [m].
pub const PRIOR_POSITION_NOISE: f64 = 0.002;
/// The heading noise assumed until enough headings have shown theirs [rad] (0.2 deg).
pub const PRIOR_HEADING_NOISE: f64 = 0.2 * core::f64::consts::PI / 180.0;
/// An innovation this far off (normalised, squared) scales the pose's covariance up until it
/// is not: the filter then follows the measurement rather than a model the robot has left.
pub const FADING_NIS: f64 = 20.0;
/// Fixes far off the model (NIS above [`FADING_NIS`]) for this long in a row mean the skid
/// itself has changed beyond its model (a step, a new floor), not a slide (a start from rest
/// on friction 0.1 slides for up to 2 s): the skid's covariance is set back to its prior, and
/// the filter acquires the new skid [s].
pub const REACQUIRE_S: f64 = 3.0;
/// The least position noise the filter assumes [m].
pub const MIN_POSITION_NOISE: f64 = 1e-6;
/// The least heading noise the filter assumes [rad].
pub const MIN_HEADING_NOISE: f64 = 1e-6;

/// Number of filter states: the pose, the skid and its two derivatives, the scale error of
/// the odometry's speed, and the biases of an IMU's gyro and lateral accelerometer (frozen at
/// zero, with no uncertainty, without an IMU).
const STATES: usize = 9;
/// The state of the odometry's scale error: the robot moves `(1 + s) v` for an odometry `v`
/// (soft tyres roll on a smaller radius; a wheel that creeps).
const ODOMETRY_SCALE: usize = 6;
/// The state of the gyro's bias [rad/s].
const GYRO_BIAS: usize = 7;
/// The state of the lateral accelerometer's bias [m/s^2].
const ACCEL_BIAS: usize = 8;
/// The states that carry the filter while the IMU's biases are uncoupled ([`covariance`]):
/// the pose, the skid's chain and the odometry's scale error.
const UNCOUPLED: usize = 7;
/// The largest scale error of the odometry the filter allows (a wheel spinning beyond it is
/// not a scale error: the consistency monitor sees it).
pub const ODOMETRY_SCALE_MAX: f64 = 0.2;
/// The initial standard deviation of the odometry's scale error.
pub const ODOMETRY_SCALE_PRIOR: f64 = 0.04;
/// How fast the odometry's scale error may drift [1 / sqrt(s)].
pub const ODOMETRY_SCALE_WALK: f64 = 0.01;
type StateVector = SVector<f64, STATES>;

/// The means over the last period of an IMU at H (DU ROBO protocol 1.1, docs/protocol.md):
/// the yaw rate and the body-frame acceleration of H, gravity removed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ImuSample {
    /// Yaw rate, counter-clockwise positive [rad/s].
    pub gyro_z: f64,
    /// Acceleration forward and to the left [m/s^2].
    pub accel: [f64; 2],
}

/// What the filter assumes of an IMU.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ImuNoise {
    /// Standard deviation of the gyro's window mean [rad/s].
    pub gyro_noise: f64,
    /// Standard deviation of the accelerometer's window mean [m/s^2].
    pub accel_noise: f64,
    /// Random walk of the gyro's bias [rad/s / sqrt(s)].
    pub gyro_bias_walk: f64,
    /// Random walk of the accelerometer's bias [m/s^2 / sqrt(s)].
    pub accel_bias_walk: f64,
    /// The largest bias expected of the gyro [rad/s] (its initial standard deviation).
    pub gyro_bias_max: f64,
    /// The largest bias expected of the accelerometer [m/s^2].
    pub accel_bias_max: f64,
    /// The skid's jerk density for a period whose sample is fused, in place of
    /// [`EstimatorSettings::eta_jerk_noise`] [m/s^3 / sqrt(s)].
    pub eta_jerk_noise: f64,
}

/// The skid chain's block of the process noise over one period: `eta <- eta_rate <- eta_accel
/// <- white jerk` of density `eta_jerk_noise`, discretised exactly, with the white noise of
/// `eta_rate_noise` on the rate (through `eta`) and of `eta_noise` on `eta` itself.
fn skid_process_noise(settings: &EstimatorSettings, eta_jerk_noise: f64) -> [[f64; 3]; 3] {
    let t = settings.period;
    let qj = eta_jerk_noise.powi(2);
    let jerk = [
        [t.powi(5) / 20.0, t.powi(4) / 8.0, t.powi(3) / 6.0],
        [t.powi(4) / 8.0, t.powi(3) / 3.0, t.powi(2) / 2.0],
        [t.powi(3) / 6.0, t.powi(2) / 2.0, t],
    ];
    let mut q = jerk.map(|row| row.map(|value| qj * value));
    let qr = settings.eta_rate_noise.powi(2);
    q[0][0] += qr * t.powi(3) / 3.0 + settings.eta_noise.powi(2) * t;
    q[0][1] += qr * t * t / 2.0;
    q[1][0] += qr * t * t / 2.0;
    q[1][1] += qr * t;
    q
}

/// Settings of the skid estimator, derived from validated
/// [`crate::settings::ControllerSettings`] (which owns their defaults and ranges).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EstimatorSettings {
    /// Sampling period `T` [s].
    pub period: f64,
    /// Truncation order `M` of the process model's Taylor map.
    pub order: usize,
    /// Standard deviation of the absolute position fix, per axis [m]; `None`: learned online
    /// ([`crate::noise_floor`]).
    pub position_noise: Option<f64>,
    /// Standard deviation of the heading measurement [rad]; `None`: learned online.
    pub heading_noise: Option<f64>,
    /// Steps in the skid: spectral density of the white noise on `eta` [m/s / sqrt(s)].
    pub eta_noise: f64,
    /// Kinks in the skid: spectral density of the white noise on `eta_rate`
    /// [m/s^2 / sqrt(s)].
    pub eta_rate_noise: f64,
    /// Smooth change of the skid: spectral density of the white noise on `eta_accel`
    /// [m/s^3 / sqrt(s)].
    pub eta_jerk_noise: f64,
    /// The least unmodelled motion of the position: spectral density of the noise on it
    /// across the track, and its floor along the track [m / sqrt(s)]; along the track the
    /// odometry's learned slip adds to it ([`crate::noise_floor`]).
    pub position_process_noise: f64,
    /// The least unmodelled turning: spectral density of the noise on the heading
    /// [rad / sqrt(s)], to which the odometry's learned yaw shortfall adds.
    pub heading_process_noise: f64,
    /// The known skid bound `rho` of eq. 5 [m/s]: the estimate stays in `[-rho, rho]`.
    pub rho: f64,
    /// Bound on the estimated skid rate [m/s^2].
    pub eta_rate_max: f64,
    /// The IMU, when one is to be used.
    pub imu: Option<ImuNoise>,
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
    /// Normalised innovation squared of this sample's correction (0 on the first).
    pub nis: f64,
    /// What the consistency monitor allows the law ([`crate::consistency`]).
    pub reliance: Reliance,
    /// The measurement noise the filter used: position [m], heading [rad].
    pub measurement_noise: [f64; 2],
    /// The odometry's speed scale error `s`: the robot moved `(1 + s) v` for an odometry `v`.
    pub odometry_scale: f64,
}

/// The extended Kalman filter of the module docs. Allocates nothing after construction.
#[derive(Clone, Debug)]
pub struct SkidEstimator {
    settings: EstimatorSettings,
    /// The process noise of the skid's chain and of the biases, the same every period (its
    /// pose block is zero).
    constant_process_noise: ProcessNoise,
    /// The same for a period whose IMU sample is fused (the skid's jerk density of
    /// [`ImuNoise::eta_jerk_noise`]).
    constant_process_noise_with_imu: ProcessNoise,
    noise_floor: NoiseFloor,
    consistency: Consistency,
    state: Option<StateVector>,
    covariance: Covariance,
    /// Whether an IMU sample has coupled the biases to the rest since the filter started: until
    /// then only the first [`UNCOUPLED`] states are in play.
    biases_coupled: bool,
    /// The noise learned at the last sample.
    learned: LearnedNoise,
    reliance: Reliance,
    /// Fixes in a row whose NIS exceeded [`FADING_NIS`].
    inconsistent_fixes: u32,
}

impl SkidEstimator {
    /// A filter with settings from validated [`crate::settings::ControllerSettings`].
    pub fn new(settings: EstimatorSettings) -> Self {
        let t = settings.period;
        let mut q = ProcessNoise {
            skid: skid_process_noise(&settings, settings.eta_jerk_noise),
            scale: ODOMETRY_SCALE_WALK.powi(2) * t,
            ..ProcessNoise::default()
        };
        if let Some(imu) = settings.imu {
            q.biases = [imu.gyro_bias_walk.powi(2) * t, imu.accel_bias_walk.powi(2) * t];
        }
        let q_with_imu = settings
            .imu
            .map_or(q, |imu| ProcessNoise { skid: skid_process_noise(&settings, imu.eta_jerk_noise), ..q });
        let noise_floor = NoiseFloor::new(
            settings.position_noise.unwrap_or(PRIOR_POSITION_NOISE),
            settings.heading_noise.unwrap_or(PRIOR_HEADING_NOISE),
        );
        Self {
            settings,
            constant_process_noise: q,
            constant_process_noise_with_imu: q_with_imu,
            noise_floor,
            consistency: Consistency::new(settings.rho, settings.period),
            state: None,
            covariance: [[0.0; STATES]; STATES],
            biases_coupled: false,
            learned: noise_floor.learned(),
            reliance: Reliance::default(),
            inconsistent_fixes: 0,
        }
    }

    /// The validated settings.
    pub fn settings(&self) -> &EstimatorSettings {
        &self.settings
    }

    /// Forgets the estimate and what was learned; the next update starts the filter again.
    pub fn reset(&mut self) {
        self.state = None;
        self.noise_floor.reset();
        self.consistency = Consistency::new(self.settings.rho, self.settings.period);
        self.learned = self.noise_floor.learned();
        self.reliance = Reliance::default();
        self.inconsistent_fixes = 0;
    }

    /// Predicts over the last period with the motion `moved` (`[v, w]`, `None` on the first
    /// call), then corrects with the measured `pose` (absolute position and heading) and, with
    /// an IMU configured, its `imu` sample of the period.
    pub fn update(
        &mut self,
        pose: &[f64; 3],
        moved: Option<&[f64; 2]>,
        imu: Option<&ImuSample>,
    ) -> Result<SkidEstimate, Error> {
        self.measure(pose, moved, imu, true)
    }

    /// As [`Self::update`] without a position: only the heading corrects the filter, so the
    /// skid is not observed and keeps its last estimate while its uncertainty grows.
    pub fn update_heading_only(
        &mut self,
        pose: &[f64; 3],
        moved: Option<&[f64; 2]>,
        imu: Option<&ImuSample>,
    ) -> Result<SkidEstimate, Error> {
        self.measure(pose, moved, imu, false)
    }

    fn measure(
        &mut self,
        pose: &[f64; 3],
        moved: Option<&[f64; 2]>,
        imu: Option<&ImuSample>,
        with_position: bool,
    ) -> Result<SkidEstimate, Error> {
        check_finite("pose", pose)?;
        if let Some(u) = moved {
            check_finite("odometry", u)?;
        }
        if let Some(sample) = imu {
            check_finite("imu", &[sample.gyro_z, sample.accel[0], sample.accel[1]])?;
        }
        let s = self.settings;
        // with an IMU the gyro, less its estimated bias, is the yaw rate the robot turned at
        let imu = imu.filter(|_| s.imu.is_some());
        let (bias, scale) = self.state.map_or((0.0, 0.0), |z| (z[GYRO_BIAS], z[ODOMETRY_SCALE]));
        let turned = match (moved, imu) {
            (Some(u), Some(sample)) => Some([u[0] * (1.0 + scale), sample.gyro_z - bias]),
            (Some(u), None) => Some([u[0] * (1.0 + scale), u[1]]),
            (None, _) => None,
        };
        let applied = turned.as_ref();
        if with_position {
            self.learned = self.noise_floor.observe(pose, applied, s.period);
        }
        let position_noise = s.position_noise.unwrap_or(self.learned.position).max(MIN_POSITION_NOISE);
        let heading_noise = s.heading_noise.unwrap_or(self.learned.heading).max(MIN_HEADING_NOISE);
        let (sp2, sh2) = (position_noise.powi(2), heading_noise.powi(2));
        let Some(mut z) = self.state else {
            // start at the measurement with no skid, uncertain by the skid bound
            let mut z0 = StateVector::zeros();
            z0[0] = pose[0];
            z0[1] = pose[1];
            z0[2] = pose[2];
            let mut p0 = [0.0; STATES];
            p0[0] = sp2;
            p0[1] = sp2;
            p0[2] = sh2;
            p0[3] = s.rho.powi(2);
            p0[4] = s.eta_rate_max.powi(2);
            p0[5] = s.eta_rate_max.powi(2);
            p0[ODOMETRY_SCALE] = ODOMETRY_SCALE_PRIOR.powi(2);
            if let Some(noise) = s.imu {
                p0[GYRO_BIAS] = noise.gyro_bias_max.powi(2);
                p0[ACCEL_BIAS] = noise.accel_bias_max.powi(2);
            }
            self.covariance =
                core::array::from_fn(|i| core::array::from_fn(|j| if i == j { p0[i] } else { 0.0 }));
            self.biases_coupled = false;
            self.state = Some(z0);
            return Ok(self.estimate(&z0, 0.0, [position_noise, heading_noise]));
        };
        if let (Some(u), Some(odometry)) = (applied, moved) {
            self.predict(&mut z, u, odometry[0], imu.is_some(), with_position, [sp2, sh2]);
        }
        let heading_residual = wrap_angle(pose[2] - z[2]);
        let nis = if with_position {
            let residual = [pose[0] - z[0], pose[1] - z[1], heading_residual];
            self.correct::<3>(&mut z, [0, 1, 2], residual, [sp2, sp2, sh2])?
        } else {
            self.correct::<1>(&mut z, [2], [heading_residual], [sh2])?
        };
        if let (Some(sample), Some(noise), Some(u)) = (imu, s.imu, applied) {
            self.correct_lateral_acceleration(&mut z, sample, u, &noise)?;
        }
        z[3] = z[3].clamp(-s.rho, s.rho);
        z[4] = z[4].clamp(-s.eta_rate_max, s.eta_rate_max);
        z[ODOMETRY_SCALE] = z[ODOMETRY_SCALE].clamp(-ODOMETRY_SCALE_MAX, ODOMETRY_SCALE_MAX);
        if with_position {
            let (nis, bandwidth) = match (imu, s.imu, moved) {
                (Some(sample), Some(noise), Some(odometry)) => {
                    (nis + self.yaw_shortfall_nis(sample, odometry, &noise, sh2), SKID_BANDWIDTH_WITH_IMU)
                }
                _ => (nis, SKID_BANDWIDTH),
            };
            self.reliance = self.consistency.update(nis, z[3], z[4], self.covariance[3][3], bandwidth);
            self.reacquire_if_lost(nis);
        }
        self.state = Some(z);
        Ok(self.estimate(&z, nis, [position_noise, heading_noise]))
    }

    /// The squared yaw shortfall of the wheels against the gyro, normalised: `d^2 / V` with
    /// `d = (w_odometry - (gyro_z - b_g)) T` the heading by which the odometry's turn missed
    /// the gyro's over the period, and `V = sigma_h^2 + P_theta + (sigma_g^2 + P_bg) T^2` its
    /// variance when the wheels do not slip. Without an IMU the heading fix shows the odometry's
    /// yaw error in the NIS; with one the filter turns by the gyro, so that a slide, a wheel
    /// spin or a contact's wind-up fits the model, and the consistency monitor hears of it
    /// only through this term (on MuJoCo robots drawn at random, fusing the IMU without it lost
    /// 12 of 400 paths that ignoring the skid held, with it one; docs/imu.md).
    fn yaw_shortfall_nis(&self, sample: &ImuSample, odometry: &[f64; 2], noise: &ImuNoise, sh2: f64) -> f64 {
        let period = self.settings.period;
        let gyro_rate = sample.gyro_z - self.state.map_or(0.0, |z| z[GYRO_BIAS]);
        let shortfall = (odometry[1] - gyro_rate) * period;
        let gyro_variance = noise.gyro_noise.powi(2) + self.covariance[GYRO_BIAS][GYRO_BIAS];
        let variance = sh2 + self.covariance[2][2] + gyro_variance * period * period;
        shortfall * shortfall / variance
    }

    /// Counts the fixes in a row far off the model; after [`REACQUIRE_S`] of them the skid's
    /// rows and columns of `P` become its prior, `diag(rho^2, r^2, r^2)`: fading keeps the
    /// skid's own uncertainty through a slide, and after a step of the skid that certainty
    /// would hold the estimate off the new value for good.
    fn reacquire_if_lost(&mut self, nis: f64) {
        let s = self.settings;
        self.inconsistent_fixes = if nis > FADING_NIS { self.inconsistent_fixes + 1 } else { 0 };
        let needed = (REACQUIRE_S / s.period).round().max(1.0) as u32;
        if self.inconsistent_fixes < needed {
            return;
        }
        self.inconsistent_fixes = 0;
        for i in 3..6 {
            for j in 0..STATES {
                self.covariance[i][j] = 0.0;
                self.covariance[j][i] = 0.0;
            }
        }
        self.covariance[3][3] = s.rho.powi(2);
        self.covariance[4][4] = s.eta_rate_max.powi(2);
        self.covariance[5][5] = s.eta_rate_max.powi(2);
    }

    /// The Kalman correction for measurements of the states `rows` with `residual` and noise
    /// variances `variance`: `K = P H^T S^-1`, `z += K r`, `P = (I - K H) P (I - K H)^T +
    /// K R K^T` (Joseph's form), over the states in play ([`covariance`]).
    /// Returns the normalised innovation squared `r^T S^-1 r`.
    fn correct<const M: usize>(
        &mut self,
        z: &mut StateVector,
        rows: [usize; M],
        residual: [f64; M],
        variance: [f64; M],
    ) -> Result<f64, Error> {
        if self.biases_coupled {
            self.correct_states::<STATES, M>(z, rows, residual, variance)
        } else {
            self.correct_states::<UNCOUPLED, M>(z, rows, residual, variance)
        }
    }

    /// [`Self::correct`] over the first `N` states.
    fn correct_states<const N: usize, const M: usize>(
        &mut self,
        z: &mut StateVector,
        rows: [usize; M],
        residual: [f64; M],
        variance: [f64; M],
    ) -> Result<f64, Error> {
        let residual = SVector::<f64, M>::from(residual);
        let (cholesky, nis) = self.innovation(&rows, &residual, &variance)?;
        // data far off the model: the pose re-acquires the measurement (its covariance, and its
        // correlation with the skid, scaled up), the skid keeps its own uncertainty; so does
        // the odometry's scale error, scaled with the pose, so that a scale a wheel spin has
        // pushed off re-acquires as quickly once the data fit again
        let cholesky = if nis > FADING_NIS {
            scale_pose_and_scale(&mut self.covariance, (nis / FADING_NIS).sqrt());
            self.innovation(&rows, &residual, &variance)?.0
        } else {
            cholesky
        };
        let p = &self.covariance;
        // P H^T: the measured columns of P; K = P H^T S^-1 by a solve with S's factor, not its
        // inverse, which loses digits when a correction cancels most of P
        let p_ht = SMatrix::<f64, N, M>::from_fn(|i, j| p[i][rows[j]]);
        let gain = cholesky.solve(&p_ht.transpose()).transpose();
        let step = gain * residual;
        for (i, value) in step.iter().enumerate() {
            z[i] += value;
        }
        // Joseph's form: symmetric and positive semidefinite whatever the rounding
        let kh: [[f64; M]; N] = core::array::from_fn(|i| core::array::from_fn(|m| gain[(i, m)]));
        // (K R K^T)[i][j] = sum_m (K R)[i][m] K[j][m], R diagonal
        let kr: [[f64; M]; N] = core::array::from_fn(|i| core::array::from_fn(|m| kh[i][m] * variance[m]));
        joseph(&mut self.covariance, &Keep { columns: &rows, kh: &kh }, |i, j| {
            let mut sum = kr[i][0] * kh[j][0];
            for m in 1..M {
                sum += kr[i][m] * kh[j][m];
            }
            sum
        });
        Ok(nis)
    }

    /// The accelerometer's lateral mean over the period, `a_y = w v - d eta / dt` at H (DU ROBO
    /// protocol 1.1): with the motion `u` of the period (odometry's `v`, the gyro's `w`) and the
    /// skid's mean rate over it, `eta_rate - eta_accel T / 2` at its end, the measurement
    /// `a_y = w v - eta_rate + eta_accel T / 2 + b_a` of the states `eta_rate`, `eta_accel` and
    /// the bias `b_a`. An IMU sample has coupled the biases: all states are in play.
    fn correct_lateral_acceleration(
        &mut self,
        z: &mut StateVector,
        sample: &ImuSample,
        u: &[f64; 2],
        noise: &ImuNoise,
    ) -> Result<(), Error> {
        // H is zero but at these states, where it is h
        const MEASURED: [usize; 3] = [4, 5, ACCEL_BIAS];
        let h = [-1.0, 0.5 * self.settings.period, 1.0];
        // h . v over the measured states, in the dense product's order
        let dot = |v: [f64; 3]| h[0] * v[0] + h[1] * v[1] + h[2] * v[2];
        let predicted = u[0] * u[1] + dot(MEASURED.map(|k| z[k]));
        let residual = sample.accel[1] - predicted;
        let p = &self.covariance;
        let p_ht: [f64; STATES] = core::array::from_fn(|i| dot(MEASURED.map(|k| p[i][k])));
        let variance = noise.accel_noise.powi(2);
        let innovation = dot(MEASURED.map(|k| p_ht[k])) + variance;
        if innovation.is_nan() || innovation <= 0.0 {
            return Err(Error::Inconsistent {
                name: "covariance",
                reason: "the accelerometer's innovation variance is not positive".into(),
            });
        }
        let gain = p_ht.map(|value| value / innovation);
        for (i, g) in gain.iter().enumerate() {
            z[i] += g * residual;
        }
        let kh: [[f64; 3]; STATES] = gain.map(|g| h.map(|hk| g * hk));
        joseph(&mut self.covariance, &Keep { columns: &MEASURED, kh: &kh }, |i, j| {
            gain[i] * gain[j] * variance
        });
        Ok(())
    }

    /// The Cholesky factor of the innovation covariance `S = H P H^T + R` for the measured
    /// states `rows`, and the normalised innovation squared `r^T S^-1 r`.
    fn innovation<const M: usize>(
        &self,
        rows: &[usize; M],
        residual: &SVector<f64, M>,
        variance: &[f64; M],
    ) -> Result<(nalgebra::Cholesky<f64, nalgebra::Const<M>>, f64), Error> {
        let p = &self.covariance;
        let innovation_covariance = SMatrix::<f64, M, M>::from_fn(|i, j| {
            p[rows[i]][rows[j]] + if i == j { variance[i] } else { 0.0 }
        });
        let Some(cholesky) = innovation_covariance.cholesky() else {
            return Err(Error::Inconsistent {
                name: "covariance",
                reason: "the innovation covariance lost positive definiteness".into(),
            });
        };
        let nis = residual.dot(&cholesky.solve(residual));
        Ok((cholesky, nis))
    }

    /// `z <- Phi(z, u)`, `P <- F P F^T + Q` with `F` the exact Jacobian of the Taylor map
    /// ([`SkidAugmentedUnicycle::step_with_jacobian`]), over the states in play
    /// ([`covariance`]). Without a position fix the skid's derivatives are zeroed, so the skid
    /// is held. `Q` is the skid's chain plus the pose's unmodelled motion
    /// ([`Self::pose_process_noise`]).
    fn predict(
        &mut self,
        z: &mut StateVector,
        u: &[f64; 2],
        odometry_speed: f64,
        from_gyro: bool,
        with_position: bool,
        measurement_variance: [f64; 2],
    ) {
        let period = self.settings.period;
        let state: [f64; 6] = core::array::from_fn(|i| z[i]);
        let heading = libm::sincos(z[2]);
        let (next, jacobian) =
            SkidAugmentedUnicycle.step_with_jacobian_at(&state, heading, u, period, self.settings.order);
        // the speed is the odometry's scaled by (1 + s): d next / d s = v_odometry d next / d v,
        // to first order in w T (a move of T along the period's mean heading)
        let (sin, cos) = libm::sincos(z[2] + 0.5 * u[1] * period);
        // the position's rows at theta, eta, eta_rate, eta_accel, s (and b_g, below)
        let mut f = Transition {
            position: [0, 1].map(|i| core::array::from_fn(|m| jacobian[i][2 + m])),
            position_by_gyro_bias: [0.0; 2],
            position_by_scale: [odometry_speed * period * cos, odometry_speed * period * sin],
            heading_by_gyro_bias: 0.0,
            skid: core::array::from_fn(|r| core::array::from_fn(|c| jacobian[3 + r][3 + c])),
        };
        if from_gyro {
            // the yaw rate is the gyro less its bias: d next / d b_g = -d next / d w, to first
            // order in w T for the position (its move turned by half the period's turn)
            let (dx, dy) = (next[0] - z[0], next[1] - z[1]);
            f.position_by_gyro_bias = [0.5 * period * dy, -0.5 * period * dx];
            f.heading_by_gyro_bias = -period;
        }
        let mut predicted = *z;
        for (i, value) in next.iter().enumerate() {
            predicted[i] = *value;
        }
        if !with_position {
            predicted[3] = z[3];
            predicted[4] = 0.0;
            predicted[5] = 0.0;
            f.skid = [[1.0, 0.0, 0.0], [0.0; 3], [0.0; 3]];
        }
        let constant =
            if from_gyro { self.constant_process_noise_with_imu } else { self.constant_process_noise };
        let mut process_noise =
            ProcessNoise { pose: self.pose_process_noise(heading, measurement_variance), ..constant };
        if let (true, Some(imu)) = (from_gyro, self.settings.imu) {
            // the gyro's window mean turns its noise into heading over the period
            process_noise.pose[2][2] += (imu.gyro_noise * period).powi(2);
        }
        *z = predicted;
        self.biases_coupled |= from_gyro;
        if self.biases_coupled {
            propagate::<STATES>(&mut self.covariance, &f, &process_noise);
        } else {
            propagate::<UNCOUPLED>(&mut self.covariance, &f, &process_noise);
        }
    }

    /// The pose's process noise over one period (its block of `Q`): across the track the floor
    /// `position_process_noise^2 T`; along it and in the heading the floor or, when more, the
    /// odometry's learned departure from the motion beyond what the measurement noise explains,
    /// rotated to the world by the heading, given as its `(sin, cos)`.
    fn pose_process_noise(&self, (sin, cos): (f64, f64), measurement_variance: [f64; 2]) -> [[f64; 3]; 3] {
        let s = &self.settings;
        let floor_position = s.position_process_noise.powi(2) * s.period;
        let floor_heading = s.heading_process_noise.powi(2) * s.period;
        let learned = self.noise_floor.mean_squares();
        let along = floor_position.max(learned[0] - 2.0 * measurement_variance[0]);
        let heading = floor_heading.max(learned[1] - 2.0 * measurement_variance[1]);
        let across_along = (along - floor_position) * sin * cos;
        [
            [along * cos * cos + floor_position * sin * sin, across_along, 0.0],
            [across_along, along * sin * sin + floor_position * cos * cos, 0.0],
            [0.0, 0.0, heading],
        ]
    }

    fn estimate(&self, z: &StateVector, nis: f64, measurement_noise: [f64; 2]) -> SkidEstimate {
        SkidEstimate {
            pose: [z[0], z[1], z[2]],
            eta: z[3],
            eta_rate: z[4],
            eta_std: self.covariance[3][3].max(0.0).sqrt(),
            nis,
            reliance: self.reliance,
            measurement_noise,
            odometry_scale: z[ODOMETRY_SCALE],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plant::exact_unicycle_step;
    use crate::settings::ControllerSettings;

    fn settings() -> EstimatorSettings {
        let exact = ControllerSettings {
            position_noise: Some(1e-4),
            heading_noise_deg: Some(1e-4f64.to_degrees()),
            ..Default::default()
        };
        exact.estimator_settings()
    }

    #[test]
    fn constant_skid_is_found_from_exact_poses() {
        let mut estimator = SkidEstimator::new(settings());
        let (u, eta) = ([0.4, 0.3], 0.05);
        let mut x = [0.0, 0.0, 0.3];
        let mut estimate = estimator.update(&x, None, None).unwrap();
        for _ in 0..100 {
            x = exact_unicycle_step(&x, &u, eta, 0.1);
            estimate = estimator.update(&x, Some(&u), None).unwrap();
        }
        assert!((estimate.eta - eta).abs() < 1e-4, "eta = {}", estimate.eta);
        assert!(estimate.eta_rate.abs() < 1e-3);
    }

    #[test]
    fn a_step_of_the_skid_is_acquired_after_the_filter_has_settled_on_none() {
        // exact poses, no skid for 30 s: the filter is certain of eta = 0; then a step to 0.1
        let mut estimator = SkidEstimator::new(settings());
        let u = [0.4, 0.2];
        let mut x = [0.0, 0.0, 0.0];
        estimator.update(&x, None, None).unwrap();
        for _ in 0..300 {
            x = exact_unicycle_step(&x, &u, 0.0, 0.1);
            estimator.update(&x, Some(&u), None).unwrap();
        }
        let mut estimates = Vec::new();
        for _ in 0..150 {
            x = exact_unicycle_step(&x, &u, 0.1, 0.1);
            estimates.push(estimator.update(&x, Some(&u), None).unwrap());
        }
        // far off the model for REACQUIRE_S, the skid's prior comes back and the step is found
        let last = estimates.last().unwrap();
        assert!((last.eta - 0.1).abs() < 1e-3, "eta = {}", last.eta);
        assert!(last.nis < FADING_NIS, "consistent again: NIS {}", last.nis);
        assert!(last.reliance.skid_weight > 0.9, "relied on: {:?}", last.reliance);
    }

    #[test]
    fn skid_is_unobservable_without_a_position() {
        let mut estimator = SkidEstimator::new(settings());
        let u = [0.4, 0.3];
        let mut x = [0.0, 0.0, 0.3];
        estimator.update(&x, None, None).unwrap();
        let mut estimate = estimator.update(&x, None, None).unwrap();
        for _ in 0..50 {
            x = exact_unicycle_step(&x, &u, 0.05, 0.1);
            estimate = estimator.update_heading_only(&x, Some(&u), None).unwrap();
        }
        assert_eq!(estimate.eta, 0.0, "the heading alone says nothing about eta");
        assert!(estimate.eta_std > 0.1, "its uncertainty grows: {}", estimate.eta_std);
    }

    #[test]
    fn estimate_respects_the_skid_bound() {
        let mut estimator = SkidEstimator::new(EstimatorSettings { rho: 0.02, ..settings() });
        let u = [0.4, 0.0];
        let mut x = [0.0, 0.0, 0.0];
        estimator.update(&x, None, None).unwrap();
        for _ in 0..50 {
            x = exact_unicycle_step(&x, &u, 0.1, 0.1);
            let estimate = estimator.update(&x, Some(&u), None).unwrap();
            assert!(estimate.eta.abs() <= 0.02);
        }
    }

    #[test]
    fn an_imu_finds_its_gyro_bias_and_sharpens_the_skid() {
        // a constant turn under a sine skid, seen through 5 mm fixes; the gyro reads 0.01 rad/s
        // high, the accelerometer 0.03 m/s^2 high
        let noisy = ControllerSettings {
            position_noise: Some(0.005),
            heading_noise_deg: Some(0.5),
            gyro_noise: Some(1e-6),
            accel_noise: Some(1e-4),
            ..Default::default()
        };
        let with_imu = noisy.estimator_settings();
        let without = EstimatorSettings { imu: None, ..with_imu };
        let (u, period) = ([0.4, 0.3], 0.1);
        let eta = |t: f64| 0.03 + 0.03 * (0.8 * t).sin();
        let mut runs = Vec::new();
        for (settings, imu) in [(with_imu, true), (without, false)] {
            let mut estimator = SkidEstimator::new(settings);
            let mut x = [0.0, 0.0, 0.0];
            let mut state = 1u64;
            let mut noise = || {
                state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                ((state >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 0.005 * 12f64.sqrt()
            };
            let mut worst = 0.0f64;
            let mut last = estimator.update(&x, None, None).unwrap();
            for k in 0..600 {
                let t = k as f64 * period;
                let (eta0, eta1) = (eta(t), eta(t + period));
                x = exact_unicycle_step(&x, &u, 0.5 * (eta0 + eta1), period);
                let sample = ImuSample {
                    gyro_z: u[1] + 0.01,
                    accel: [0.0, u[0] * u[1] - (eta1 - eta0) / period + 0.03],
                };
                let measured = [x[0] + noise(), x[1] + noise(), x[2]];
                last = estimator.update(&measured, Some(&u), imu.then_some(&sample)).unwrap();
                if k > 300 {
                    worst = worst.max((last.eta - eta1).abs());
                }
            }
            runs.push((worst, last, estimator.state.unwrap()));
        }
        let ((with_error, _, with_state), (without_error, _, _)) = (runs[0], runs[1]);
        assert!((with_state[GYRO_BIAS] - 0.01).abs() < 2e-3, "gyro bias {}", with_state[GYRO_BIAS]);
        assert!((with_state[ACCEL_BIAS] - 0.03).abs() < 1e-2, "accel bias {}", with_state[ACCEL_BIAS]);
        assert!(with_error < 0.5 * without_error, "{with_error} vs {without_error}");
    }

    /// The largest error of the skid estimate over the last 30 s of 60 s on a turn under a skid
    /// `0.05 sin(2 t)`, with exact fixes and IMU, the IMU's jerk density `eta_jerk_noise`.
    fn worst_error_on_a_fast_skid_with_imu_jerk(eta_jerk_noise: f64) -> f64 {
        let with_imu = ControllerSettings {
            position_noise: Some(0.005),
            heading_noise_deg: Some(0.5),
            eta_jerk_noise_with_imu: eta_jerk_noise,
            ..Default::default()
        };
        let mut estimator = SkidEstimator::new(with_imu.estimator_settings());
        let (u, period) = ([0.4, 0.3], 0.1);
        let eta = |t: f64| 0.05 * (2.0 * t).sin();
        let mut x = [0.0, 0.0, 0.0];
        estimator.update(&x, None, None).unwrap();
        let mut worst = 0.0f64;
        for k in 0..600 {
            let t = k as f64 * period;
            let (eta0, eta1) = (eta(t), eta(t + period));
            x = exact_unicycle_step(&x, &u, 0.5 * (eta0 + eta1), period);
            let sample = ImuSample { gyro_z: u[1], accel: [0.0, u[0] * u[1] - (eta1 - eta0) / period] };
            let estimate = estimator.update(&x, Some(&u), Some(&sample)).unwrap();
            if k >= 300 {
                worst = worst.max((estimate.eta - eta1).abs());
            }
        }
        worst
    }

    #[test]
    fn with_an_imu_the_skid_follows_its_own_jerk_density() {
        let loose = worst_error_on_a_fast_skid_with_imu_jerk(0.1);
        let tight = worst_error_on_a_fast_skid_with_imu_jerk(0.01);
        assert!(loose < 0.5 * tight, "{loose} vs {tight}");
    }

    /// The trust after 20 s on a turn whose wheels say `odometry_turn` [rad/s] while the body,
    /// seen by 5 mm / 0.5 deg fixes and an exact gyro, turns at 0.3 rad/s.
    fn trust_with_a_gyro_when_the_wheels_turn_at(odometry_turn: f64) -> f64 {
        let noisy = ControllerSettings {
            position_noise: Some(0.005),
            heading_noise_deg: Some(0.5),
            ..Default::default()
        };
        let mut estimator = SkidEstimator::new(noisy.estimator_settings());
        let (body, period) = ([0.4, 0.3], 0.1);
        let mut x = [0.0, 0.0, 0.0];
        let mut last = estimator.update(&x, None, None).unwrap();
        for _ in 0..200 {
            x = exact_unicycle_step(&x, &body, 0.0, period);
            let sample = ImuSample { gyro_z: body[1], accel: [0.0, body[0] * body[1]] };
            let odometry = [body[0], odometry_turn];
            last = estimator.update(&x, Some(&odometry), Some(&sample)).unwrap();
        }
        last.reliance.trust
    }

    #[test]
    fn wheels_that_turn_more_than_the_gyro_are_not_trusted() {
        // the filter turns by the gyro, so the fixes fit it whatever the wheels say: only the
        // odometry's shortfall against the gyro tells that the wheels spin or the body slides
        let agreeing = trust_with_a_gyro_when_the_wheels_turn_at(0.3);
        assert_eq!(agreeing, 1.0);
        let slipping = trust_with_a_gyro_when_the_wheels_turn_at(0.6);
        assert!(slipping < 0.9, "{slipping}");
        let spinning = trust_with_a_gyro_when_the_wheels_turn_at(0.9);
        assert_eq!(spinning, 0.0);
    }

    /// A plant whose true speed is `factor` times the odometry's, on a turning path with no
    /// skid; the estimate after 60 s of exact fixes.
    fn drive_with_scaled_speed(factor: f64) -> SkidEstimate {
        let mut estimator = SkidEstimator::new(settings());
        let mut x = [0.0, 0.0, 0.3];
        let mut estimate = estimator.update(&x, None, None).unwrap();
        for k in 0..600 {
            let odometry = [0.4, 0.3 * (0.05 * k as f64).sin()];
            x = exact_unicycle_step(&x, &[factor * odometry[0], odometry[1]], 0.0, 0.1);
            estimate = estimator.update(&x, Some(&odometry), None).unwrap();
        }
        estimate
    }

    #[test]
    fn a_scaled_odometry_is_found_and_not_taken_for_skid() {
        let estimate = drive_with_scaled_speed(1.1);
        assert!((estimate.odometry_scale - 0.1).abs() < 1e-3, "s = {}", estimate.odometry_scale);
        assert!(estimate.eta.abs() < 1e-4, "eta = {}", estimate.eta);
        // without a scale error the scale stays at zero
        let estimate = drive_with_scaled_speed(1.0);
        assert!(estimate.odometry_scale.abs() < 1e-4, "s = {}", estimate.odometry_scale);
        assert!(estimate.eta.abs() < 1e-4, "eta = {}", estimate.eta);
    }

    #[test]
    fn with_an_imu_the_speed_still_comes_from_the_scaled_odometry() {
        // the gyro gives the yaw rate (its bias 0.01 rad/s), the odometry a speed 10 % short
        let imu = ControllerSettings {
            position_noise: Some(1e-4),
            heading_noise_deg: Some(1e-4f64.to_degrees()),
            gyro_noise: Some(1e-6),
            accel_noise: Some(1e-4),
            ..Default::default()
        };
        let mut estimator = SkidEstimator::new(imu.estimator_settings());
        let mut x = [0.0, 0.0, 0.3];
        let mut estimate = estimator.update(&x, None, None).unwrap();
        for k in 0..600 {
            let odometry = [0.4, 0.3 * (0.05 * k as f64).sin()];
            let moved = [1.1 * odometry[0], odometry[1]];
            x = exact_unicycle_step(&x, &moved, 0.0, 0.1);
            let sample = ImuSample { gyro_z: odometry[1] + 0.01, accel: [0.0, moved[0] * moved[1]] };
            estimate = estimator.update(&x, Some(&odometry), Some(&sample)).unwrap();
        }
        assert!((estimate.odometry_scale - 0.1).abs() < 2e-3, "s = {}", estimate.odometry_scale);
        assert!(estimate.eta.abs() < 1e-3, "eta = {}", estimate.eta);
    }

    #[test]
    fn the_scale_estimate_stops_at_its_bound() {
        for (factor, bound) in [(1.5, ODOMETRY_SCALE_MAX), (0.5, -ODOMETRY_SCALE_MAX)] {
            let estimate = drive_with_scaled_speed(factor);
            assert_eq!(estimate.odometry_scale, bound, "factor {factor}");
        }
    }
}
