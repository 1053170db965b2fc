//! The one conversion of this crate's errors into Python exceptions: a
//! platform that cannot be loaded raises the class of `sgp/errors.py` for
//! its kind (with `origin`, `line`, `key`), a bad argument `TypeError`
//! (not an array, another dtype) or `ValueError` (another shape, an
//! output that is read-only or shares memory with another argument, a
//! bad number). Never a bare `RuntimeError`.

use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use sgp_core::platform_file::PlatformError;
use sgp_core::retime::RetimeError;

/// Why a call was refused before it solved anything.
#[derive(Debug)]
pub enum Error {
    /// The platform could not be loaded (`sgp.errors.PlatformError` and kin).
    Platform(PlatformError),
    /// A path that could not be retimed (`sgp.errors.RetimeError`, or
    /// `RetimeInfeasible` when no timing exists).
    Retime(RetimeError),
    /// An argument of the wrong type or dtype (`TypeError`).
    Type(String),
    /// An argument of the wrong shape or value (`ValueError`).
    Value(String),
}

impl Error {
    /// A `TypeError` with this message.
    pub fn ty(message: impl Into<String>) -> Self {
        Error::Type(message.into())
    }

    /// A `ValueError` with this message.
    pub fn value(message: impl Into<String>) -> Self {
        Error::Value(message.into())
    }
}

impl From<Error> for PyErr {
    fn from(e: Error) -> PyErr {
        match e {
            Error::Type(m) => PyTypeError::new_err(m),
            Error::Value(m) => PyValueError::new_err(m),
            Error::Platform(p) => Python::attach(|py| platform_error(py, &p).unwrap_or_else(|e| e)),
            Error::Retime(r) => Python::attach(|py| retime_error(py, &r).unwrap_or_else(|e| e)),
        }
    }
}

/// The `sgp.errors` exception for `e`: its class by kind, the message of
/// the Rust side (which names file, line and key), and the fields as
/// attributes.
fn platform_error(py: Python<'_>, e: &PlatformError) -> PyResult<PyErr> {
    let kw = PyDict::new(py);
    let class = match e {
        PlatformError::Read { path, .. } => {
            kw.set_item("origin", path)?;
            "PlatformReadError"
        }
        PlatformError::Syntax { origin, line, column, key, .. } => {
            kw.set_item("origin", origin)?;
            kw.set_item("line", line)?;
            kw.set_item("column", column)?;
            kw.set_item("key", key)?;
            "PlatformSyntaxError"
        }
        PlatformError::Invalid { origin, line, source } => {
            kw.set_item("origin", origin)?;
            kw.set_item("line", line)?;
            kw.set_item("key", source.key())?;
            "PlatformInvalid"
        }
        PlatformError::UnsupportedFormat { origin, line, found } => {
            kw.set_item("origin", origin)?;
            kw.set_item("line", line)?;
            kw.set_item("key", "format")?;
            kw.set_item("found", found)?;
            "PlatformFormatError"
        }
        PlatformError::UnknownPreset { name, known } => {
            kw.set_item("name", name)?;
            kw.set_item("known", known.split(", ").collect::<Vec<_>>())?;
            "UnknownPlatform"
        }
    };
    let class = py.import("sgp.errors")?.getattr(class)?;
    Ok(PyErr::from_value(class.call((e.to_string(),), Some(&kw))?))
}

/// The `sgp.errors` exception for a retiming that failed: `RetimeInfeasible`
/// where the path has no timing (a pose no timing can pass, a geometric
/// limit, forces no timing keeps within the limits; `index` and `s` name
/// the grid point), `RetimeError` for anything else.
fn retime_error(py: Python<'_>, e: &RetimeError) -> PyResult<PyErr> {
    let kw = PyDict::new(py);
    let class = match e {
        RetimeError::Pose { index, s, .. }
        | RetimeError::Geometry { index, s, .. }
        | RetimeError::Infeasible { index, s, .. } => {
            kw.set_item("index", index)?;
            kw.set_item("s", s)?;
            "RetimeInfeasible"
        }
        _ => "RetimeError",
    };
    let class = py.import("sgp.errors")?.getattr(class)?;
    Ok(PyErr::from_value(class.call((e.to_string(),), Some(&kw))?))
}
