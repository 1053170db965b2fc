//! `sgp.forward`: forward dynamics of a batch (`sgp_core::forward_dynamics`):
//! the acceleration and lambda of each state under its actuator forces.

use ndarray::{ArrayView2, ArrayViewMut1, ArrayViewMut2};
use numpy::PyUntypedArrayMethods;
use pyo3::prelude::*;
use sgp_core::forward_dynamics::{forward_dynamics, FdWorkspace};
use sgp_core::Sample;

use crate::arrays::{checked, out_arrays, output, read, run, write, Codes, Floats2, In, Out};
use crate::model::PyPlatform;

/// One part of a batch: x, x', tau in; x'', lambda, status out.
type Rows<'a> = (
    ArrayView2<'a, f64>,
    ArrayView2<'a, f64>,
    ArrayView2<'a, f64>,
    ArrayViewMut2<'a, f64>,
    ArrayViewMut2<'a, f64>,
    ArrayViewMut1<'a, u32>,
);

fn solve_rows(model: &PyPlatform, (x, xd, tau, xdd, lam, mut status): Rows<'_>) {
    let p = &model.model;
    let n = status.len();
    let (x, xd, tau) = (In::new(x), In::new(xd), In::new(tau));
    let (mut xdd, mut lam) = (Out::new(xdd), Out::new(lam));
    model.pools.fd.with(
        || FdWorkspace::new(p),
        |fws| {
            for i in 0..n {
                let s = Sample { t: 0.0, x: x.row(i), xd: xd.row(i), xdd: [0.0; 6] };
                match forward_dynamics(p, fws, &s, &tau.row(i)) {
                    Ok(()) => {
                        let sol = fws.solution();
                        xdd.put(i, &sol.xdd);
                        lam.put(i, &sol.lambda);
                        status[i] = 0;
                    }
                    Err(e) => {
                        xdd.nan(i);
                        lam.nan(i);
                        status[i] = e.status().code();
                    }
                }
            }
        },
    );
}

/// Forward dynamics of N states under actuator forces: x'' (N, 6)
/// (m/s^2, rad/s^2: RPY second derivatives), lambda (N, 18) in N, status
/// (N,) uint32 (NaN rows where not ok). x, xd, tau: (N, 6) float64, any
/// order and strides, read in place. `out=(xdd, lam, status)`. The GIL is
/// released while it solves, on `threads` threads.
#[pyfunction]
#[pyo3(signature = (model, x, xd, tau, *, out = None, threads = 1))]
#[allow(clippy::too_many_arguments)]
pub fn forward<'py>(
    py: Python<'py>,
    model: &Bound<'py, PyPlatform>,
    x: &Bound<'py, PyAny>,
    xd: &Bound<'py, PyAny>,
    tau: &Bound<'py, PyAny>,
    out: Option<&Bound<'py, PyAny>>,
    threads: usize,
) -> PyResult<(Floats2<'py>, Floats2<'py>, Codes<'py>)> {
    let k = crate::arrays::threads(threads)?;
    let x = checked::<f64, _>(x, "x", &[None, Some(6)])?;
    let n = x.shape()[0];
    let xd = checked::<f64, _>(xd, "xd", &[Some(n), Some(6)])?;
    let tau = checked::<f64, _>(tau, "tau", &[Some(n), Some(6)])?;
    let outs = out_arrays(out, &["xdd", "lam", "status"])?;
    let xdd = output::<f64, _>(py, outs[0].as_ref(), "xdd", &[n, 6])?;
    let lam = output::<f64, _>(py, outs[1].as_ref(), "lam", &[n, 18])?;
    let status = output::<u32, _>(py, outs[2].as_ref(), "status", &[n])?;
    {
        let (rx, rxd, rtau) = (read(&x, "x")?, read(&xd, "xd")?, read(&tau, "tau")?);
        let (mut wxdd, mut wlam, mut ws) = (write(&xdd, "xdd")?, write(&lam, "lam")?, write(&status, "status")?);
        let rows: Rows<'_> = (
            rx.as_array(),
            rxd.as_array(),
            rtau.as_array(),
            wxdd.as_array_mut(),
            wlam.as_array_mut(),
            ws.as_array_mut(),
        );
        let model = model.get();
        py.detach(|| run(n, k, rows, |r| solve_rows(model, r)));
    }
    Ok((xdd, lam, status))
}
