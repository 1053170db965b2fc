//! `sgp.inverse` and `sgp.limits.check`: inverse dynamics of a batch on
//! the window solver (`sgp_core::window::solve_window`, 64 samples at a
//! time, AVX2 where the CPU has it; bit for bit the single solve), and the
//! design limits each solved sample breaks (`sgp_core::limits::check`,
//! the daemon's `warnings`). `inverse(limbs=(d, d_dot, condition))` also
//! fills each sample's limb lengths, their rates and the condition number
//! of the system solved (`sgp_core::Solution`'s `d`, `d_dot`, `condition`:
//! what a design sweep needs beside the forces, `sgp.sweep`).

use ndarray::{ArrayView1, ArrayView2, ArrayViewMut1, ArrayViewMut2};
use numpy::{PyArray1, PyArray2, PyReadonlyArray1, PyUntypedArrayMethods};
use pyo3::prelude::*;
use sgp_core::limits;
use sgp_core::window::{solve_window, WindowWorkspace, WINDOW_MAX};
use sgp_core::Sample;

use crate::arrays::{
    checked, named_arrays, out_arrays, output, put1, read, run, write, Codes, Floats, Floats2, In, Out,
};
use crate::model::PyPlatform;

/// The optional per-sample limb outputs: d (N, 6) m, d' (N, 6) m/s and the
/// condition number (N,).
type LimbRows<'a> = (ArrayViewMut2<'a, f64>, ArrayViewMut2<'a, f64>, ArrayViewMut1<'a, f64>);

/// One part of a batch: t (optional), x, x', x'' in; tau, lambda
/// (optional: `limits.check` has none), status, warnings (optional), the
/// limb outputs (optional) out.
type Rows<'a> = (
    Option<ArrayView1<'a, f64>>,
    ArrayView2<'a, f64>,
    ArrayView2<'a, f64>,
    ArrayView2<'a, f64>,
    Option<ArrayViewMut2<'a, f64>>,
    Option<ArrayViewMut2<'a, f64>>,
    ArrayViewMut1<'a, u32>,
    Option<ArrayViewMut1<'a, u32>>,
    Option<LimbRows<'a>>,
);

/// The window solver's workspace and the window being gathered, kept
/// together in the platform's pool (a new window of 64 samples zeroed per
/// call would cost more than a one-sample solve).
#[derive(Debug)]
pub struct Window {
    wws: WindowWorkspace,
    batch: [Sample; WINDOW_MAX],
}

impl Window {
    /// A window for `model`.
    pub fn new(model: &sgp_core::Platform) -> Box<Self> {
        Box::new(Self { wws: WindowWorkspace::new(model), batch: [Sample::default(); WINDOW_MAX] })
    }
}

/// The kernel: windows of up to [`WINDOW_MAX`] samples gathered from the
/// strided inputs, solved, scattered into the outputs. Allocation-free
/// once the pool holds a workspace.
fn solve_rows(model: &PyPlatform, (t, x, xd, xdd, tau, lam, mut status, mut warnings, limbs): Rows<'_>) {
    let p = &model.model;
    let check = p.limits().is_some() && warnings.is_some();
    let n = status.len();
    let (x, xd, xdd) = (In::new(x), In::new(xd), In::new(xdd));
    let (mut tau, mut lam) = (tau.map(Out::new), lam.map(Out::new));
    let mut limbs = limbs.map(|(d, d_dot, condition)| (Out::new(d), Out::new(d_dot), condition));
    model.pools.window.with(
        || Window::new(p),
        |w| {
            let Window { wws, batch } = &mut **w;
            for start in (0..n).step_by(WINDOW_MAX) {
                let m = (n - start).min(WINDOW_MAX);
                for (j, s) in batch[..m].iter_mut().enumerate() {
                    let i = start + j;
                    *s = Sample { t: t.as_ref().map_or(0.0, |t| t[i]), x: x.row(i), xd: xd.row(i), xdd: xdd.row(i) };
                }
                // m <= WINDOW_MAX: never too long.
                let _ = solve_window(p, wws, &batch[..m]);
                for (j, s) in batch[..m].iter().enumerate() {
                    let i = start + j;
                    match wws.outcome(j) {
                        Ok(sol) => {
                            if let Some(tau) = &mut tau {
                                tau.put(i, &sol.tau);
                            }
                            if let Some(lam) = &mut lam {
                                lam.put(i, &sol.lambda);
                            }
                            if let Some((d, d_dot, condition)) = &mut limbs {
                                d.put(i, &sol.d);
                                d_dot.put(i, &sol.d_dot);
                                condition[i] = sol.condition;
                            }
                            status[i] = 0;
                            put1(&mut warnings, i, if check { limits::check(p, &s.x, sol).flags } else { 0 });
                        }
                        Err(e) => {
                            if let Some(tau) = &mut tau {
                                tau.nan(i);
                            }
                            if let Some(lam) = &mut lam {
                                lam.nan(i);
                            }
                            if let Some((d, d_dot, condition)) = &mut limbs {
                                d.nan(i);
                                d_dot.nan(i);
                                condition[i] = f64::NAN;
                            }
                            status[i] = e.status().code();
                            put1(&mut warnings, i, 0);
                        }
                    }
                }
            }
        },
    );
}

