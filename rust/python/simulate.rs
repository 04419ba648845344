//! The built-in closed loop from Python: `closed_loop` (one run), `closed_loop_batch` (many, on
//! a rayon pool with the GIL released) and `sensor_noise`. A run is described by a dict of the
//! controller's settings (the keywords of `MacController`) and a dict of the plant's
//! (`mactrack.closed_loop.run_spec` builds both from a configuration).

use numpy::{PyArray1, PyArrayMethods, PyReadonlyArray2};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use rayon::prelude::*;

use super::errors::to_py;
use super::settings::settings_from;
use crate::closed_loop::{
    sensor_noise as draw_noise, simulate, PlantSpec, RunMetrics, RunOutput, RunSeries, RunSpec, SensorSpec,
    SkidProfile, SkidTerm,
};
use crate::settings::ControllerSettings;

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(closed_loop, m)?)?;
    m.add_function(wrap_pyfunction!(closed_loop_batch, m)?)?;
    m.add_function(wrap_pyfunction!(sensor_noise, m)?)?;
    Ok(())
}

/// `samples` rows of the sensors' noise `[dx, dy, dtheta]`: standard normal draws (ChaCha8
/// seeded with `seed`) times `scale = (position [m], position [m], heading [rad])`.
#[pyfunction]
fn sensor_noise<'py>(
    py: Python<'py>,
    seed: u64,
    samples: usize,
    scale: (f64, f64, f64),
) -> PyResult<Bound<'py, PyAny>> {
    let rows = draw_noise(seed, samples, [scale.0, scale.1, scale.2]);
    rows_array(py, &rows)
}

/// One closed-loop run of the built-in plant: a dict with `metrics` and, with `record`, the
/// time series (`state`, `measured`, `eta`, `control`, `applied`, `eta_used`, `eta_rate_used`,
/// `status`, `step_time_us`, `solve_iterations`, `solve_residual`, `odometry`). `timed`
/// measures each command's compute time. The GIL is released while it runs.
#[pyfunction]
#[pyo3(signature = (settings, spec, record = true, timed = true))]
fn closed_loop<'py>(
    py: Python<'py>,
    settings: &Bound<'py, PyDict>,
    spec: &Bound<'py, PyDict>,
    record: bool,
    timed: bool,
) -> PyResult<Bound<'py, PyDict>> {
    let (settings, spec) = run_arguments(settings, spec)?;
    let output = py.detach(|| simulate(&settings, &spec, record, timed)).map_err(to_py)?;
    output_to_py(py, &output)
}

/// Many closed-loop runs, `runs` a list of `(settings, spec)` pairs as for `closed_loop`, on
/// `threads` threads (None: one per core) with the GIL released. Returns one dict per run, in
/// order: `metrics` (or None) and `error` (None, or why the run stopped), and the time series
/// with `record`.
#[pyfunction]
#[pyo3(signature = (runs, threads = None, record = false, timed = false))]
fn closed_loop_batch<'py>(
    py: Python<'py>,
    runs: &Bound<'py, PyList>,
    threads: Option<usize>,
    record: bool,
    timed: bool,
) -> PyResult<Bound<'py, PyList>> {
    let mut parsed = Vec::with_capacity(runs.len());
    for (i, run) in runs.iter().enumerate() {
        let (settings, spec): (Bound<'py, PyDict>, Bound<'py, PyDict>) = run.extract().map_err(|_| {
            PyTypeError::new_err(format!("runs[{i}] must be a (settings, spec) pair of dicts"))
        })?;
        parsed.push(
            run_arguments(&settings, &spec)
                .map_err(|e| PyValueError::new_err(format!("runs[{i}]: {}", e.value(py))))?,
        );
    }
    if threads == Some(0) {
        return Err(PyValueError::new_err("threads = 0: expected at least 1 thread, or None"));
    }
    let outputs: Vec<Result<RunOutput, String>> = py.detach(|| {
        let work = || {
            parsed
                .par_iter()
                .map(|(settings, spec)| simulate(settings, spec, record, timed).map_err(|e| e.to_string()))
                .collect()
        };
        match threads {
            Some(n) => match rayon::ThreadPoolBuilder::new().num_threads(n).build() {
                Ok(pool) => pool.install(work),
                Err(_) => work(),
            },
            None => work(),
        }
    });
    let results = PyList::empty(py);
    for output in &outputs {
        match output {
            Ok(output) => {
                let entry = output_to_py(py, output)?;
                entry.set_item("error", py.None())?;
                results.append(entry)?;
            }
            Err(message) => {
                let entry = PyDict::new(py);
                entry.set_item("metrics", py.None())?;
                entry.set_item("error", message)?;
                results.append(entry)?;
            }
        }
    }
    Ok(results)
}

