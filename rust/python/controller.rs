//! `MacController`: the mirror of [`MacTracker`] (the MAC law with its skid source) and
//! `SolveReport`, the mirror of [`SolveReport`].

use pyo3::prelude::*;
use pyo3::types::PyDict;

use super::convert::{scalar, vector};
use super::errors::to_py;
use super::settings::{settings_from, value_to_py};
use crate::estimator::ImuSample;
use crate::output::OutputMap;
use crate::settings::{ControllerSettings, SettingValue, SETTINGS};
use crate::solve::SolveReport;
use crate::tracker::{MacTracker, Measurement, Sensed, TrackerStep};

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyMacController>()?;
    m.add_class::<PySolveReport>()?;
    Ok(())
}

/// How one solve of eq. 22-24 ended: `status` is "converged", "iteration_cap", "singular"
/// or "non_finite"; `residual` is the norm of the weighted output error left [m].
#[pyclass(name = "SolveReport", module = "mactrack._core", frozen)]
#[derive(Clone)]
pub struct PySolveReport {
    report: SolveReport,
}

#[pymethods]
impl PySolveReport {
    #[getter]
    fn status(&self) -> &'static str {
        self.report.status.name()
    }
    #[getter]
    fn iterations(&self) -> u32 {
        self.report.iterations
    }
    #[getter]
    fn residual(&self) -> f64 {
        self.report.residual
    }
    #[getter]
    fn converged(&self) -> bool {
        self.report.status == crate::solve::SolveStatus::Converged
    }
    fn __repr__(&self) -> String {
        format!(
            "SolveReport(status={:?}, iterations={}, residual={:e})",
            self.status(),
            self.report.iterations,
            self.report.residual
        )
    }
}

/// The MAC path-tracking controller (seed §4) for the skidding unicycle of eq. 6.
///
/// Every setting is a keyword (`mactrack.settings_schema()` lists them with unit, default
/// and range; the configuration file's `[robot]`, `[controller]` and `[estimator]` keys are
/// the same names); a bad value raises ValueError naming it, an unknown keyword TypeError.
#[pyclass(name = "MacController", module = "mactrack._core", subclass)]
pub struct PyMacController {
    settings: ControllerSettings,
    tracker: MacTracker,
    last: Option<TrackerStep>,
}

#[pymethods]
impl PyMacController {
    #[new]
    #[pyo3(signature = (**settings))]
    fn new(settings: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        let settings = settings_from(settings).map_err(|problem| problem.to_py())?;
        let tracker = settings.tracker().map_err(to_py)?;
        Ok(Self { settings, tracker, last: None })
    }

