//! The controller as a user runs it: the MAC law ([`MacLaw`]) together with where its skid
//! velocity comes from — ignored, told at every step (seed eq. 28), or estimated online from
//! the measured poses ([`SkidEstimator`]).

use crate::consistency::Reliance;
use crate::error::Error;
use crate::estimator::{ImuSample, SkidEstimate, SkidEstimator};
use crate::grip_hold::GripHold;
use crate::mac::{MacLaw, MacStep, SkidForecast};
use crate::output::wrap_angle;
use crate::wheel_bias::WheelBias;

/// How close to a limit of the admissible inputs a command counts as on it (the solve's
/// projection lands on the boundary to rounding).
const BOUNDARY_TOLERANCE: f64 = 1e-9;

/// Where the law's `eta` comes from.
#[derive(Clone, Debug)]
pub enum SkidSource {
    /// `eta = 0` in the model: the seed's nominal, non-skidding model (eq. 4).
    Ignore,
    /// `eta(k)` is given at every step (eq. 27-28); its rate is the difference of the last two.
    Known {
        /// The value given at the previous step.
        previous: Option<f64>,
    },
    /// `eta` and its rate are estimated from the measured poses.
    Estimate(Box<SkidEstimator>),
}

/// What a measured pose holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Measurement {
    /// An absolute position and a heading.
    Pose,
    /// A heading; the position is dead-reckoned and does not inform the skid estimate.
    HeadingOnly,
}

/// How the law's model carries `eta` over its prediction horizon.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SkidRate {
    /// `eta(k)` held over every step, as eq. 27 writes it.
    Hold,
    /// `eta(k)` extrapolated with its rate (estimated, or from the told sequence).
    Extrapolate,
}

impl SkidSource {
    /// The mode's name: `"ignore"`, `"known"` or `"estimate"`.
    pub fn name(&self) -> &'static str {
        match self {
            SkidSource::Ignore => "ignore",
            SkidSource::Known { .. } => "known",
            SkidSource::Estimate(_) => "estimate",
        }
    }
}

/// What the robot's sensors gave at one sample.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sensed {
    /// The measured pose `[x, y, theta]`.
    pub pose: [f64; 3],
    /// `eta(k)` when told ([`SkidSource::Known`]) [m/s].
    pub eta: Option<f64>,
    /// The `[v, w]` the wheel encoders measured over the last period.
    pub odometry: Option<[f64; 2]>,
    /// The IMU's sample of the last period.
    pub imu: Option<ImuSample>,
    /// Whether `pose` holds an absolute position or only a heading.
    pub measurement: Measurement,
}

impl Sensed {
    /// A pose with a position fix and nothing else.
    pub fn pose(pose: [f64; 3]) -> Self {
        Self { pose, eta: None, odometry: None, imu: None, measurement: Measurement::Pose }
    }
}

/// One step of the tracker.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TrackerStep {
    /// The law's step: command, applied command, solve report.
    pub step: MacStep,
    /// The skid the law used (eta at this sample and its rate).
    pub skid: SkidForecast,
    /// The estimator's output, in the estimating mode.
    pub estimate: Option<SkidEstimate>,
}

/// The MAC law with its source of skid.
#[derive(Clone, Debug)]
pub struct MacTracker {
    law: MacLaw,
    skid: SkidSource,
    rate: SkidRate,
    last_moved: Option<[f64; 2]>,
    /// The command issued at the last step.
    last_command: Option<[f64; 2]>,
    /// The estimate's hold at the grip, when estimating with a hold time.
    grip_hold: Option<GripHold>,
    /// The wheels' learned speed error, when estimating with its time constant.
    wheel_bias: Option<WheelBias>,
}

impl MacTracker {
    /// Combines a law and a skid source.
    pub fn new(law: MacLaw, skid: SkidSource, rate: SkidRate) -> Self {
        Self { law, skid, rate, last_moved: None, last_command: None, grip_hold: None, wheel_bias: None }
    }

    /// The same tracker with the estimate held back while the robot works at its grip
    /// ([`crate::grip_hold`]).
    pub fn with_grip_hold(mut self, grip_hold: GripHold) -> Self {
        self.grip_hold = Some(grip_hold);
        self
    }

    /// The same tracker with the wheels' steady speed error learned from the odometry and
    /// taken off the command ([`crate::wheel_bias`]).
    pub fn with_wheel_bias(mut self, wheel_bias: WheelBias) -> Self {
        self.wheel_bias = Some(wheel_bias);
        self
    }

    /// The law.
    pub fn law(&self) -> &MacLaw {
        &self.law
    }

    /// The skid source.
    pub fn skid(&self) -> &SkidSource {
        &self.skid
    }

    /// Forgets all state: queued commands, online model, warm start, skid estimate.
    pub fn reset(&mut self) {
        self.law.reset();
        match &mut self.skid {
            SkidSource::Estimate(estimator) => estimator.reset(),
            SkidSource::Known { previous } => *previous = None,
            SkidSource::Ignore => {}
        }
        self.last_moved = None;
        self.last_command = None;
        if let Some(hold) = &mut self.grip_hold {
            hold.reset();
        }
        if let Some(bias) = &mut self.wheel_bias {
            bias.reset();
        }
    }

