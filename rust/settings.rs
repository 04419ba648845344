//! Every setting of the controller in one place: [`ControllerSettings`], one field per key of
//! the configuration's `[robot]`, `[controller]` and `[estimator]` sections (and one keyword
//! of the Python `MacController`), each with its unit, default and allowed range.
//!
//! This is the owner: the Python package reads the defaults, ranges and descriptions from
//! [`SETTINGS`] (through `mactrack._core.settings_schema`), the configuration file maps its
//! keys to these fields one to one, and [`ControllerSettings::validate`] is the one check of
//! every value. Defaults that depend on other settings (the lateral time constant) are
//! resolved here too. A new setting is one entry of the `controller_settings!` table below.

use core::fmt;

use crate::bounds::{InputBounds, RateLimit, WheelLimit};
use crate::error::Error;
use crate::estimator::{EstimatorSettings, ImuNoise, SkidEstimator};
use crate::grip_hold::GripHold;
use crate::mac::{MacLaw, MacSettings, Prediction, ReferenceForm, MAX_DELAY_STEPS};
use crate::output::OutputMap;
use crate::solve::SolverSettings;
use crate::taylor::MAX_ORDER;
use crate::tracker::{MacTracker, SkidRate, SkidSource};
use crate::wheel_bias::WheelBias;

/// The section of the configuration file a setting belongs to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Section {
    /// `[robot]`: geometry and limits.
    Robot,
    /// `[controller]`: the MAC law and its skid source.
    Controller,
    /// `[estimator]`: the online skid estimator.
    Estimator,
}

impl Section {
    /// The section's name in the configuration file.
    pub fn name(self) -> &'static str {
        match self {
            Section::Robot => "robot",
            Section::Controller => "controller",
            Section::Estimator => "estimator",
        }
    }
}

/// The type of a setting's value.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SettingKind {
    /// A finite number.
    Number,
    /// A finite number, or absent.
    OptionalNumber,
    /// An integer.
    Integer,
    /// `true` or `false`.
    Flag,
    /// One of the names.
    Choice(&'static [&'static str]),
    /// Three finite numbers.
    Numbers3,
}

/// A setting's value, as it crosses to the configuration file and to Python.
#[derive(Clone, Debug, PartialEq)]
pub enum SettingValue {
    /// A number.
    Number(f64),
    /// An integer.
    Integer(i64),
    /// A flag.
    Flag(bool),
    /// One of a choice's names.
    Choice(String),
    /// Three numbers.
    Numbers3([f64; 3]),
    /// No value (an optional number left out).
    Absent,
}

impl fmt::Display for SettingValue {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SettingValue::Number(x) => write!(f, "{x}"),
            SettingValue::Integer(n) => write!(f, "{n}"),
            SettingValue::Flag(b) => write!(f, "{b}"),
            SettingValue::Choice(name) => write!(f, "{name:?}"),
            SettingValue::Numbers3([a, b, c]) => write!(f, "[{a}, {b}, {c}]"),
            SettingValue::Absent => write!(f, "absent"),
        }
    }
}

/// A Rust type a setting can have: its kind and its conversions.
pub trait SettingType: Sized + Copy {
    /// The kind of value.
    const KIND: SettingKind;
    /// The value as it crosses the boundary.
    fn to_value(self) -> SettingValue;
    /// The setting from a value of the right kind; `name` and `expected` make the error.
    fn from_value(name: &'static str, value: SettingValue, expected: &'static str) -> Result<Self, Error>;
    /// Whether every number in it is finite.
    fn is_finite(&self) -> bool {
        true
    }
}

fn wrong(name: &'static str, value: SettingValue, expected: &'static str) -> Error {
    Error::Invalid { name, value: value.to_string(), expected: expected.into() }
}

impl SettingType for f64 {
    const KIND: SettingKind = SettingKind::Number;
    fn to_value(self) -> SettingValue {
        SettingValue::Number(self)
    }
    fn from_value(name: &'static str, value: SettingValue, expected: &'static str) -> Result<Self, Error> {
        match value {
            SettingValue::Number(x) => Ok(x),
            SettingValue::Integer(n) => Ok(n as f64),
            other => Err(wrong(name, other, expected)),
        }
    }
    fn is_finite(&self) -> bool {
        f64::is_finite(*self)
    }
}

impl SettingType for Option<f64> {
    const KIND: SettingKind = SettingKind::OptionalNumber;
    fn to_value(self) -> SettingValue {
        self.map_or(SettingValue::Absent, SettingValue::Number)
    }
    fn from_value(name: &'static str, value: SettingValue, expected: &'static str) -> Result<Self, Error> {
        match value {
            SettingValue::Absent => Ok(None),
            other => f64::from_value(name, other, expected).map(Some),
        }
    }
    fn is_finite(&self) -> bool {
        self.is_none_or(f64::is_finite)
    }
}

