//! How far the law may rely on the skid estimate: a consistency monitor on the filter's
//! innovations and a significance test on the skid itself.
//!
//! - **Consistency.** A filter whose model fits the robot has innovations with the
//!   covariance it predicts: the normalised innovation squared (NIS) averages the number of
//!   measured components. When wheel spin, contact wind-up or a slide the model does not
//!   know make the robot move otherwise, the NIS runs far above that. The running NIS then
//!   lowers the `trust` at once, and it recovers over [`RECOVERY_S`] once the data fit again;
//!   with no trust the law gets the raw measurement and no skid, the nominal law of eq. 4.
//! - **The skid's bound.** A skid the estimate pins near its bound `rho` (eq. 5) is outside
//!   the model's assumption `|eta| <= rho`: the weight falls to zero over the last quarter of
//!   it ([`BOUND_SHARE`]).
//! - **Significance.** A skid the filter cannot tell from zero is better left out: its noise
//!   would move the crab angle for nothing. The weight is `x / (x + 4)` with `x` the skid's
//!   mean power over [`SIGNIFICANCE_S`] over its variance: 0.5 at two standard deviations,
//!   0.96 at ten.
//! - **Bandwidth.** A skid that swings within a second or two is the closed loop's own motion,
//!   not the floor's: on MuJoCo robots with soft tyres or lagging wheels on friction 0.1, the
//!   ringing of a start reads as a skid swinging at the ringing's 4-5 rad/s, and its crab angle,
//!   a period late, feeds the ringing until the path is lost (measured: 0.9 mm ignoring the
//!   skid, 500 mm estimating it). The weight is `1 / (1 + (omega / SKID_BANDWIDTH)^4)`, with
//!   `omega` the skid's rms rate over its rms value over [`SIGNIFICANCE_S`]: 0.94 at 1 rad/s,
//!   0.5 at 2, 0.06 at 4; the figure-eight's skid of the standard scenarios (0.5 rad/s about a
//!   mean) keeps 0.999. A sample an IMU informed has the bandwidth
//!   [`SKID_BANDWIDTH_WITH_IMU`].

/// Memory of the running NIS, as the weight of the newest value.
pub const NIS_RATE: f64 = 0.3;
/// A NIS value counts at most this much (one wild sample must not hide for long).
pub const NIS_CAP: f64 = 1000.0;
/// Running NIS at and below which the estimate is trusted fully.
pub const NIS_LOW: f64 = 5.0;
/// Running NIS at and above which the estimate is not trusted at all.
pub const NIS_HIGH: f64 = 20.0;
/// Time over which the trust recovers from none to full [s].
pub const RECOVERY_S: f64 = 2.0;
/// The share of the skid's bound `rho` over which its weight falls to zero at the bound.
pub const BOUND_SHARE: f64 = 0.25;
/// Time over which the skid's power is averaged for its significance [s].
pub const SIGNIFICANCE_S: f64 = 3.0;
/// The skid's frequency [rad/s] above which the law leaves it out: the weight is
/// `1 / (1 + (omega / SKID_BANDWIDTH)^4)`, `omega` the skid's rms rate over its rms value.
pub const SKID_BANDWIDTH: f64 = 2.0;
/// [`SKID_BANDWIDTH`] for a sample an IMU informed: the accelerometer measures the skid's rate,
/// so the estimate follows a faster skid with less lag, and the gyro against the odometry
/// tells the robot's own slides (`SkidEstimator`'s yaw shortfall in the NIS). On MuJoCo robots
/// drawn at random with an IMU: 3 rad/s lost none more than 2, 4 rad/s one more (docs/imu.md).
pub const SKID_BANDWIDTH_WITH_IMU: f64 = 3.0;

/// The monitor's state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Consistency {
    /// The skid's bound `rho` of eq. 5 [m/s].
    rho: f64,
    /// The sampling period [s].
    period: f64,
    nis_mean: f64,
    trust: f64,
    eta_power: f64,
    eta_rate_power: f64,
}

/// What the monitor says after a sample.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Reliance {
    /// How much the filtered pose and H's lateral correction may be used, in `[0, 1]`.
    pub trust: f64,
    /// How much of the skid estimate the law may use, in `[0, 1]`: the trust times the
    /// bound's and the significance's weights.
    pub skid_weight: f64,
}

impl Default for Reliance {
    /// Full reliance, before any data.
    fn default() -> Self {
        Self { trust: 1.0, skid_weight: 1.0 }
    }
}

impl Consistency {
    /// The monitor before any data, for the skid bound `rho` and the sampling period.
    pub fn new(rho: f64, period: f64) -> Self {
        Self { rho, period, nis_mean: 0.0, trust: 1.0, eta_power: 0.0, eta_rate_power: 0.0 }
    }