/// The settings and the spec of a run from their dicts.
fn run_arguments(
    settings: &Bound<'_, PyDict>,
    spec: &Bound<'_, PyDict>,
) -> PyResult<(ControllerSettings, RunSpec)> {
    let settings = settings_from(Some(settings)).map_err(|problem| problem.to_py())?;
    Ok((settings, run_spec(spec)?))
}

fn item<'py>(spec: &Bound<'py, PyDict>, key: &str) -> PyResult<Bound<'py, PyAny>> {
    spec.get_item(key)?.ok_or_else(|| PyValueError::new_err(format!("spec needs {key:?}")))
}

fn extract<'py, T: FromPyObjectOwned<'py>>(
    spec: &Bound<'py, PyDict>,
    key: &str,
    expected: &str,
) -> PyResult<T> {
    item(spec, key)?
        .extract()
        .map_err(|_| PyValueError::new_err(format!("spec[{key:?}]: expected {expected}")))
}

fn run_spec(spec: &Bound<'_, PyDict>) -> PyResult<RunSpec> {
    let reference: PyReadonlyArray2<'_, f64> = extract(spec, "reference", "a float64 array of shape (M, 3)")?;
    let view = reference.as_array();
    if view.ncols() != 3 {
        return Err(PyValueError::new_err(format!(
            "spec[\"reference\"] has {} columns: expected 3 (x, y, theta)",
            view.ncols()
        )));
    }
    let reference: Vec<[f64; 3]> = view.rows().into_iter().map(|r| [r[0], r[1], r[2]]).collect();
    if let Some(i) = reference.iter().position(|r| r.iter().any(|v| !v.is_finite())) {
        return Err(PyValueError::new_err(format!("spec[\"reference\"][{i}]: expected finite numbers")));
    }
    let terms: Vec<(String, Vec<f64>, Vec<f64>)> =
        extract(spec, "skid", "a list of (kind, numbers, numbers) terms")?;
    let terms = terms
        .into_iter()
        .enumerate()
        .map(|(i, (kind, a, b))| {
            let term = match (kind.as_str(), a.as_slice()) {
                ("constant", [value]) => SkidTerm::Constant(*value),
                ("sine", [amplitude, omega, phase]) => {
                    SkidTerm::Sine { amplitude: *amplitude, omega: *omega, phase: *phase }
                }
                ("steps", _) => SkidTerm::Steps { times: a, values: b },
                ("table", _) => SkidTerm::Table { times: a, values: b },
                _ => {
                    return Err(PyValueError::new_err(format!(
                        "spec[\"skid\"][{i}]: kind {kind:?} with {} numbers: expected constant (1), \
                         sine (3), steps or table",
                        a.len()
                    )))
                }
            };
            term.validate().map_err(|e| PyValueError::new_err(format!("spec[\"skid\"][{i}]: {e}")))?;
            Ok(term)
        })
        .collect::<PyResult<Vec<_>>>()?;
    let sensors: Option<(u64, f64, f64)> =
        extract(spec, "sensors", "None or (seed, position_noise [m], heading_noise [rad])")?;
    let start: [f64; 3] = extract(spec, "start", "3 numbers [x, y, theta]")?;
    let noise = match spec.get_item("noise")? {
        Some(noise) if !noise.is_none() => {
            let noise: PyReadonlyArray2<'_, f64> = noise.extract().map_err(|_| {
                PyValueError::new_err("spec[\"noise\"]: expected None or a float64 array of shape (N + 1, 3)")
            })?;
            let view = noise.as_array();
            if view.ncols() != 3 {
                return Err(PyValueError::new_err("spec[\"noise\"]: expected 3 columns (dx, dy, dtheta)"));
            }
            Some(view.rows().into_iter().map(|r| [r[0], r[1], r[2]]).collect())
        }
        _ => None,
    };
    Ok(RunSpec {
        steps: extract(spec, "steps", "an integer >= 1")?,
        start,
        reference,
        skid: SkidProfile { terms },
        plant: PlantSpec {
            substeps: extract(spec, "substeps", "an integer >= 1")?,
            delay_steps: extract(spec, "delay_steps", "an integer >= 0")?,
            wheel_time_constant: extract(spec, "wheel_time_constant", "a number >= 0 [s]")?,
            full_speed: extract(spec, "full_speed", "a number >= 0 [m/s]")?,
        },
        sensors: sensors.map(|(seed, position_noise, heading_noise)| SensorSpec {
            seed,
            position_noise,
            heading_noise,
        }),
        noise,
        settle_time: extract(spec, "settle_time", "a number >= 0 [s]")?,
    })
}

