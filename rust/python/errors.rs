//! The one mapping from the crate's [`Error`] to Python exceptions: every variant is a
//! `ValueError` whose message names the argument, its value and what was expected.

use pyo3::exceptions::PyValueError;
use pyo3::PyErr;

use crate::error::Error;

/// The Python exception for a crate error.
pub fn to_py(error: Error) -> PyErr {
    PyValueError::new_err(error.to_string())
}
