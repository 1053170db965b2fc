//! `sgp.workspace.classify` and `sgp.workspace.axis`: the reachable-workspace
//! classification of poses (`sgp_core::reach::classify`, the one of `sgp
//! workspace`) on a batch or a grid of poses.

use ndarray::{ArrayView2, ArrayViewMut1};
use numpy::{PyUntypedArrayMethods, ToPyArray};
use pyo3::prelude::*;
use sgp_core::reach::{self, Reach};
use sgp_core::Workspace;

use crate::arrays::{checked, out_arrays, output, read, run, write, Codes, Floats, In};
use crate::errors::Error;
use crate::model::PyPlatform;

type Rows<'a> = (ArrayView2<'a, f64>, ArrayViewMut1<'a, u32>, ArrayViewMut1<'a, f64>);

/// The index of `r` in `Reach::ALL` (`sgp.workspace.NAMES`).
fn code(r: Reach) -> u32 {
    Reach::ALL.iter().position(|&a| a == r).unwrap_or(Reach::ALL.len() - 1) as u32
}

fn classify_rows(model: &PyPlatform, max_condition: f64, (x, mut reach, mut condition): Rows<'_>) {
    let p = &model.model;
    let x = In::new(x);
    model.pools.single.with(
        || Workspace::new(p),
        |ws| {
            for i in 0..reach.len() {
                let cell = reach::classify(p, ws, &x.row(i), max_condition);
                reach[i] = code(cell.reach);
                condition[i] = cell.condition;
            }
        },
    );
}

/// Classifies N poses x (N, 6) at rest (m, rad): the class (N,) uint32
/// (`sgp.workspace.NAMES[code]`: reachable, out_of_stroke, near_singular,
/// joint_limit, collision, force_limit, infeasible) and the condition
/// number (N,) float64 of each (NaN where the solve stopped before it).
/// `max_condition`: above it a solved pose is near-singular. For a grid,
/// stack the poses (`sgp.workspace.grid`) and reshape the answers. `out=(reach,
/// condition)`. The GIL is released, on `threads` threads.
#[pyfunction]
// max_condition: sgp_core::reach::DEFAULT_MAX_CONDITION (a literal, so that
// Python's signature shows it; the test below holds the two equal).
#[pyo3(signature = (model, x, *, max_condition = 1000.0, out = None, threads = 1))]
pub fn classify<'py>(
    py: Python<'py>,
    model: &Bound<'py, PyPlatform>,
    x: &Bound<'py, PyAny>,
    max_condition: f64,
    out: Option<&Bound<'py, PyAny>>,
    threads: usize,
) -> PyResult<(Codes<'py>, Floats<'py, ndarray::Ix1>)> {
    let k = crate::arrays::threads(threads)?;
    if max_condition.is_nan() || max_condition < 1.0 {
        return Err(Error::value(format!("`max_condition` must be a number >= 1, not {max_condition}")).into());
    }
    let x = checked::<f64, _>(x, "x", &[None, Some(6)])?;
    let n = x.shape()[0];
    let outs = out_arrays(out, &["reach", "condition"])?;
    let reach = output::<u32, _>(py, outs[0].as_ref(), "reach", &[n])?;
    let condition = output::<f64, _>(py, outs[1].as_ref(), "condition", &[n])?;
    {
        let rx = read(&x, "x")?;
        let (mut wr, mut wc) = (write(&reach, "reach")?, write(&condition, "condition")?);
        let rows: Rows<'_> = (rx.as_array(), wr.as_array_mut(), wc.as_array_mut());
        let model = model.get();
        py.detach(|| run(n, k, rows, |r| classify_rows(model, max_condition, r)));
    }
    Ok((reach, condition))
}

/// `n` evenly spaced values from `lo` to `hi`, both included: the axes of
/// `sgp workspace`'s maps (`sgp_core::reach::axis`, value for value).
#[pyfunction]
pub fn axis<'py>(py: Python<'py>, lo: f64, hi: f64, n: usize) -> Floats<'py, ndarray::Ix1> {
    reach::axis(lo, hi, n).to_pyarray(py)
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_signatures_defaults_are_the_cores() {
        assert_eq!(sgp_core::reach::DEFAULT_MAX_CONDITION, 1000.0);
        assert_eq!(sgp_core::simulate::DEFAULT_DT, 0.001);
    }
}
