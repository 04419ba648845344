//! What the pose measurements and the odometry say about their own errors, learned online:
//! the noise of the fix and of the heading, and how far the robot's motion departs from its
//! odometry (wheel slip along the track, yaw shortfall), for a filter that is told neither.
//!
//! Each period gives the residual of the measured displacement against the one the odometry
//! (or the command) predicts, `d_k = z_k - z_{k-1} - Delta_k`, along the track and in the
//! heading. White measurement noise `n` enters it as `n_k - n_{k-1}`, the slow errors of the
//! motion model (skid, slip, lag) as a smooth signal. So the second difference
//! `d_k - d_{k-1} = n_k - 2 n_{k-1} + n_{k-2} + (small)` has variance `6 sigma^2`: the noise,
//! robust to the motion. What the first difference has beyond `2 sigma^2` is the motion
//! model's own error per period, the process noise along the track and in the heading.
//! Mean absolute values (a Gaussian's `E|x| = sigma sqrt(2/pi)`) and an exponential memory
//! make both robust and cheap; a value more than [`OUTLIER_FACTOR`] times the running mean is
//! clipped, so one jump of the skid or one bad fix does not inflate them.
//!
//! The heading's second difference is robust to a yaw error of the motion that changes
//! slowly, not to one that changes from period to period: a robot on soft tyres whose yaw
//! jitters against its odometry, or winds up and rings over a second. Taken for noise, such
//! an error makes the filter smooth a noise-free heading with a biased odometry (measured on
//! MuJoCo robots: a noise-free heading learned as 0.4-2.6 deg of noise, the filtered heading up
//! to 3 deg off the fix, tracking worse than with no filter). Noise and motion differ in how
//! consecutive residuals move together: white noise `n` gives `d_k` and `d_{k-1}` the
//! covariance `-sigma^2` (they share `n_{k-1}` with opposite signs), a white yaw error none, a
//! smooth one a positive one. So `-Cov(d_k, d_{k-1})` about the residual's running mean is
//! `sigma^2` under white noise and less under any yaw error: the heading noise learned is the
//! smaller of it (plus two standard errors, so that chance alone does not lower it) and the
//! second difference's, never below zero.

use core::f64::consts::PI;

use crate::output::wrap_angle;

/// Memory of the running means of the noise, in periods.
pub const NOISE_MEMORY_PERIODS: f64 = 33.0;
/// Memory of the running mean squares of the motion's departure from the odometry, in
/// periods: shorter, as slip changes with what the robot does.
pub const MOTION_MEMORY_PERIODS: f64 = 10.0;
/// Second differences seen before the learned noise replaces the prior.
pub const WARM_UP: u32 = 5;
/// A value beyond this multiple of its running mean is clipped to it.
pub const OUTLIER_FACTOR: f64 = 4.0;

/// The running estimates of the module docs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NoiseFloor {
    prior_position: f64,
    prior_heading: f64,
    last_measurement: Option<[f64; 3]>,
    /// The last residual: along the track, across it, heading.
    last_residual: Option<[f64; 3]>,
    /// Running means of `|second difference|`: position (per axis), heading.
    mean_abs: [f64; 2],
    /// Running means of `d^2`: along the track, heading.
    mean_square: [f64; 2],
    /// Running mean of the heading's residual.
    mean_heading_residual: f64,
    /// Running means of the product of consecutive heading residuals about their running
    /// mean, and of its square.
    heading_lag: [f64; 2],
    count: u32,
}

/// The measurement noise the fixes and headings show.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LearnedNoise {
    /// Standard deviation of the position fix, per axis [m].
    pub position: f64,
    /// Standard deviation of the heading [rad].
    pub heading: f64,
}

impl NoiseFloor {
    /// Starts from the prior noise (used until [`WARM_UP`] second differences are in).
    pub fn new(prior_position: f64, prior_heading: f64) -> Self {
        Self {
            prior_position,
            prior_heading,
            last_measurement: None,
            last_residual: None,
            mean_abs: [0.0; 2],
            mean_square: [0.0; 2],
            mean_heading_residual: 0.0,
            heading_lag: [0.0; 2],
            count: 0,
        }
    }

    /// Forgets everything learned.
    pub fn reset(&mut self) {
        *self = Self::new(self.prior_position, self.prior_heading);
    }