impl SettingType for usize {
    const KIND: SettingKind = SettingKind::Integer;
    fn to_value(self) -> SettingValue {
        SettingValue::Integer(self as i64)
    }
    fn from_value(name: &'static str, value: SettingValue, expected: &'static str) -> Result<Self, Error> {
        match value {
            SettingValue::Integer(n) if n >= 0 => Ok(n as usize),
            other => Err(wrong(name, other, expected)),
        }
    }
}

impl SettingType for bool {
    const KIND: SettingKind = SettingKind::Flag;
    fn to_value(self) -> SettingValue {
        SettingValue::Flag(self)
    }
    fn from_value(name: &'static str, value: SettingValue, expected: &'static str) -> Result<Self, Error> {
        match value {
            SettingValue::Flag(b) => Ok(b),
            other => Err(wrong(name, other, expected)),
        }
    }
}

impl SettingType for [f64; 3] {
    const KIND: SettingKind = SettingKind::Numbers3;
    fn to_value(self) -> SettingValue {
        SettingValue::Numbers3(self)
    }
    fn from_value(name: &'static str, value: SettingValue, expected: &'static str) -> Result<Self, Error> {
        match value {
            SettingValue::Numbers3(values) => Ok(values),
            other => Err(wrong(name, other, expected)),
        }
    }
    fn is_finite(&self) -> bool {
        self.iter().all(|x| x.is_finite())
    }
}