    /// One control step from what was `sensed`. Its `eta` must be given exactly when the source
    /// is [`SkidSource::Known`].
    /// When estimating, the law works from the filtered pose and the estimated skid, each as
    /// far as the estimator's consistency monitor relies on them ([`crate::consistency`]); the
    /// estimator's process input over the last period is `odometry` (the `[v, w]` the wheels
    /// measured) when given, else the mean wheel speeds the law's model gives the command it
    /// applied (the command itself for ideal wheels). `measurement` says
    /// whether `pose` holds an absolute position or only a heading (with a dead-reckoned
    /// position, which cannot show skid). `imu` is the IMU's sample of the last period, which
    /// the estimator fuses when configured to; the other skid sources do not use it. With the
    /// wheels' speed error learned ([`crate::wheel_bias`]), the command is the law's less it.
    pub fn step(
        &mut self,
        sensed: &Sensed,
        reference_now: &[f64; 3],
        reference_next: &[f64; 3],
    ) -> Result<TrackerStep, Error> {
        let Sensed { pose, eta, odometry, imu, measurement } = sensed;
        let (pose, eta, odometry, imu, measurement) = (pose, *eta, *odometry, *imu, *measurement);
        if let Some(measured) = &odometry {
            crate::error::check_finite("odometry", measured)?;
        }
        let period = self.law.settings().period;
        let (pose_used, mut skid, estimate) = match (&mut self.skid, eta) {
            (SkidSource::Ignore, None) => (*pose, SkidForecast::default(), None),
            (SkidSource::Known { previous }, Some(eta)) => {
                let eta_rate = previous.map_or(0.0, |p| (eta - p) / period);
                *previous = Some(eta);
                (*pose, SkidForecast { eta, eta_rate, trust: 1.0 }, None)
            }
            (SkidSource::Estimate(estimator), None) => {
                let moved = odometry.or(self.last_moved);
                let estimate = match measurement {
                    Measurement::Pose => estimator.update(pose, moved.as_ref(), imu.as_ref())?,
                    Measurement::HeadingOnly => {
                        estimator.update_heading_only(pose, moved.as_ref(), imu.as_ref())?
                    }
                };
                let Reliance { trust, skid_weight } = estimate.reliance;
                let held = self.grip_hold.as_ref().is_some_and(GripHold::holding);
                let (trust, skid_weight) = if held { (0.0, 0.0) } else { (trust, skid_weight) };
                let skid = SkidForecast {
                    eta: skid_weight * estimate.eta,
                    eta_rate: skid_weight * estimate.eta_rate,
                    trust,
                };
                (relied_pose(pose, &estimate.pose, trust), skid, Some(estimate))
            }
            (source, given) => {
                return Err(Error::Inconsistent {
                    name: "eta",
                    reason: match given {
                        Some(_) => format!("given, but skid = {:?} does not use it", source.name()),
                        None => "skid = \"known\" needs eta at every step".into(),
                    },
                })
            }
        };
        if self.rate == SkidRate::Hold {
            skid.eta_rate = 0.0;
        }
        let calm = self.grip_hold.as_ref().is_none_or(GripHold::calm);
        let trusted = estimate.as_ref().is_some_and(|e| e.reliance.trust >= 1.0);
        if let (Some(bias), Some(measured), Some(moved), true) =
            (&mut self.wheel_bias, odometry, self.last_moved, trusted && calm && imu.is_none())
        {
            bias.learn(&measured, &moved);
        }
        let mut step = self.law.step(&pose_used, reference_now, reference_next, skid)?;
        if let Some(bias) = &self.wheel_bias {
            let bounds = self.law.settings().bounds;
            let admissible = self.last_command.map_or(bounds, |previous| bounds.around(&previous));
            step.control = bias.command(&step.control, &admissible);
        }
        self.last_command = Some(step.control);
        self.last_moved = Some(step.moved);
        if let Some(hold) = &mut self.grip_hold {
            let planes = self.law.settings().bounds.planes();
            let on_boundary = planes.iter().any(|plane| plane.violation(&step.control) > -BOUNDARY_TOLERANCE);
            hold.record(&step.control, on_boundary);
        }
        Ok(TrackerStep { step, skid, estimate })
    }
}

/// The pose the law works from: the filtered one as far as it is trusted, the measured one
/// for the rest (the nominal law of eq. 4 with no trust), headings blended modulo a turn.
fn relied_pose(measured: &[f64; 3], filtered: &[f64; 3], trust: f64) -> [f64; 3] {
    if trust >= 1.0 {
        return *filtered;
    }
    let doubt = 1.0 - trust;
    [
        filtered[0] + doubt * (measured[0] - filtered[0]),
        filtered[1] + doubt * (measured[1] - filtered[1]),
        filtered[2] + doubt * wrap_angle(measured[2] - filtered[2]),
    ]
}
