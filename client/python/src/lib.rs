//! `sgp._sgp`: the solver of `sgp-core` inside Python, on numpy arrays
//! (`docs/python.md`, "In-process solver").
//!
//! - [`model`]: `Platform` (a validated `sgp_core::Platform`, its hash and
//!   limits, and the pools of workspaces every batch reuses).
//! - [`errors`]: the one conversion of this crate's errors into the
//!   exceptions of `sgp/errors.py` (`ValueError` / `TypeError` for bad
//!   arguments).
//! - [`arrays`]: checking and borrowing the caller's arrays (`out=`
//!   included), and splitting a batch over `threads=K`.
//! - the batch calls, each a check of its arguments and a kernel that runs
//!   with the GIL released: [`inverse`] (`inverse` and `check_limits`, the
//!   window solver, 64 samples at a time), [`forward`], [`fk`], [`reach`]
//!   (`classify`, `axis`), [`simulate`], [`retime`].
//!
//! Every call checks its arguments first (dtype, shape, writability,
//! overlap of an output with another array) and then cannot fail: a sample
//! without an answer gets a status, never an exception.

/// A dict of a struct's fields, each under its own name:
/// `fields_dict!(py, report; duration, rounds)` is
/// `{"duration": report.duration, "rounds": report.rounds}` (values cloned).
/// Returns from the enclosing function on a Python error.
macro_rules! fields_dict {
    ($py:expr, $src:expr; $($field:ident),+ $(,)?) => {{
        let src = &$src;
        let d = pyo3::types::PyDict::new($py);
        $(d.set_item(stringify!($field), src.$field.clone())?;)+
        d
    }};
}

pub mod arrays;
pub mod errors;
pub mod fk;
pub mod forward;
pub mod inverse;
pub mod model;
pub mod reach;
pub mod retime;
pub mod simulate;

use pyo3::prelude::*;
use pyo3::types::PyTuple;

/// The module `sgp._sgp`.
#[pymodule]
fn _sgp(m: &Bound<'_, PyModule>) -> PyResult<()> {
    use sgp_core::limits::LimitKind;
    use sgp_core::reach::Reach;
    use sgp_core::Status;

    m.add_class::<model::PyPlatform>()?;
    m.add_function(wrap_pyfunction!(inverse::inverse, m)?)?;
    m.add_function(wrap_pyfunction!(inverse::check_limits, m)?)?;
    m.add_function(wrap_pyfunction!(forward::forward, m)?)?;
    m.add_function(wrap_pyfunction!(fk::fk, m)?)?;
    m.add_function(wrap_pyfunction!(reach::classify, m)?)?;
    m.add_function(wrap_pyfunction!(reach::axis, m)?)?;
    m.add_function(wrap_pyfunction!(simulate::simulate, m)?)?;
    m.add_function(wrap_pyfunction!(retime::retime, m)?)?;
    let py = m.py();
    m.add("STATUS_NAMES", PyTuple::new(py, Status::ALL.map(Status::name))?)?;
    m.add("LIMIT_BITS", PyTuple::new(py, LimitKind::ALL.map(|k| (k.name(), k.bit())))?)?;
    m.add("REACH_NAMES", PyTuple::new(py, Reach::ALL.map(Reach::name))?)?;
    m.add("WINDOW", sgp_core::window::WINDOW_MAX)?;
    m.add("SIMD", sgp_core::window::Simd::detect().name())?;
    m.add("HASH_SCHEME", sgp_core::HASH_SCHEME)?;
    m.add("PRESETS", PyTuple::new(py, sgp_core::platform_file::PRESETS.iter().map(|(n, _)| *n))?)?;
    m.add("VERSION", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