    /// Every setting of this controller by name, its dependent defaults resolved.
    #[getter]
    fn settings<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let values = PyDict::new(py);
        for info in SETTINGS {
            let value = match info.name {
                "lateral_time_constant" => SettingValue::Number(self.settings.lateral_time_constant()),
                name => self.settings.get(name).unwrap_or(SettingValue::Absent),
            };
            values.set_item(info.name, value_to_py(py, &value)?)?;
        }
        Ok(values)
    }

    /// One control step at sample k: the command `(v, w)` [m/s, rad/s].
    ///
    /// `pose` is the measured `[x, y, theta]`; `reference_now` and `reference_next` are the
    /// reference poses at `(k + sigma - 1) T` and `(k + sigma) T`. `eta` [m/s] is required
    /// when `skid == "known"` and refused otherwise. `odometry`, optional, is the `(v, w)`
    /// the wheel encoders measured over the last period; the skid estimator then predicts with
    /// it instead of the command it assumes was applied. `has_position=False` says the pose's
    /// position is dead-reckoned, not a fix: the skid estimate is then held. `imu`, optional,
    /// is the IMU's `(gyro_z, accel_x, accel_y)` [rad/s, m/s^2, m/s^2], means over the last
    /// period in the body frame (x forward, y left), which the skid estimator fuses.
    #[pyo3(signature = (pose, reference_now, reference_next, eta = None, odometry = None, has_position = true, imu = None))]
    #[allow(clippy::too_many_arguments)]
    fn step(
        &mut self,
        pose: &Bound<'_, PyAny>,
        reference_now: &Bound<'_, PyAny>,
        reference_next: &Bound<'_, PyAny>,
        eta: Option<&Bound<'_, PyAny>>,
        odometry: Option<&Bound<'_, PyAny>>,
        has_position: bool,
        imu: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<(f64, f64)> {
        let pose = vector::<3>(pose, "pose")?;
        let now = vector::<3>(reference_now, "reference_now")?;
        let next = vector::<3>(reference_next, "reference_next")?;
        let eta = eta.filter(|e| !e.is_none()).map(|e| scalar(e, "eta")).transpose()?;
        let odometry = odometry.filter(|o| !o.is_none()).map(|o| vector::<2>(o, "odometry")).transpose()?;
        let imu = imu
            .filter(|i| !i.is_none())
            .map(|i| vector::<3>(i, "imu"))
            .transpose()?
            .map(|[gyro_z, accel_x, accel_y]| ImuSample { gyro_z, accel: [accel_x, accel_y] });
        let measurement = if has_position { Measurement::Pose } else { Measurement::HeadingOnly };
        let sensed = Sensed { pose, eta, odometry, imu, measurement };
        let result = self.tracker.step(&sensed, &now, &next).map_err(to_py)?;
        self.last = Some(result);
        Ok((result.step.control[0], result.step.control[1]))
    }

    /// Forgets queued commands, the online model, the warm start and the skid estimate.
    fn reset(&mut self) {
        self.tracker.reset();
        self.last = None;
    }

    /// The relative order sigma of eq. 13 (delay_steps + 1).
    #[getter]
    fn sigma(&self) -> usize {
        self.tracker.law().sigma()
    }

    /// The sampling period T [s].
    #[getter(T)]
    fn period(&self) -> f64 {
        self.tracker.law().settings().period
    }

    /// The truncation order M.
    #[getter]
    fn order(&self) -> usize {
        self.tracker.law().settings().order
    }

    /// The filter parameter epsilon of eq. 21.
    #[getter]
    fn epsilon(&self) -> f64 {
        self.tracker.law().settings().epsilon
    }

    /// "point" or "pose".
    #[getter]
    fn output(&self) -> &'static str {
        match self.tracker.law().settings().output {
            OutputMap::Point { .. } => "point",
            OutputMap::Pose { .. } => "pose",
        }
    }

    /// "ignore", "known" or "estimate".
    #[getter]
    fn skid(&self) -> &'static str {
        self.tracker.skid().name()
    }

    /// The time constant of H's lateral correction [s] (0 = off).
    #[getter]
    fn lateral_time_constant(&self) -> f64 {
        self.tracker.law().settings().lateral_time_constant
    }

    /// The input delay d [samples].
    #[getter]
    fn delay_steps(&self) -> usize {
        self.tracker.law().settings().delay_steps
    }

    /// The report of the last solve, or None before the first step.
    #[getter]
    fn last_report(&self) -> Option<PySolveReport> {
        self.last.map(|s| PySolveReport { report: s.step.report })
    }

    /// The command the plant applies during the last step's period, u(k - d), or None.
    #[getter]
    fn last_applied(&self) -> Option<(f64, f64)> {
        self.last.map(|s| (s.step.applied[0], s.step.applied[1]))
    }

    /// The skid the law used at the last step, (eta [m/s], eta_rate [m/s^2]), or None.
    #[getter]
    fn last_skid(&self) -> Option<(f64, f64)> {
        self.last.map(|s| (s.skid.eta, s.skid.eta_rate))
    }

    /// What the skid estimator said at the last step, or None when not estimating: a dict
    /// of `eta` [m/s], `eta_rate` [m/s^2], `eta_std` [m/s], `nis` (normalised innovation
    /// squared), `trust` and `skid_weight` (how far the law relied on the filtered pose and
    /// on the skid, in [0, 1]), `position_noise` [m] and `heading_noise` [rad] (the
    /// measurement noise the filter used, learned when not given), `odometry_scale` (the
    /// odometry's speed scale error: the robot moved `(1 + s) v` for an odometry `v`).
    #[getter]
    fn last_estimate<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyDict>>> {
        let Some(estimate) = self.last.and_then(|s| s.estimate) else { return Ok(None) };
        let values = PyDict::new(py);
        values.set_item("eta", estimate.eta)?;
        values.set_item("eta_rate", estimate.eta_rate)?;
        values.set_item("eta_std", estimate.eta_std)?;
        values.set_item("nis", estimate.nis)?;
        values.set_item("trust", estimate.reliance.trust)?;
        values.set_item("skid_weight", estimate.reliance.skid_weight)?;
        values.set_item("position_noise", estimate.measurement_noise[0])?;
        values.set_item("heading_noise", estimate.measurement_noise[1])?;
        values.set_item("odometry_scale", estimate.odometry_scale)?;
        Ok(Some(values))
    }

    /// The estimator's filtered pose at the last step when estimating the skid, else None (the
    /// law works from it blended with the measurement by the estimate's trust).
    #[getter]
    fn last_filtered_pose(&self) -> Option<(f64, f64, f64)> {
        self.last.and_then(|s| s.estimate).map(|e| (e.pose[0], e.pose[1], e.pose[2]))
    }

    fn __repr__(&self) -> String {
        let s = self.tracker.law().settings();
        format!(
            "MacController(T={}, order={}, epsilon={}, output={:?}, skid={:?}, delay_steps={})",
            s.period,
            s.order,
            s.epsilon,
            self.output(),
            self.skid(),
            s.delay_steps
        )
    }
}