    /// Takes the measurement `pose` of this sample and the `[v, w]` the robot moved with over
    /// the last period (`None` on the first sample), and returns the noise learned so far.
    pub fn observe(&mut self, pose: &[f64; 3], moved: Option<&[f64; 2]>, period: f64) -> LearnedNoise {
        if let (Some(last), Some(u)) = (self.last_measurement, moved) {
            let turn = wrap_angle(pose[2] - last[2]);
            let (s, c) = libm::sincos(last[2] + 0.5 * turn);
            let (dx, dy) = (pose[0] - last[0], pose[1] - last[1]);
            // the residual along the track, across it (where the skid is) and in the heading
            let residual = [c * dx + s * dy - u[0] * period, -s * dx + c * dy, turn - u[1] * period];
            if let Some(last_residual) = self.last_residual {
                let second: [f64; 3] = core::array::from_fn(|i| (residual[i] - last_residual[i]).abs());
                self.count += 1;
                let rate = |memory: f64| (1.0 / self.count as f64).max(1.0 / memory);
                let values = [0.5 * (second[0] + second[1]), second[2]];
                for (mean, value) in self.mean_abs.iter_mut().zip(values) {
                    let clipped =
                        if self.count > WARM_UP { value.min(OUTLIER_FACTOR * *mean) } else { value };
                    *mean += rate(NOISE_MEMORY_PERIODS) * (clipped - *mean);
                }
                let squares = [residual[0] * residual[0], residual[2] * residual[2]];
                for (mean, value) in self.mean_square.iter_mut().zip(squares) {
                    *mean += rate(MOTION_MEMORY_PERIODS) * (value - *mean);
                }
                let centred = [residual[2], last_residual[2]].map(|d| d - self.mean_heading_residual);
                // within OUTLIER_FACTOR^2 times the 2 sigma^2 white noise gives the product
                let sigma = self.second_difference_sigma(1);
                let limit = OUTLIER_FACTOR * OUTLIER_FACTOR * 2.0 * (sigma * sigma);
                let product = centred[0] * centred[1];
                let product = if self.count > WARM_UP { product.clamp(-limit, limit) } else { product };
                for (mean, value) in self.heading_lag.iter_mut().zip([product, product * product]) {
                    *mean += rate(NOISE_MEMORY_PERIODS) * (value - *mean);
                }
                self.mean_heading_residual +=
                    rate(MOTION_MEMORY_PERIODS) * (residual[2] - self.mean_heading_residual);
            } else {
                self.mean_heading_residual = residual[2];
            }
            self.last_residual = Some(residual);
        }
        self.last_measurement = Some(*pose);
        self.learned()
    }

    /// The running mean squares of the residual along the track and in the heading, per
    /// period [m^2, rad^2]: the measurement noise's `2 sigma^2` plus the motion's departure
    /// from the odometry (zero during the warm-up).
    pub fn mean_squares(&self) -> [f64; 2] {
        if self.count < WARM_UP {
            [0.0; 2]
        } else {
            self.mean_square
        }
    }

    /// `sigma` from the second differences' mean absolute value, of the position (`0`) or
    /// the heading (`1`): `E|n_k - 2 n_{k-1} + n_{k-2}| = sigma sqrt(6) sqrt(2 / pi)`.
    fn second_difference_sigma(&self, channel: usize) -> f64 {
        self.mean_abs[channel] / (6.0 * 2.0 / PI).sqrt()
    }