/// A setting that is one of a few names.
macro_rules! choice_setting {
    ($(#[doc = $doc:literal])* $name:ident { $($(#[doc = $vdoc:literal])* $variant:ident => $text:literal),+ $(,)? }) => {
        $(#[doc = $doc])*
        #[derive(Clone, Copy, Debug, PartialEq, Eq)]
        pub enum $name {
            $($(#[doc = $vdoc])* $variant),+
        }

        impl $name {
            /// The names, in order.
            pub const NAMES: &'static [&'static str] = &[$($text),+];

            /// The choice's name.
            pub fn name(self) -> &'static str {
                match self {
                    $($name::$variant => $text),+
                }
            }
        }

        impl SettingType for $name {
            const KIND: SettingKind = SettingKind::Choice(Self::NAMES);
            fn to_value(self) -> SettingValue {
                SettingValue::Choice(self.name().to_string())
            }
            fn from_value(name: &'static str, value: SettingValue, expected: &'static str) -> Result<Self, Error> {
                if let SettingValue::Choice(text) = &value {
                    $(if text == $text {
                        return Ok($name::$variant);
                    })+
                }
                Err(wrong(name, value, expected))
            }
        }
    };
}

choice_setting! {
    /// The controlled output (eq. 12).
    OutputChoice {
        /// Point C, `c` ahead of H: a square, invertible one-step map.
        Point => "point",
        /// The pose, weighted least squares (the seed-literal formulation).
        Pose => "pose",
    }
}

choice_setting! {
    /// The form of eq. 21.
    ReferenceChoice {
        /// The gap to the moving reference shrinks by `epsilon` per step.
        Tracking => "tracking",
        /// Eq. 21 as written, `y_d = (1 - epsilon) y_sp + epsilon yhat`.
        Setpoint => "setpoint",
    }
}

choice_setting! {
    /// Where the model state `x_m(k)` of eq. 20 comes from.
    PredictionChoice {
        /// The measured (or filtered) pose.
        Measured => "measured",
        /// The seed's online simulation of eq. 12.
        OpenLoop => "open-loop",
    }
}

choice_setting! {
    /// Where the law's skid velocity comes from.
    SkidChoice {
        /// `eta = 0` (eq. 4).
        Ignore => "ignore",
        /// Told `eta(k)` at every step (eq. 28).
        Known => "known",
        /// Estimated online from the measured poses.
        Estimate => "estimate",
    }
}

choice_setting! {
    /// How `eta` is carried over the prediction horizon.
    SkidRateChoice {
        /// Extrapolated with its rate.
        Extrapolate => "extrapolate",
        /// Held, as eq. 27 writes it.
        Hold => "hold",
    }
}

/// What is known of one setting.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SettingInfo {
    /// The key in its section and the Python keyword.
    pub name: &'static str,
    /// The configuration section.
    pub section: Section,
    /// The kind of value.
    pub kind: SettingKind,
    /// The unit, empty for none.
    pub unit: &'static str,
    /// The allowed values, in words.
    pub expected: &'static str,
    /// What it does.
    pub doc: &'static str,
}

/// The table of settings: the struct, its `Default`, [`SETTINGS`], access by name and the
/// range check of every field, from one entry per setting.
macro_rules! controller_settings {
    ($(
        $(#[doc = $doc:literal])+
        [$section:ident] $key:literal $field:ident : $ty:ty = $default:expr,
            unit $unit:literal, expected $expected:expr, check $check:expr;
    )+) => {
        /// Every setting of the controller (module docs). Build one with `..Default::default()`
        /// and check it with [`ControllerSettings::validate`]; [`ControllerSettings::tracker`]
        /// does both and builds the controller.
        #[derive(Clone, Copy, Debug, PartialEq)]
        pub struct ControllerSettings {
            $($(#[doc = $doc])+ pub $field: $ty,)+
        }

        impl Default for ControllerSettings {
            fn default() -> Self {
                Self { $($field: $default,)+ }
            }
        }

        /// One entry per setting, in the order of the configuration reference.
        pub const SETTINGS: &[SettingInfo] = &[$(
            SettingInfo {
                name: $key,
                section: Section::$section,
                kind: <$ty as SettingType>::KIND,
                unit: $unit,
                expected: $expected,
                doc: concat!($($doc, "\n"),+),
            },
        )+];

        impl ControllerSettings {
            /// The value of the setting `name`, or `None` for an unknown name.
            pub fn get(&self, name: &str) -> Option<SettingValue> {
                match name {
                    $($key => Some(self.$field.to_value()),)+
                    _ => None,
                }
            }

            /// Sets the setting `name`; its range is checked by [`Self::validate`].
            pub fn set(&mut self, name: &str, value: SettingValue) -> Result<(), Error> {
                match name {
                    $($key => {
                        self.$field = <$ty as SettingType>::from_value($key, value, $expected)?;
                        Ok(())
                    })+
                    _ => Err(Error::Inconsistent {
                        name: "settings",
                        reason: format!("{name:?} is not a setting"),
                    }),
                }
            }

            /// The range of every field on its own.
            fn check_each(&self) -> Result<(), Error> {
                $({
                    let allowed: fn(&$ty) -> bool = $check;
                    if !(SettingType::is_finite(&self.$field) && allowed(&self.$field)) {
                        return Err(Error::Invalid {
                            name: $key,
                            value: self.$field.to_value().to_string(),
                            expected: $expected.into(),
                        });
                    }
                })+
                Ok(())
            }
        }
    };
}

/// The range of `c`, which only the point output needs.
const C_EXPECTED: &str = "a number > 0 [m] (H to C, seed Fig. 1) with output = \"point\"";

fn positive(x: &f64) -> bool {
    *x > 0.0
}

fn non_negative(x: &f64) -> bool {
    *x >= 0.0
}

fn absent_or_positive(x: &Option<f64>) -> bool {
    x.is_none_or(|x| x > 0.0)
}

fn any<T>(_: &T) -> bool {
    true
}

controller_settings! {
    /// Wheel radius `r` (seed eq. 2-3).
    [Robot] "wheel_radius" wheel_radius: f64 = 0.05,
        unit "m", expected "a number > 0 [m]", check positive;
    /// Distance `l` between the wheels (seed eq. 2-3).
    [Robot] "axle_length" axle_length: f64 = 0.30,
        unit "m", expected "a number > 0 [m]", check positive;
    /// Distance `c` from H to the controlled point C on the axis of symmetry (seed Fig. 1);
    /// used by the point output only.
    [Robot] "c" c: f64 = 0.10,
        unit "m", expected C_EXPECTED, check any;
    /// Largest speed `|v|` the law commands.
    [Robot] "v_max" v_max: f64 = 1.0,
        unit "m/s", expected "a number > 0 [m/s]", check positive;
    /// Largest turn rate `|w|` the law commands.
    [Robot] "w_max" w_max: f64 = 3.0,
        unit "rad/s", expected "a number > 0 [rad/s]", check positive;
    /// Largest wheel angular speed `|v +- w l / 2| / r`; absent: no wheel-speed limit. A
    /// robot's top speed is `min(v_max, wheel_radius * wheel_speed_max)`.
    [Robot] "wheel_speed_max" wheel_speed_max: Option<f64> = None,
        unit "rad/s", expected "a number > 0 [rad/s], or absent for no wheel-speed limit",
        check absent_or_positive;
    /// Largest change of `v` per second; absent: no limit.
    [Robot] "accel_max" accel_max: Option<f64> = None,
        unit "m/s^2", expected "a number > 0 [m/s^2], or absent for no limit", check absent_or_positive;
    /// Largest change of `w` per second; absent: no limit.
    [Robot] "angular_accel_max" angular_accel_max: Option<f64> = None,
        unit "rad/s^2", expected "a number > 0 [rad/s^2], or absent for no limit", check absent_or_positive;
    /// Time constant of the wheels' speed loops (first order, time to 63 %); 0: ideal wheels.
    /// Absent: not known. H's lateral correction is on by default only for ideal wheels.
    [Robot] "wheel_time_constant" wheel_time_constant: Option<f64> = None,
        unit "s", expected "a number >= 0 [s] (0: ideal wheels), or absent when not known",
        check |tau| tau.is_none_or(|tau| (0.0..=1.0).contains(&tau));
    /// Coulomb friction of the floor under the tyres: the skid estimate changes no faster
    /// than the grip lets the robot accelerate sideways (`grip_acceleration`), and `epsilon`'s
    /// default closes the gap no faster than the grip allows. Absent: not known (no bound on
    /// the skid's rate; `epsilon` assumes a floor of friction 0.3).
    [Robot] "friction" friction: Option<f64> = None,
        unit "", expected "a number > 0 (Coulomb friction), or absent when not known",
        check |mu| mu.is_none_or(|mu| mu > 0.0 && mu <= 5.0);

    /// Sampling period `T`.
    [Controller] "T" period: f64 = 0.1,
        unit "s", expected "a number with 0 < T <= 10 [s]", check |t| *t > 0.0 && *t <= 10.0;
    /// Truncation order `M` of the Taylor map (eq. 8).
    [Controller] "order" order: usize = 3,
        unit "", expected "an integer with 1 <= order <= 20", check |m| (1..=MAX_ORDER).contains(m);
    /// Filter parameter of the reference trajectory (eq. 21): the share of the gap to the
    /// reference left after each step. Absent: the larger of 0.5 and `exp(-T / tau)`, `tau =
    /// sqrt(0.15 m / (mu g 0.75))`, so that closing a 0.15 m gap asks for about the grip's
    /// acceleration (`friction` mu, 0.3 when not given): 0.68 by default, 0.80 on friction 0.1.
    [Controller] "epsilon" epsilon: Option<f64> = None,
        unit "", expected "a number with 0 <= epsilon < 1, or absent for its default",
        check |e| e.is_none_or(|e| (0.0..1.0).contains(&e));
    /// The controlled output: `"point"` (point C, a square system) or `"pose"` (the full pose,
    /// weighted least squares: the seed-literal formulation).
    [Controller] "output" output: OutputChoice = OutputChoice::Point,
        unit "", expected "one of \"point\", \"pose\"", check any;
    /// Weights of the x, y and heading errors for `output = "pose"`.
    [Controller] "pose_weights" pose_weights: [f64; 3] = [1.0, 1.0, 1.0],
        unit "1/m, 1/m, 1/rad", expected "3 numbers [1/m, 1/m, 1/rad], the first two > 0, the third >= 0",
        check |w| w[0] > 0.0 && w[1] > 0.0 && w[2] >= 0.0;
    /// The form of eq. 21: `"tracking"` (the gap to the moving reference shrinks by
    /// `epsilon` per step) or `"setpoint"` (eq. 21 as written).
    [Controller] "reference" reference: ReferenceChoice = ReferenceChoice::Tracking,
        unit "", expected "one of \"tracking\", \"setpoint\"", check any;
    /// The model state `x_m(k)`: `"measured"` (the measured or filtered pose) or
    /// `"open-loop"` (the seed's online simulation, eq. 12).
    [Controller] "prediction" prediction: PredictionChoice = PredictionChoice::Measured,
        unit "", expected "one of \"measured\", \"open-loop\"", check any;
    /// Turn the reference heading by the crab angle `asin(eta / v_r)` under skid.
    [Controller] "crab" crab: bool = true,
        unit "", expected "true or false", check any;
    /// Time constant `tau` of H's lateral correction: the reference heading also turns by
    /// `-e_lat / (v_r tau)`; 0 turns it off. Absent: `1.5 T` with `skid = "estimate"` and
    /// ideal wheels (`wheel_time_constant = 0`), else 0.
    [Controller] "lateral_time_constant" lateral_time_constant: Option<f64> = None,
        unit "s", expected "0 (off) or a number >= T [s], or absent for its default",
        check |tau| tau.is_none_or(|tau| tau >= 0.0);
    /// Where the law's skid velocity comes from: `"ignore"` (eq. 4), `"known"` (told
    /// `eta(k)` at every step, eq. 28) or `"estimate"` (online, from the measured poses).
    [Controller] "skid" skid: SkidChoice = SkidChoice::Estimate,
        unit "", expected "one of \"ignore\", \"known\", \"estimate\"", check any;
    /// `eta` over the prediction horizon: `"extrapolate"` with its rate, or `"hold"` (eq. 27).
    [Controller] "skid_rate" skid_rate: SkidRateChoice = SkidRateChoice::Extrapolate,
        unit "", expected "one of \"extrapolate\", \"hold\"", check any;
    /// Input delay `d` of the robot; the relative order is `sigma = d + 1` (eq. 13).
    [Controller] "delay_steps" delay_steps: usize = 0,
        unit "samples", expected "an integer with 0 <= delay_steps <= 50", check |d| *d <= MAX_DELAY_STEPS;
    /// The skid bound `rho` of eq. 5: the estimate stays in `[-rho, rho]`.
    [Controller] "rho" rho: f64 = 0.2,
        unit "m/s", expected "a number > 0 [m/s] (the skid bound of eq. 5)", check positive;
    /// Iteration cap of the solve of eq. 24, per start.
    [Controller] "max_iterations" max_iterations: usize = 50,
        unit "", expected "an integer with 1 <= max_iterations <= 1000", check |n| (1..=1000).contains(n);
    /// The solve has converged when its estimated error is below `step_tolerance (1 + |u|)`.
    [Controller] "step_tolerance" step_tolerance: f64 = 1e-10,
        unit "", expected "a number > 0", check positive;

    /// Standard deviation of the absolute position fix the filter assumes. Absent: learned
    /// online from the fixes themselves (a configuration gives its `[sensors]` noise).
    [Estimator] "position_noise" position_noise: Option<f64> = None,
        unit "m", expected "a number > 0 [m] (std of the position fix)", check absent_or_positive;
    /// Standard deviation of the heading measurement the filter assumes. Absent: learned
    /// online from the headings (a configuration gives its `[sensors]` noise).
    [Estimator] "heading_noise_deg" heading_noise_deg: Option<f64> = None,
        unit "deg", expected "a number > 0 [deg] (std of the heading)", check absent_or_positive;
    /// Steps in the skid: spectral density of the white noise on `eta`.
    [Estimator] "eta_noise" eta_noise: f64 = 0.001,
        unit "m/s/sqrt(s)", expected "a number >= 0 [m/s/sqrt(s)]", check non_negative;
    /// Kinks in the skid: spectral density of the white noise on its rate.
    [Estimator] "eta_rate_noise" eta_rate_noise: f64 = 0.003,
        unit "m/s^2/sqrt(s)", expected "a number >= 0 [m/s^2/sqrt(s)]", check non_negative;
    /// Smooth change of the skid: spectral density of the white noise on its acceleration.
    [Estimator] "eta_jerk_noise" eta_jerk_noise: f64 = 0.01,
        unit "m/s^3/sqrt(s)", expected "a number >= 0 [m/s^3/sqrt(s)]", check non_negative;
    /// The least unmodelled motion of the position (across the track; along it the
    /// odometry's learned slip adds to it): spectral density of the noise.
    [Estimator] "position_process_noise" position_process_noise: f64 = 0.0001,
        unit "m/sqrt(s)", expected "a number >= 0 [m/sqrt(s)]", check non_negative;
    /// The least unmodelled turning (the odometry's learned yaw shortfall adds to it):
    /// spectral density of the noise on the heading.
    [Estimator] "heading_process_noise" heading_process_noise: f64 = 0.0001,
        unit "rad/sqrt(s)", expected "a number >= 0 [rad/sqrt(s)]", check non_negative;
    /// Fuse an IMU's samples when `step` is given them (`imu=`): the gyro as the yaw rate,
    /// the lateral accelerometer as a measurement of the skid's rate, their biases estimated.
    [Estimator] "use_imu" use_imu: bool = true,
        unit "", expected "true or false", check any;
    /// Standard deviation of the gyro's mean over a period the filter assumes. Absent: a
    /// configuration's `[sensors.imu] gyro_noise`, else a typical MEMS gyro's 0.002 rad/s.
    [Estimator] "gyro_noise" gyro_noise: Option<f64> = None,
        unit "rad/s", expected "a number > 0 [rad/s], or absent for its default", check absent_or_positive;
    /// Standard deviation of the accelerometer's mean over a period the filter assumes.
    /// Absent: a configuration's `[sensors.imu] accel_noise`, else a typical 0.01 m/s^2.
    [Estimator] "accel_noise" accel_noise: Option<f64> = None,
        unit "m/s^2", expected "a number > 0 [m/s^2], or absent for its default", check absent_or_positive;
    /// How fast the gyro's bias may drift: spectral density of its random walk.
    [Estimator] "gyro_bias_walk" gyro_bias_walk: f64 = 0.0002,
        unit "rad/s/sqrt(s)", expected "a number >= 0 [rad/s/sqrt(s)]", check non_negative;
    /// How fast the accelerometer's bias may drift: spectral density of its random walk.
    [Estimator] "accel_bias_walk" accel_bias_walk: f64 = 0.002,
        unit "m/s^2/sqrt(s)", expected "a number >= 0 [m/s^2/sqrt(s)]", check non_negative;
    /// `eta_jerk_noise` for a period whose IMU sample is fused: the accelerometer measures the
    /// skid's rate, so the skid may be modelled as changing faster and followed with less lag.
    [Estimator] "eta_jerk_noise_with_imu" eta_jerk_noise_with_imu: f64 = 0.1,
        unit "m/s^3/sqrt(s)", expected "a number >= 0 [m/s^3/sqrt(s)]", check non_negative;
    /// How long the law runs as if ignoring the skid after the robot has worked at its grip
    /// (half the commands of the last second on an input limit or asking a centripetal load
    /// above half the grip, with `friction` or the assumed 0.3): a skid read then is the
    /// robot's own slide (`grip_hold` module docs). 0: the estimate is always used.
    [Estimator] "grip_hold_time" grip_hold_time: f64 = 4.0,
        unit "s", expected "a number >= 0 [s] (0: never held)", check non_negative;
    /// Time constant over which the wheels' steady speed error (what the odometry measures
    /// beyond the speeds the law's model commanded) is learned and taken off the command
    /// (`wheel_bias` module docs). 0: not learned.
    [Estimator] "wheel_bias_time_constant" wheel_bias_time_constant: f64 = 6.0,
        unit "s", expected "0 (not learned) or a number >= T [s]", check non_negative;
}

/// The lateral time constant with the skid estimate and ideal wheels, in sampling periods.
pub const LATERAL_TIME_CONSTANT_PERIODS: f64 = 1.5;
/// A typical MEMS gyro's noise of its mean over 0.1 s [rad/s] (DU ROBO protocol 1.1).
pub const TYPICAL_GYRO_NOISE: f64 = 0.002;
/// A typical MEMS accelerometer's noise of its mean over 0.1 s [m/s^2].
pub const TYPICAL_ACCEL_NOISE: f64 = 0.01;
/// The largest gyro bias expected [rad/s] (DU ROBO protocol 1.1).
pub const GYRO_BIAS_MAX: f64 = 0.01;
/// The largest accelerometer bias expected [m/s^2].
pub const ACCEL_BIAS_MAX: f64 = 0.05;
/// Gravity [m/s^2].
pub const GRAVITY: f64 = 9.81;
/// The share of the robot's weight assumed on the driven tyres (a caster carries the rest).
pub const TYRE_LOAD_SHARE: f64 = 0.75;
/// `epsilon` on a floor that grips well: half the gap closed per step.
pub const EPSILON_ON_GRIP: f64 = 0.5;
/// The floor `epsilon`'s default assumes when `[robot] friction` is not given: a smooth,
/// dusty indoor floor (vinyl, painted concrete), below what rubber gives on most floors.
pub const ASSUMED_FRICTION: f64 = 0.3;
/// The gap to the reference whose closing sets `epsilon`'s default [m]: the law closes it with
/// the time constant `sqrt(CATCH_UP_GAP / a_grip)`, so that closing a gap of this size asks for
/// about the grip's acceleration `a_grip` (a catch-up from rest, a slide recovered).
pub const CATCH_UP_GAP: f64 = 0.15;

impl ControllerSettings {
    /// Checks every setting and their combinations; the error names the key at fault.
    pub fn validate(&self) -> Result<(), Error> {
        self.check_each()?;
        if self.output == OutputChoice::Point && self.c <= 0.0 {
            return Err(Error::OutOfRange { name: "c", value: self.c, expected: C_EXPECTED });
        }
        self.check_off_or_slower_than_a_period("lateral_time_constant", self.lateral_time_constant(), "off")?;
        self.check_off_or_slower_than_a_period(
            "wheel_bias_time_constant",
            self.wheel_bias_time_constant,
            "not learned",
        )
    }

    /// A time constant `tau` [s] is 0 (`off_means`) or at least the period: the error names
    /// the key `name`.
    fn check_off_or_slower_than_a_period(
        &self,
        name: &'static str,
        tau: f64,
        off_means: &str,
    ) -> Result<(), Error> {
        if tau != 0.0 && tau < self.period {
            return Err(Error::Invalid {
                name,
                value: tau.to_string(),
                expected: format!("0 ({off_means}) or a number >= T = {} [s]", self.period),
            });
        }
        Ok(())
    }

    /// `tau` of H's lateral correction [s], its default resolved. The correction works from
    /// the filtered pose of the skid estimate (it would pass the raw poses' sensor noise of
    /// `"known"` and `"ignore"` to the heading: 0 there), and it asks for turn-rate changes
    /// within a few periods: measured on MuJoCo robots whose wheels lag 30-60 ms, it turned
    /// into oscillation and lost the path at every `tau` tried from `1.5 T` to 1 s on friction
    /// 0.1 (docs/physics.md). So with the estimate it is `1.5 T` for ideal wheels
    /// (`wheel_time_constant = 0`) and off for wheels that lag or whose lag is not known.
    pub fn lateral_time_constant(&self) -> f64 {
        self.lateral_time_constant.unwrap_or(match (self.skid, self.wheel_time_constant) {
            (SkidChoice::Estimate, Some(0.0)) => LATERAL_TIME_CONSTANT_PERIODS * self.period,
            _ => 0.0,
        })
    }

    /// `epsilon` of eq. 21, its default resolved: at least [`EPSILON_ON_GRIP`], and on a
    /// slippery floor `exp(-T / tau)` with `tau = sqrt(CATCH_UP_GAP / a_grip)`, the gap's time
    /// constant at which closing [`CATCH_UP_GAP`] asks for the grip's acceleration `a_grip =
    /// mu g s` (`friction`, or [`ASSUMED_FRICTION`] when not given). On MuJoCo robots of 5-10
    /// kg with 20-60 ms wheel loops, `epsilon = 0.5` from rest on friction 0.1 spun the wheels
    /// and lost the path; 0.8 (this default there) held it (docs/physics.md).
    pub fn epsilon(&self) -> f64 {
        self.epsilon.unwrap_or_else(|| {
            let grip = self.friction.unwrap_or(ASSUMED_FRICTION) * GRAVITY * TYRE_LOAD_SHARE;
            let tau = (CATCH_UP_GAP / grip).sqrt();
            EPSILON_ON_GRIP.max((-self.period / tau).exp())
        })
    }

    /// The largest lateral acceleration the tyres give on a floor of known friction `mu`,
    /// `mu g s` with `s` the load share [`TYRE_LOAD_SHARE`] on the driven tyres [m/s^2].
    pub fn grip_acceleration(&self) -> Option<f64> {
        self.friction.map(|mu| mu * GRAVITY * TYRE_LOAD_SHARE)
    }

    /// The admissible inputs: `|v| <= v_max`, `|w| <= w_max`, the wheel-speed limit and the
    /// acceleration limits per period.
    pub fn input_bounds(&self) -> InputBounds {
        let wheel = self.wheel_speed_max.map(|wheel_speed_max| WheelLimit {
            wheel_radius: self.wheel_radius,
            axle_length: self.axle_length,
            wheel_speed_max,
        });
        let mut bounds = InputBounds::new(self.v_max, self.w_max, wheel);
        if self.accel_max.is_some() || self.angular_accel_max.is_some() {
            let per_period = |limit: Option<f64>| limit.map_or(f64::INFINITY, |a| a * self.period);
            bounds = bounds.with_rate_limit(RateLimit {
                dv_max: per_period(self.accel_max),
                dw_max: per_period(self.angular_accel_max),
            });
        }
        bounds
    }

    /// The settings of the law (validate first).
    pub fn law_settings(&self) -> MacSettings {
        MacSettings {
            period: self.period,
            order: self.order,
            epsilon: self.epsilon(),
            output: match self.output {
                OutputChoice::Point => OutputMap::Point { c: self.c },
                OutputChoice::Pose => OutputMap::Pose { weights: self.pose_weights },
            },
            reference: match self.reference {
                ReferenceChoice::Tracking => ReferenceForm::Tracking,
                ReferenceChoice::Setpoint => ReferenceForm::Setpoint,
            },
            prediction: match self.prediction {
                PredictionChoice::Measured => Prediction::Measured,
                PredictionChoice::OpenLoop => Prediction::OpenLoop,
            },
            crab: self.crab,
            lateral_time_constant: self.lateral_time_constant(),
            delay_steps: self.delay_steps,
            // a lag that is not known is not modelled
            wheel_lag: self.wheel_time_constant.unwrap_or(0.0),
            bounds: self.input_bounds(),
            solver: SolverSettings {
                max_iterations: self.max_iterations as u32,
                step_tolerance: self.step_tolerance,
                ..SolverSettings::default()
            },
        }
    }

    /// The settings of the skid estimator.
    pub fn estimator_settings(&self) -> EstimatorSettings {
        EstimatorSettings {
            period: self.period,
            order: self.order,
            position_noise: self.position_noise,
            heading_noise: self.heading_noise_deg.map(f64::to_radians),
            eta_noise: self.eta_noise,
            eta_rate_noise: self.eta_rate_noise,
            eta_jerk_noise: self.eta_jerk_noise,
            position_process_noise: self.position_process_noise,
            heading_process_noise: self.heading_process_noise,
            rho: self.rho,
            // the skid changes by at most rho per second, and no faster than the tyres' grip
            // lets the robot accelerate sideways
            eta_rate_max: self.grip_acceleration().map_or(self.rho, |grip| grip.min(self.rho)),
            imu: self.use_imu.then_some(ImuNoise {
                gyro_noise: self.gyro_noise.unwrap_or(TYPICAL_GYRO_NOISE),
                accel_noise: self.accel_noise.unwrap_or(TYPICAL_ACCEL_NOISE),
                gyro_bias_walk: self.gyro_bias_walk,
                accel_bias_walk: self.accel_bias_walk,
                eta_jerk_noise: self.eta_jerk_noise_with_imu,
                gyro_bias_max: GYRO_BIAS_MAX,
                accel_bias_max: ACCEL_BIAS_MAX,
            }),
        }
    }

    /// The controller these settings describe: validated, then the law with its skid source.
    pub fn tracker(&self) -> Result<MacTracker, Error> {
        self.validate()?;
        let law = MacLaw::new(self.law_settings())?;
        let source = match self.skid {
            SkidChoice::Ignore => SkidSource::Ignore,
            SkidChoice::Known => SkidSource::Known { previous: None },
            SkidChoice::Estimate => {
                SkidSource::Estimate(Box::new(SkidEstimator::new(self.estimator_settings())))
            }
        };
        let rate = match self.skid_rate {
            SkidRateChoice::Extrapolate => SkidRate::Extrapolate,
            SkidRateChoice::Hold => SkidRate::Hold,
        };
        let mut tracker = MacTracker::new(law, source, rate);
        if self.skid != SkidChoice::Estimate {
            return Ok(tracker);
        }
        if self.grip_hold_time > 0.0 {
            let grip = self.friction.unwrap_or(ASSUMED_FRICTION) * GRAVITY * TYRE_LOAD_SHARE;
            tracker = tracker.with_grip_hold(GripHold::new(grip, self.period, self.grip_hold_time));
        }
        if self.wheel_bias_time_constant > 0.0 {
            let bias = WheelBias::new(self.wheel_bias_time_constant, self.period, &self.input_bounds());
            tracker = tracker.with_wheel_bias(bias);
        }
        Ok(tracker)
    }
}

/// The information on the setting `name`, if there is one.
pub fn setting_info(name: &str) -> Option<&'static SettingInfo> {
    SETTINGS.iter().find(|info| info.name == name)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid_and_build_a_controller() {
        let settings = ControllerSettings::default();
        settings.validate().unwrap();
        let tracker = settings.tracker().unwrap();
        assert_eq!(tracker.skid().name(), "estimate");
        // wheels whose lag is not known: no lateral correction
        assert_eq!(settings.lateral_time_constant(), 0.0);
    }

    #[test]
    fn dependent_default_follows_the_period() {
        // a fixed 0.15 s default would fail its own check with a 0.2 s period
        let ideal = ControllerSettings { period: 0.2, wheel_time_constant: Some(0.0), ..Default::default() };
        ideal.validate().unwrap();
        assert!((ideal.lateral_time_constant() - 0.3).abs() < 1e-15);
        let lagging = ControllerSettings { wheel_time_constant: Some(0.03), ..ideal };
        assert_eq!(lagging.lateral_time_constant(), 0.0);
        let ignoring = ControllerSettings { skid: SkidChoice::Ignore, ..ideal };
        assert_eq!(ignoring.lateral_time_constant(), 0.0);
    }

    #[test]
    fn epsilon_default_closes_the_catch_up_gap_on_the_grip() {
        // the gap's time constant tau = -T / ln(epsilon) must make CATCH_UP_GAP / tau^2 the
        // grip's acceleration mu g s, unless that is faster than half the gap per step
        for (friction, period) in [(Some(0.1), 0.1), (Some(0.05), 0.05), (None, 0.1)] {
            let settings = ControllerSettings { friction, period, ..Default::default() };
            let epsilon = settings.epsilon();
            let tau = -period / epsilon.ln();
            let grip = friction.unwrap_or(ASSUMED_FRICTION) * GRAVITY * TYRE_LOAD_SHARE;
            assert!((CATCH_UP_GAP / (tau * tau) - grip).abs() < 1e-9 * grip, "{friction:?}");
            assert!(epsilon > EPSILON_ON_GRIP && epsilon < 1.0);
        }
        // a floor that grips: the grip would allow more than half the gap per step
        let grippy = ControllerSettings { friction: Some(1.0), ..Default::default() };
        assert_eq!(grippy.epsilon(), EPSILON_ON_GRIP);
        // slipperier floors leave more of the gap per step
        let at = |mu| ControllerSettings { friction: Some(mu), ..Default::default() }.epsilon();
        assert!(at(0.05) > at(0.1) && at(0.1) > at(0.3));
        // a value given is kept, whatever the floor
        let told = ControllerSettings { epsilon: Some(0.2), friction: Some(0.05), ..Default::default() };
        assert_eq!(told.epsilon(), 0.2);
        assert_eq!(told.law_settings().epsilon, 0.2);
    }

    #[test]
    fn every_setting_round_trips_by_name() {
        let settings = ControllerSettings::default();
        for info in SETTINGS {
            let value = settings.get(info.name).unwrap();
            let mut copy = ControllerSettings::default();
            copy.set(info.name, value).unwrap();
            assert_eq!(copy, settings, "{}", info.name);
        }
        assert!(settings.get("no_such_key").is_none());
    }

    #[test]
    fn each_range_error_names_the_key_and_its_value() {
        let mut settings = ControllerSettings::default();
        settings.set("epsilon", SettingValue::Number(1.5)).unwrap();
        assert_eq!(
            settings.validate().unwrap_err().to_string(),
            "epsilon = 1.5: expected a number with 0 <= epsilon < 1, or absent for its default"
        );
        let settings = ControllerSettings { wheel_speed_max: Some(f64::NAN), ..Default::default() };
        assert!(settings.validate().unwrap_err().to_string().starts_with("wheel_speed_max = NaN"));
        let settings = ControllerSettings { lateral_time_constant: Some(0.05), ..Default::default() };
        assert_eq!(
            settings.validate().unwrap_err().to_string(),
            "lateral_time_constant = 0.05: expected 0 (off) or a number >= T = 0.1 [s]"
        );
        let mut settings = ControllerSettings::default();
        let e = settings.set("skid", SettingValue::Choice("sometimes".into())).unwrap_err();
        assert_eq!(
            e.to_string(),
            "skid = \"sometimes\": expected one of \"ignore\", \"known\", \"estimate\""
        );
    }

    #[test]
    fn names_are_unique() {
        for (i, a) in SETTINGS.iter().enumerate() {
            assert!(SETTINGS[i + 1..].iter().all(|b| b.name != a.name), "{} twice", a.name);
        }
    }
}