    /// Takes the sample's NIS, the skid estimate `eta`, its rate `eta_rate` and its variance,
    /// and the skid's `bandwidth` [rad/s] ([`SKID_BANDWIDTH`], or
    /// [`SKID_BANDWIDTH_WITH_IMU`] for a sample the IMU informed).
    pub fn update(
        &mut self,
        nis: f64,
        eta: f64,
        eta_rate: f64,
        eta_variance: f64,
        bandwidth: f64,
    ) -> Reliance {
        let (rho, period) = (self.rho, self.period);
        self.nis_mean += NIS_RATE * (nis.min(NIS_CAP) - self.nis_mean);
        let target = ((NIS_HIGH - self.nis_mean) / (NIS_HIGH - NIS_LOW)).clamp(0.0, 1.0);
        self.trust = if target < self.trust { target } else { target.min(self.trust + period / RECOVERY_S) };
        let bound = ((rho - eta.abs()) / (BOUND_SHARE * rho)).clamp(0.0, 1.0);
        let memory = (period / SIGNIFICANCE_S).min(1.0);
        self.eta_power += memory * (eta * eta - self.eta_power);
        self.eta_rate_power += memory * (eta_rate * eta_rate - self.eta_rate_power);
        let x = self.eta_power / eta_variance.max(f64::MIN_POSITIVE);
        let significance = x / (x + 4.0);
        let band = self.eta_rate_power / (bandwidth * bandwidth * self.eta_power).max(f64::MIN_POSITIVE);
        let slow = 1.0 / (1.0 + band * band);
        Reliance { trust: self.trust, skid_weight: self.trust * bound * significance * slow }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn trust_falls_at_once_and_recovers_over_the_recovery_time() {
        let mut monitor = Consistency::new(0.2, 0.1);
        for _ in 0..20 {
            assert_eq!(monitor.update(3.0, 0.05, 0.0, 1e-6, SKID_BANDWIDTH).trust, 1.0);
        }
        // a few samples far off the model: no trust
        let mut trust = 1.0;
        for _ in 0..4 {
            trust = monitor.update(500.0, 0.05, 0.0, 1e-6, SKID_BANDWIDTH).trust;
        }
        assert_eq!(trust, 0.0);
        // consistent again: the running NIS settles within a few samples, then the trust
        // climbs by T / RECOVERY_S per sample
        let steps_to_full =
            (0..100).position(|_| monitor.update(3.0, 0.05, 0.0, 1e-6, SKID_BANDWIDTH).trust >= 1.0);
        let steps = steps_to_full.unwrap();
        assert!((20..=35).contains(&steps), "{steps}");
    }

    #[test]
    fn a_skid_swinging_faster_than_the_bandwidth_gets_no_weight() {
        // a clear skid of 50 mm/s swinging at omega, its rate exact: the weight of the band
        let weight_at = |omega: f64| {
            let mut monitor = Consistency::new(0.2, 0.1);
            let mut weight = 0.0;
            for k in 0..300 {
                let t = 0.1 * k as f64;
                let (eta, eta_rate) = (0.05 * (omega * t).sin(), 0.05 * omega * (omega * t).cos());
                weight = monitor.update(3.0, eta, eta_rate, 1e-8, SKID_BANDWIDTH).skid_weight;
            }
            weight
        };
        let slow = weight_at(0.5);
        assert!(slow > 0.99, "{slow}");
        let ringing = weight_at(4.5);
        assert!(ringing < 0.1, "{ringing}");
        // a steady skid has no rate: full weight
        let mut monitor = Consistency::new(0.2, 0.1);
        let mut weight = 0.0;
        for _ in 0..100 {
            weight = monitor.update(3.0, 0.05, 0.0, 1e-8, SKID_BANDWIDTH).skid_weight;
        }
        assert!(weight > 0.99, "{weight}");
    }

    #[test]
    fn a_skid_within_its_noise_or_at_its_bound_gets_no_weight() {
        // noise-level skid: std 0.01, values of about 0.005
        let mut monitor = Consistency::new(0.2, 0.1);
        let mut weight = 1.0;
        for k in 0..100 {
            let eta = if k % 2 == 0 { 0.005 } else { -0.005 };
            weight = monitor.update(3.0, eta, 0.0, 1e-4, SKID_BANDWIDTH).skid_weight;
        }
        assert!(weight < 0.1, "{weight}");
        // a clear skid: full weight
        let mut monitor = Consistency::new(0.2, 0.1);
        for _ in 0..100 {
            weight = monitor.update(3.0, 0.05, 0.0, 1e-6, SKID_BANDWIDTH).skid_weight;
        }
        assert!(weight > 0.99, "{weight}");
        // the same skid pinned at the bound: none
        let pinned = monitor.update(3.0, 0.2, 0.0, 1e-6, SKID_BANDWIDTH).skid_weight;
        assert_eq!(pinned, 0.0);
    }
}
