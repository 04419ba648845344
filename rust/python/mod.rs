//! The Python extension module `mactrack._core`: conversions, exceptions and mirror classes
//! only. Every binding validates its arguments, calls a pure Rust function of the crate and
//! converts the answer; no Rust panic crosses the boundary, no NaN comes out of it.

mod controller;
mod convert;
mod errors;
mod functions;
mod settings;
mod simulate;

use pyo3::prelude::*;

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("MAX_ORDER", crate::taylor::MAX_ORDER)?;
    functions::register(m)?;
    controller::register(m)?;
    settings::register(m)?;
    simulate::register(m)?;
    Ok(())
}