/// The checked inputs of a batch: x, x', x'' (N, 6) and t (N,) or None.
struct Inputs<'py> {
    n: usize,
    t: Option<Bound<'py, PyArray1<f64>>>,
    x: [Bound<'py, PyArray2<f64>>; 3],
}

impl<'py> Inputs<'py> {
    fn new(
        x: &Bound<'py, PyAny>,
        xd: &Bound<'py, PyAny>,
        xdd: &Bound<'py, PyAny>,
        t: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Self> {
        let x0 = checked::<f64, _>(x, "x", &[None, Some(6)])?;
        let n = x0.shape()[0];
        let xd = checked(xd, "xd", &[Some(n), Some(6)])?;
        let xdd = checked(xdd, "xdd", &[Some(n), Some(6)])?;
        let t = t.filter(|t| !t.is_none()).map(|t| checked(t, "t", &[Some(n)])).transpose()?;
        Ok(Self { n, t, x: [x0, xd, xdd] })
    }
}

/// Inverse dynamics of N samples: the actuator forces tau (N, 6) in N and
/// lambda (N, 18) in N (the force of limb i on the platform at B_i, world
/// frame), and the status (N,) uint32 (`sgp.STATUS_NAMES[code]`; 0 ok).
/// A sample without an answer has NaN in tau and lambda and its status.
/// x, xd, xdd: (N, 6) float64, any order and strides, read in place; t:
/// (N,) or None (zeros; only checked to be finite). `out=(tau, lam,
/// status)`: arrays to fill in place (float64 (N, 6), (N, 18), uint32
/// (N,)) and return; `warnings`: a uint32 (N,) array that gets each
/// sample's broken design limits (`sgp.limits.BITS`); `limbs=(d, d_dot,
/// condition)`: float64 arrays (N, 6), (N, 6), (N,) that get each sample's
/// limb lengths d_i (m), their rates d_i' (m/s) and the 1-norm condition
/// number of the platform system solved (NaN where the sample failed).
/// The GIL is released while it solves, on `threads` threads.
#[pyfunction]
#[pyo3(signature = (model, x, xd, xdd, *, t = None, out = None, warnings = None, limbs = None, threads = 1))]
#[allow(clippy::too_many_arguments)]
pub fn inverse<'py>(
    py: Python<'py>,
    model: &Bound<'py, PyPlatform>,
    x: &Bound<'py, PyAny>,
    xd: &Bound<'py, PyAny>,
    xdd: &Bound<'py, PyAny>,
    t: Option<&Bound<'py, PyAny>>,
    out: Option<&Bound<'py, PyAny>>,
    warnings: Option<&Bound<'py, PyAny>>,
    limbs: Option<&Bound<'py, PyAny>>,
    threads: usize,
) -> PyResult<(Floats2<'py>, Floats2<'py>, Codes<'py>)> {
    let k = crate::arrays::threads(threads)?;
    let ins = Inputs::new(x, xd, xdd, t)?;
    let n = ins.n;
    let outs = out_arrays(out, &["tau", "lam", "status"])?;
    let tau = output::<f64, _>(py, outs[0].as_ref(), "tau", &[n, 6])?;
    let lam = output::<f64, _>(py, outs[1].as_ref(), "lam", &[n, 18])?;
    let status = output::<u32, _>(py, outs[2].as_ref(), "status", &[n])?;
    let warnings =
        warnings.filter(|w| !w.is_none()).map(|w| checked::<u32, _>(w, "warnings", &[Some(n)])).transpose()?;
    let limbs = match limbs.filter(|l| !l.is_none()) {
        None => None,
        Some(l) => {
            let given = named_arrays(Some(l), "limbs", &["d", "d_dot", "condition"])?;
            let [Some(d), Some(d_dot), Some(condition)] = &given[..] else {
                return Err(
                    crate::errors::Error::value("`limbs` must be a tuple of 3 arrays (d, d_dot, condition)").into()
                );
            };
            Some((
                checked::<f64, _>(d, "d", &[Some(n), Some(6)])?,
                checked::<f64, _>(d_dot, "d_dot", &[Some(n), Some(6)])?,
                checked::<f64, _>(condition, "condition", &[Some(n)])?,
            ))
        }
    };
    solve(py, model.get(), &ins, Some((&tau, &lam)), &status, warnings.as_ref(), limbs.as_ref(), k)?;
    Ok((tau, lam, status))
}