    /// The noise learned so far (the prior during the warm-up): the position's from its second
    /// differences, the heading's `sigma^2` the smaller of its second difference's and
    /// `-Cov(d_k, d_{k-1})` plus two standard errors (over at most [`NOISE_MEMORY_PERIODS`]
    /// products), so that only a covariance clearly above white noise's lowers it.
    pub fn learned(&self) -> LearnedNoise {
        if self.count < WARM_UP {
            return LearnedNoise { position: self.prior_position, heading: self.prior_heading };
        }
        let [covariance, square] = self.heading_lag;
        let samples = (self.count as f64).min(NOISE_MEMORY_PERIODS);
        let standard_error = ((square - covariance * covariance).max(0.0) / samples).sqrt();
        let white = 2.0 * standard_error - covariance;
        let sigma = self.second_difference_sigma(1);
        LearnedNoise {
            position: self.second_difference_sigma(0),
            heading: white.clamp(0.0, sigma * sigma).sqrt(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A tiny linear congruential generator and Box-Muller: Gaussian noise for the tests.
    struct Gaussian(u64);
    impl Gaussian {
        fn uniform(&mut self) -> f64 {
            self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            ((self.0 >> 11) as f64 + 0.5) / (1u64 << 53) as f64
        }
        fn sample(&mut self) -> f64 {
            let (a, b) = (self.uniform(), self.uniform());
            (-2.0 * a.ln()).sqrt() * (2.0 * PI * b).cos()
        }
    }

    #[test]
    fn the_noise_of_fixes_along_a_moving_track_is_learned() {
        // a robot on a circle, told its odometry exactly, seen through 5 mm / 0.01 rad noise
        let (v, w, period) = (0.4, 0.3, 0.1);
        let mut floor = NoiseFloor::new(0.002, 0.003);
        let mut noise = Gaussian(7);
        let mut learned = floor.learned();
        assert_eq!(learned.position, 0.002);
        for k in 0..2000 {
            let theta = w * period * k as f64;
            let (x, y) = (v / w * theta.sin(), v / w * (1.0 - theta.cos()));
            let pose =
                [x + 0.005 * noise.sample(), y + 0.005 * noise.sample(), theta + 0.01 * noise.sample()];
            learned = floor.observe(&pose, (k > 0).then_some(&[v, w]), period);
        }
        assert!((learned.position / 0.005 - 1.0).abs() < 0.2, "{learned:?}");
        assert!((learned.heading / 0.01 - 1.0).abs() < 0.2, "{learned:?}");
        // exact odometry: what the residual has beyond the noise is small
        let [along, heading] = floor.mean_squares();
        assert!(along < 3.0 * 2.0 * 0.005f64.powi(2), "{along}");
        assert!(heading < 3.0 * 2.0 * 0.01f64.powi(2), "{heading}");
    }

    #[test]
    fn a_yaw_that_jitters_against_the_odometry_is_not_learned_as_heading_noise() {
        // a robot on a circle, exact fixes, whose yaw over each period departs from its
        // odometry by a smooth wobble (0.02 rad, 1.3 s) plus a white jitter (0.005 rad)
        let (v, w, period) = (0.4, 0.3, 0.1);
        let mut floor = NoiseFloor::new(0.002, 0.003);
        let mut jitter = Gaussian(3);
        let mut theta: f64 = 0.0;
        let mut learned = floor.learned();
        for k in 0..600 {
            let t = period * k as f64;
            let pose = [v / w * theta.sin(), v / w * (1.0 - theta.cos()), theta];
            learned = floor.observe(&pose, (k > 0).then_some(&[v, w]), period);
            theta += w * period + 0.02 * (4.8 * t).sin() + 0.005 * jitter.sample();
        }
        // far less than the second difference alone reads, which is all motion here
        let second_difference = floor.second_difference_sigma(1);
        assert!(second_difference > 0.003, "{second_difference}");
        assert!(learned.heading < 0.5 * second_difference, "{learned:?} against {second_difference}");
        // white measurement noise of the heading is still learned as such
        let mut floor = NoiseFloor::new(0.002, 0.003);
        let mut noise = Gaussian(11);
        for k in 0..2000 {
            let theta = w * period * k as f64;
            let pose = [v / w * theta.sin(), v / w * (1.0 - theta.cos()), theta + 0.01 * noise.sample()];
            learned = floor.observe(&pose, (k > 0).then_some(&[v, w]), period);
        }
        assert!((learned.heading / 0.01 - 1.0).abs() < 0.2, "{learned:?}");
    }

    #[test]
    fn slip_the_odometry_does_not_see_shows_in_the_mean_squares() {
        // the robot runs 20 % slower than its odometry says, exact fixes
        let (v, period) = (0.5, 0.1);
        let mut floor = NoiseFloor::new(0.002, 0.003);
        for k in 0..200 {
            let pose = [0.8 * v * period * k as f64, 0.0, 0.0];
            floor.observe(&pose, (k > 0).then_some(&[v, 0.0]), period);
        }
        let [along, _] = floor.mean_squares();
        let shortfall: f64 = 0.2 * v * period;
        assert!((along / shortfall.powi(2) - 1.0).abs() < 1e-6, "{along}");
        assert!(floor.learned().position < 1e-9);
    }
}
