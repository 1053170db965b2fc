//! `sgp.fk`: forward kinematics of a batch (`sgp_core::forward_kinematics`):
//! the pose (and rates) of each set of limb lengths (and rates), warm
//! along the batch (each row from the one before, as `sgp fk`) or cold
//! (each row from the level default, as `sgp fk --cold`, on `threads`).

use ndarray::{ArrayView2, ArrayViewMut1, ArrayViewMut2};
use numpy::PyUntypedArrayMethods;
use pyo3::prelude::*;
use sgp_core::forward_kinematics::{forward_kinematics, FkError, FkWorkspace, Guess, LimbInput};

use crate::arrays::{checked, out_arrays, output, read, run, write, Codes, Floats2, In, Out};
use crate::errors::Error;
use crate::model::PyPlatform;

/// One part of a batch: d, d', d'' (the rates optional: zeros) in; x, x',
/// x'', iterations, status out.
type Rows<'a> = (
    ArrayView2<'a, f64>,
    Option<ArrayView2<'a, f64>>,
    Option<ArrayView2<'a, f64>>,
    ArrayViewMut2<'a, f64>,
    ArrayViewMut2<'a, f64>,
    ArrayViewMut2<'a, f64>,
    ArrayViewMut1<'a, u32>,
    ArrayViewMut1<'a, u32>,
);

/// The kernel: `first` is the first row's start; `warm`: every later row
/// starts from the last answer, else from `first` again.
fn solve_rows(model: &PyPlatform, first: Guess, warm: bool, rows: Rows<'_>) {
    let (d, d_dot, d_ddot, x, xd, xdd, mut iterations, mut status) = rows;
    let p = &model.model;
    let n = status.len();
    let (d, d_dot, d_ddot) = (In::new(d), d_dot.map(In::new), d_ddot.map(In::new));
    let (mut x, mut xd, mut xdd) = (Out::new(x), Out::new(xd), Out::new(xdd));
    let zero = [0.0; 6];
    model.pools.fk.with(
        || FkWorkspace::new(p),
        |fws| {
            fws.reset();
            let mut guess = first;
            for i in 0..n {
                let input = LimbInput {
                    d: d.row(i),
                    d_dot: d_dot.as_ref().map_or(zero, |a| a.row(i)),
                    d_ddot: d_ddot.as_ref().map_or(zero, |a| a.row(i)),
                };
                match forward_kinematics(p, fws, &input, guess) {
                    Ok(()) => {
                        let sol = fws.solution();
                        x.put(i, &sol.x);
                        xd.put(i, &sol.xd);
                        xdd.put(i, &sol.xdd);
                        iterations[i] = sol.iterations;
                        status[i] = 0;
                    }
                    Err(e) => {
                        x.nan(i);
                        xd.nan(i);
                        xdd.nan(i);
                        iterations[i] = match e {
                            FkError::NotConverged { iterations, .. } | FkError::SingularJacobian { iterations, .. } => {
                                iterations
                            }
                            _ => 0,
                        };
                        status[i] = e.status().code();
                    }
                }
                if warm {
                    guess = Guess::Previous;
                }
            }
        },
    );
}

/// Forward kinematics of N sets of limb lengths d (N, 6) in m, with their
/// rates d_dot and d_ddot ((N, 6) or None: zeros): the pose x, x' and x''
/// (N, 6 each; m, rad, RPY angle rates), the Newton steps (N,) uint32 and
/// the status (N,) uint32 (NaN rows where not ok). Warm by default: the
/// first row starts from `guess` (a pose) or the platform's home / level
/// default, each later row from the last answer (`sgp fk`); `cold=True`:
/// every row from the home / level default (`sgp fk --cold`), which may
/// run on `threads`. `out=(x, xd, xdd, iterations, status)`. The GIL is
/// released while it solves.
#[pyfunction]
#[pyo3(signature = (model, d, d_dot = None, d_ddot = None, *, cold = false, guess = None, out = None, threads = 1))]
#[allow(clippy::too_many_arguments)]
pub fn fk<'py>(
    py: Python<'py>,
    model: &Bound<'py, PyPlatform>,
    d: &Bound<'py, PyAny>,
    d_dot: Option<&Bound<'py, PyAny>>,
    d_ddot: Option<&Bound<'py, PyAny>>,
    cold: bool,
    guess: Option<[f64; 6]>,
    out: Option<&Bound<'py, PyAny>>,
    threads: usize,
) -> PyResult<(Floats2<'py>, Floats2<'py>, Floats2<'py>, Codes<'py>, Codes<'py>)> {
    let k = crate::arrays::threads(threads)?;
    if cold && guess.is_some() {
        return Err(Error::value(
            "give `guess` (the first row's start) or `cold=True` (every row from the default), not both",
        )
        .into());
    }
    if !cold && k > 1 {
        return Err(Error::value("a warm start runs along the batch: `threads` > 1 needs `cold=True`").into());
    }
    let d = checked::<f64, _>(d, "d", &[None, Some(6)])?;
    let n = d.shape()[0];
    let rate = |a: Option<&Bound<'py, PyAny>>, name: &str| {
        a.filter(|a| !a.is_none()).map(|a| checked::<f64, ndarray::Ix2>(a, name, &[Some(n), Some(6)])).transpose()
    };
    let (d_dot, d_ddot) = (rate(d_dot, "d_dot")?, rate(d_ddot, "d_ddot")?);
    let outs = out_arrays(out, &["x", "xd", "xdd", "iterations", "status"])?;
    let x = output::<f64, _>(py, outs[0].as_ref(), "x", &[n, 6])?;
    let xd = output::<f64, _>(py, outs[1].as_ref(), "xd", &[n, 6])?;
    let xdd = output::<f64, _>(py, outs[2].as_ref(), "xdd", &[n, 6])?;
    let iterations = output::<u32, _>(py, outs[3].as_ref(), "iterations", &[n])?;
    let status = output::<u32, _>(py, outs[4].as_ref(), "status", &[n])?;
    {
        let rd = read(&d, "d")?;
        let rdd = d_dot.as_ref().map(|a| read(a, "d_dot")).transpose()?;
        let rddd = d_ddot.as_ref().map(|a| read(a, "d_ddot")).transpose()?;
        let (mut wx, mut wxd, mut wxdd) = (write(&x, "x")?, write(&xd, "xd")?, write(&xdd, "xdd")?);
        let (mut wi, mut ws) = (write(&iterations, "iterations")?, write(&status, "status")?);
        let rows: Rows<'_> = (
            rd.as_array(),
            rdd.as_ref().map(|a| a.as_array()),
            rddd.as_ref().map(|a| a.as_array()),
            wx.as_array_mut(),
            wxd.as_array_mut(),
            wxdd.as_array_mut(),
            wi.as_array_mut(),
            ws.as_array_mut(),
        );
        let first = guess.map_or(Guess::Default, Guess::Pose);
        let model = model.get();
        py.detach(|| run(n, k, rows, |r| solve_rows(model, first, !cold, r)));
    }
    Ok((x, xd, xdd, iterations, status))
}
