//! Free functions: the Taylor map of eq. 6, its exact solution, and one period of the plant.

use numpy::PyArray1;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

use super::convert::{floats, integer, scalar, vector};
use super::errors::to_py;
use crate::closed_loop::checked_unicycle_rk4_period;
use crate::model::SkiddingUnicycle;
use crate::plant::{exact_unicycle_step, lagged_period};
use crate::taylor::check_period;

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(taylor_step, m)?)?;
    m.add_function(wrap_pyfunction!(exact_step, m)?)?;
    m.add_function(wrap_pyfunction!(plant_step, m)?)?;
    m.add_function(wrap_pyfunction!(lagged_plant_step, m)?)?;
    Ok(())
}

/// An integer order in 1..=MAX_ORDER, or a ValueError naming `order`.
pub fn order_argument(order: i64) -> PyResult<usize> {
    if (1..=crate::taylor::MAX_ORDER as i64).contains(&order) {
        Ok(order as usize)
    } else {
        Err(PyValueError::new_err(format!(
            "order = {order}: expected an integer 1 <= order <= {}",
            crate::taylor::MAX_ORDER
        )))
    }
}

/// Phi_T^M of seed eq. 6 (eq. 8-11): the state after one sampling period `T` [s] with
/// `control = [v, w]` and the skid `eta` [m/s] held, Taylor series truncated at `order`.
#[pyfunction]
#[pyo3(signature = (state, control, eta, T, order))]
#[allow(non_snake_case)]
fn taylor_step<'py>(
    py: Python<'py>,
    state: &Bound<'py, PyAny>,
    control: &Bound<'py, PyAny>,
    eta: &Bound<'py, PyAny>,
    T: &Bound<'py, PyAny>,
    order: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let x = vector::<3>(state, "state")?;
    let u = vector::<2>(control, "control")?;
    let eta = scalar(eta, "eta")?;
    let T = scalar(T, "T")?;
    let order = order_argument(integer(order, "order", "an integer 1 <= order <= 20")?)?;
    let next = crate::taylor::taylor_step(&SkiddingUnicycle, &x, &u, eta, T, order).map_err(to_py)?;
    Ok(PyArray1::from_slice(py, &next))
}

/// The exact solution of seed eq. 6 over `T` [s] with `control = [v, w]` and `eta` constant.
#[pyfunction]
#[pyo3(signature = (state, control, eta, T))]
#[allow(non_snake_case)]
fn exact_step<'py>(
    py: Python<'py>,
    state: &Bound<'py, PyAny>,
    control: &Bound<'py, PyAny>,
    eta: &Bound<'py, PyAny>,
    T: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let x = vector::<3>(state, "state")?;
    let u = vector::<2>(control, "control")?;
    let eta = scalar(eta, "eta")?;
    let T = scalar(T, "T")?;
    check_period(T).map_err(to_py)?;
    Ok(PyArray1::from_slice(py, &exact_unicycle_step(&x, &u, eta, T)))
}

/// One sampling period `T` [s] of the simulated robot: seed eq. 6 integrated by RK4 over `n`
/// substeps with `control` held, `eta_samples[j] = eta(t_k + j T / (2 n))`, `j = 0..2n`.
#[pyfunction]
#[pyo3(signature = (state, control, eta_samples, T))]
#[allow(non_snake_case)]
fn plant_step<'py>(
    py: Python<'py>,
    state: &Bound<'py, PyAny>,
    control: &Bound<'py, PyAny>,
    eta_samples: &Bound<'py, PyAny>,
    T: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let x = vector::<3>(state, "state")?;
    let u = vector::<2>(control, "control")?;
    let samples = floats(eta_samples, "eta_samples")?;
    let T = scalar(T, "T")?;
    // the built-in plant's integrator, the one the Rust closed loop runs
    let next = checked_unicycle_rk4_period(&x, &u, &samples, T).map_err(to_py)?;
    Ok(PyArray1::from_slice(py, &next))
}

/// One sampling period `T` [s] of a simulated robot whose wheels follow the command with the
/// first-order lag `wheel_time_constant` [s]: from `state = [x, y, theta]` and the wheels'
/// speeds `wheels = [v, w]`, with `control` held and `eta_samples` as for `plant_step`.
/// Returns `(state, wheels, odometry)` at the period's end, `odometry` the mean `[v, w]`
/// the wheels turned over it.
#[pyfunction]
#[pyo3(signature = (state, wheels, control, eta_samples, T, wheel_time_constant))]
#[allow(non_snake_case)]
#[allow(clippy::type_complexity)]
fn lagged_plant_step<'py>(
    py: Python<'py>,
    state: &Bound<'py, PyAny>,
    wheels: &Bound<'py, PyAny>,
    control: &Bound<'py, PyAny>,
    eta_samples: &Bound<'py, PyAny>,
    T: &Bound<'py, PyAny>,
    wheel_time_constant: &Bound<'py, PyAny>,
) -> PyResult<(Bound<'py, PyArray1<f64>>, (f64, f64), (f64, f64))> {
    let x = vector::<3>(state, "state")?;
    let speeds = vector::<2>(wheels, "wheels")?;
    let u = vector::<2>(control, "control")?;
    let samples = floats(eta_samples, "eta_samples")?;
    let T = scalar(T, "T")?;
    let tau = scalar(wheel_time_constant, "wheel_time_constant")?;
    let (pose, end, mean) = lagged_period(&x, &speeds, &u, &samples, T, tau).map_err(to_py)?;
    Ok((PyArray1::from_slice(py, &pose), (end[0], end[1]), (mean[0], mean[1])))
}
