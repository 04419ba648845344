//! # mactrack
//!
//! Model Algorithm Control (MAC) path tracking for a differential-drive robot whose
//! nonholonomic constraint is violated by a skid velocity `eta` (seed eq. 5-6).
//!
//! - [`model`]: control-affine models with a disturbance (eq. 7, 26); the skidding unicycle of
//!   eq. 6 is built in.
//! - [`taylor`]: the Taylor-series ZOH discretization `Phi_T^M` (eq. 8-11) of any such model,
//!   any order, with exact derivatives (Taylor-mode automatic differentiation, [`jet`], [`ring`]).
//! - [`output`], [`relative_order`], [`mac`]: the controlled output, the relative order of
//!   eq. 13 and the MAC law (eq. 20-25) with the skid entering the model (eq. 27-28).
//! - [`estimator`], [`tracker`]: online skid estimation, and the law with its source of skid
//!   (ignored, told, estimated).
//! - [`settings`]: every setting of the controller, its unit, default and range, in one place.
//! - [`bounds`], [`solve`]: admissible inputs (a polygon, and the quadratic program on it) and
//!   the bounded Gauss-Newton solve.
//! - [`plant`]: the simulated robot (the continuous model integrated by RK4, or exactly).
//!
//! The math is plain Rust; the Python bindings live in `python` behind the `python` feature.

pub mod bounds;
pub mod closed_loop;
pub mod consistency;
pub mod dynamics;
pub mod error;
pub mod estimator;
pub mod grip_hold;
pub mod jet;
pub mod mac;
pub mod model;
pub mod noise_floor;
pub mod output;
pub mod plant;
pub mod relative_order;
pub mod ring;
pub mod settings;
pub mod solve;
pub mod taylor;
pub mod tracker;
pub mod wheel_bias;

#[cfg(feature = "python")]
mod python;

pub use bounds::{InputBounds, RateLimit, WheelLimit};
pub use error::Error;
pub use estimator::{EstimatorSettings, ImuNoise, ImuSample, SkidEstimate, SkidEstimator};
pub use mac::{MacLaw, MacSettings, MacStep, Prediction, ReferenceForm, SkidForecast};
pub use model::{ActuatedUnicycle, ControlAffineModel, SkidAugmentedUnicycle, SkiddingUnicycle};
pub use output::OutputMap;
pub use settings::{ControllerSettings, SettingInfo, SettingKind, SettingValue, SETTINGS};
pub use solve::{SolveReport, SolveStatus, SolverSettings};
pub use taylor::{taylor_map, taylor_step, MAX_ORDER};
pub use tracker::{MacTracker, Measurement, Sensed, SkidRate, SkidSource, TrackerStep};