fn metrics_to_py<'py>(py: Python<'py>, m: &RunMetrics) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("rms_pos", m.rms_pos)?;
    d.set_item("max_pos", m.max_pos)?;
    d.set_item("rms_pos_settled", m.rms_pos_settled)?;
    d.set_item("max_pos_settled", m.max_pos_settled)?;
    d.set_item("p95_pos_settled", m.p95_pos_settled)?;
    d.set_item("rms_heading_settled", m.rms_heading_settled)?;
    d.set_item("rms_cross_track_settled", m.rms_cross_track_settled)?;
    d.set_item("control_effort", m.control_effort)?;
    d.set_item("rms_dw", m.rms_dw)?;
    d.set_item("saturated_fraction", m.saturated_fraction)?;
    d.set_item("solver_failures", m.solver_failures)?;
    match m.step_time_us {
        Some([median, p99, max]) => {
            let times = PyDict::new(py);
            times.set_item("median", median)?;
            times.set_item("p99", p99)?;
            times.set_item("max", max)?;
            d.set_item("step_time_us", times)?;
        }
        None => d.set_item("step_time_us", py.None())?,
    }
    Ok(d)
}

fn rows_array<'py, const N: usize>(py: Python<'py>, rows: &[[f64; N]]) -> PyResult<Bound<'py, PyAny>> {
    let flat: Vec<f64> = rows.iter().flatten().copied().collect();
    Ok(PyArray1::from_vec(py, flat).reshape([rows.len(), N])?.into_any())
}

fn series_to_py<'py>(py: Python<'py>, d: &Bound<'py, PyDict>, s: &RunSeries) -> PyResult<()> {
    d.set_item("state", rows_array(py, &s.state)?)?;
    d.set_item("measured", rows_array(py, &s.measured)?)?;
    d.set_item("eta", PyArray1::from_slice(py, &s.eta))?;
    d.set_item("control", rows_array(py, &s.control)?)?;
    d.set_item("applied", rows_array(py, &s.applied)?)?;
    d.set_item("eta_used", PyArray1::from_slice(py, &s.eta_used))?;
    d.set_item("eta_rate_used", PyArray1::from_slice(py, &s.eta_rate_used))?;
    let status: Vec<&str> = s.status.iter().map(|status| status.name()).collect();
    d.set_item("status", status)?;
    d.set_item("step_time_us", PyArray1::from_slice(py, &s.step_time_us))?;
    let iterations: Vec<i64> = s.solve_iterations.iter().map(|&i| i64::from(i)).collect();
    d.set_item("solve_iterations", PyArray1::from_vec(py, iterations))?;
    d.set_item("solve_residual", PyArray1::from_slice(py, &s.solve_residual))?;
    let odometry: Vec<[f64; 2]> = s.odometry.iter().map(|o| o.unwrap_or([f64::NAN; 2])).collect();
    d.set_item("odometry", rows_array(py, &odometry)?)?;
    Ok(())
}

fn output_to_py<'py>(py: Python<'py>, output: &RunOutput) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("metrics", metrics_to_py(py, &output.metrics)?)?;
    if let Some(series) = &output.series {
        series_to_py(py, &d, series)?;
    }
    Ok(d)
}