/// The design limits (`[limits]`) that each of N samples breaks when
/// solved: warnings (N,) uint32 of `sgp.limits.BITS` (0: none broken, or
/// the platform has no limits), and the inverse solve's status (N,)
/// uint32 (a sample without an answer has no warnings). The same check as
/// the daemon's `warnings`. Arguments as `sgp.inverse`; `out=(warnings,
/// status)`.
#[pyfunction]
#[pyo3(signature = (model, x, xd, xdd, *, t = None, out = None, threads = 1))]
#[allow(clippy::too_many_arguments)]
pub fn check_limits<'py>(
    py: Python<'py>,
    model: &Bound<'py, PyPlatform>,
    x: &Bound<'py, PyAny>,
    xd: &Bound<'py, PyAny>,
    xdd: &Bound<'py, PyAny>,
    t: Option<&Bound<'py, PyAny>>,
    out: Option<&Bound<'py, PyAny>>,
    threads: usize,
) -> PyResult<(Codes<'py>, Codes<'py>)> {
    let k = crate::arrays::threads(threads)?;
    let ins = Inputs::new(x, xd, xdd, t)?;
    let outs = out_arrays(out, &["warnings", "status"])?;
    let warnings = output::<u32, _>(py, outs[0].as_ref(), "warnings", &[ins.n])?;
    let status = output::<u32, _>(py, outs[1].as_ref(), "status", &[ins.n])?;
    solve(py, model.get(), &ins, None, &status, Some(&warnings), None, k)?;
    Ok((warnings, status))
}

/// The limb output arrays of `inverse(limbs=...)`: d, d', condition.
type LimbArrays<'py> = (Floats2<'py>, Floats2<'py>, Floats<'py, ndarray::Ix1>);

/// Borrows everything (inputs first, so that an output overlapping one is
/// refused), releases the GIL and runs the kernel on `k` threads.
#[allow(clippy::too_many_arguments)]
fn solve(
    py: Python<'_>,
    model: &PyPlatform,
    ins: &Inputs<'_>,
    forces: Option<(&Floats2<'_>, &Floats2<'_>)>,
    status: &Codes<'_>,
    warnings: Option<&Codes<'_>>,
    limbs: Option<&LimbArrays<'_>>,
    k: usize,
) -> PyResult<()> {
    let t: Option<PyReadonlyArray1<'_, f64>> = ins.t.as_ref().map(|t| read(t, "t")).transpose()?;
    let [x, xd, xdd] = [read(&ins.x[0], "x")?, read(&ins.x[1], "xd")?, read(&ins.x[2], "xdd")?];
    let mut tau = forces.map(|(tau, _)| write(tau, "tau")).transpose()?;
    let mut lam = forces.map(|(_, lam)| write(lam, "lam")).transpose()?;
    let mut status = write(status, "status")?;
    let mut warnings = warnings.map(|w| write(w, "warnings")).transpose()?;
    let mut limbs = limbs
        .map(|(d, d_dot, c)| {
            Ok::<_, crate::errors::Error>((write(d, "d")?, write(d_dot, "d_dot")?, write(c, "condition")?))
        })
        .transpose()?;
    let rows: Rows<'_> = (
        t.as_ref().map(|t| t.as_array()),
        x.as_array(),
        xd.as_array(),
        xdd.as_array(),
        tau.as_mut().map(|a| a.as_array_mut()),
        lam.as_mut().map(|a| a.as_array_mut()),
        status.as_array_mut(),
        warnings.as_mut().map(|a| a.as_array_mut()),
        limbs.as_mut().map(|(d, d_dot, c)| (d.as_array_mut(), d_dot.as_array_mut(), c.as_array_mut())),
    );
    let n = ins.n;
    py.detach(|| run(n, k, rows, |r| solve_rows(model, r)));
    Ok(())
}
