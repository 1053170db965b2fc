//! `sgp.simulate`: an RK4 simulation (`sgp_core::simulate::Simulator`, the
//! one of `sgp simulate`) under a table of forces or the feed-forward of a
//! reference (+ a PD loop), with a payload and force limits, into arrays.

use std::ops::ControlFlow;

use numpy::PyUntypedArrayMethods;
use pyo3::prelude::*;
use sgp_core::simulate::{Force, Options, Pd, Reference, SampledTrajectory, Simulator, State, TauTable};
use sgp_core::trajectory::CASE_DURATION;
use sgp_core::{Case, Sample};

use crate::arrays::{checked, out_arrays, output, read, write, Floats, Floats2, In, Out};
use crate::errors::Error;
use crate::model::PyPlatform;

/// What `simulate` returns: t, x, xd, xdd, tau, records, status.
type Run<'py> = (Floats<'py, ndarray::Ix1>, Floats2<'py>, Floats2<'py>, Floats2<'py>, Floats2<'py>, usize, u32);

/// The most steps of one call (as `sgp simulate`).
pub const MAX_STEPS: f64 = 1e8;

/// The reference: a case number, or (t (M,), x, xd, xdd (M, 6)) arrays
/// (copied: the simulator keeps its own samples).
fn reference(case: Option<u8>, samples: Option<&Bound<'_, PyAny>>) -> PyResult<Reference> {
    match (case, samples) {
        (Some(n), None) => {
            Ok(Reference::Case(Case::new(n).ok_or_else(|| Error::value(format!("no case {n} (1..7)")))?))
        }
        (None, Some(r)) => {
            let (t, x, xd, xdd): (Bound<'_, PyAny>, Bound<'_, PyAny>, Bound<'_, PyAny>, Bound<'_, PyAny>) =
                r.extract().map_err(|_| Error::ty("`reference` must be a tuple (t, x, xd, xdd) of arrays"))?;
            let t = checked::<f64, ndarray::Ix1>(&t, "reference t", &[None])?;
            let m = t.shape()[0];
            let shape = [Some(m), Some(6)];
            let [x, xd, xdd] = [
                checked::<f64, ndarray::Ix2>(&x, "reference x", &shape)?,
                checked(&xd, "reference xd", &shape)?,
                checked(&xdd, "reference xdd", &shape)?,
            ];
            let (t, x, xd, xdd) = (read(&t, "t")?, read(&x, "x")?, read(&xd, "xd")?, read(&xdd, "xdd")?);
            let t = t.as_array();
            let (x, xd, xdd) = (In::new(x.as_array()), In::new(xd.as_array()), In::new(xdd.as_array()));
            let samples: Vec<Sample> =
                (0..m).map(|i| Sample { t: t[i], x: x.row(i), xd: xd.row(i), xdd: xdd.row(i) }).collect();
            let s = SampledTrajectory::new(samples, "reference").map_err(|e| Error::value(e.to_string()))?;
            Ok(Reference::Sampled(s))
        }
        _ => Err(Error::value("give exactly one of `case` and `reference`").into()),
    }
}

/// A force table (t (K,), tau (K, 6)) (copied).
fn table(tau: &Bound<'_, PyAny>) -> PyResult<TauTable> {
    let (t, f): (Bound<'_, PyAny>, Bound<'_, PyAny>) =
        tau.extract().map_err(|_| Error::ty("`tau` must be a tuple (t, tau) of arrays"))?;
    let t = checked::<f64, ndarray::Ix1>(&t, "tau t", &[None])?;
    let f = checked::<f64, ndarray::Ix2>(&f, "tau", &[Some(t.shape()[0]), Some(6)])?;
    let (t, f) = (read(&t, "t")?, read(&f, "tau")?);
    let (t, f) = (t.as_array(), In::new(f.as_array()));
    let rows: Vec<(f64, [f64; 6])> = (0..t.len()).map(|i| (t[i], f.row(i))).collect();
    Ok(TauTable::from_rows(&rows).map_err(|e| Error::value(format!("`tau`: {e}")))?)
}

/// Simulates `model` by RK4 from the reference's first sample, `steps`
/// steps of `dt` s (default: the reference's span, a case's period), under
/// `tau` (a table (t (K,), tau (K, 6)), held from row to row) or, when
/// `tau` is None, the reference's feed-forward (+ a PD loop of `kp` N/m,
/// `kd` N s/m). `reference`: (t (M,), x, xd, xdd (M, 6)) arrays, or
/// `case` 1..7. `payload` (kg; default the platform's own), `tau_limit`
/// (N): what-ifs as `sgp simulate`. Returns (t (S,), x, xd, xdd, tau (S,
/// 6), records, status) with S = steps + 1: the first `records` rows hold
/// the run, the others NaN; `status` is 0, or the status code of the
/// state at which it stopped. `out=(t, x, xd, xdd, tau)`. The GIL is
/// released while it runs.
// dt: sgp_core::simulate::DEFAULT_DT, as a literal (see reach.rs's test).
#[pyfunction]
#[pyo3(signature = (model, *, case = None, reference = None, tau = None, kp = None, kd = None, payload = None,
    tau_limit = None, dt = 0.001, steps = None, out = None))]
#[allow(clippy::too_many_arguments)]
pub fn simulate<'py>(
    py: Python<'py>,
    model: &Bound<'py, PyPlatform>,
    case: Option<u8>,
    reference: Option<&Bound<'py, PyAny>>,
    tau: Option<&Bound<'py, PyAny>>,
    kp: Option<f64>,
    kd: Option<f64>,
    payload: Option<f64>,
    tau_limit: Option<f64>,
    dt: f64,
    steps: Option<usize>,
    out: Option<&Bound<'py, PyAny>>,
) -> PyResult<Run<'py>> {
    let reference = self::reference(case, reference)?;
    let t0 = reference.start();
    let span = reference.end().map_or(CASE_DURATION, |end| end - t0);
    let force = match tau.filter(|t| !t.is_none()) {
        Some(tau) => {
            if kp.is_some() || kd.is_some() {
                return Err(Error::value("`kp` and `kd` are a PD loop on the feed-forward: not with `tau`").into());
            }
            let table = table(tau)?;
            if table.start() > t0 {
                return Err(Error::value(format!(
                    "`tau` starts at t = {} s, after the reference's first sample ({t0} s)",
                    table.start()
                ))
                .into());
            }
            Force::Table(table)
        }
        None => {
            let pd = (kp.is_some() || kd.is_some()).then(|| Pd { kp: kp.unwrap_or(0.0), kd: kd.unwrap_or(0.0) });
            Force::FeedForward { reference: reference.clone(), pd }
        }
    };
    let options = Options { dt, payload, tau_limit };
    // The keyword arguments are the fields' names.
    let mut sim = Simulator::new(model.get().model.clone(), force, options)
        .map_err(|e| Error::value(format!("`{}`: {e}", e.option())))?;
    let steps = match steps {
        Some(s) => s as f64,
        None => (span / dt + 1e-9).floor(),
    };
    if !(1.0..=MAX_STEPS).contains(&steps) {
        return Err(Error::value(format!("{steps} steps: a simulation takes 1 to {MAX_STEPS} steps")).into());
    }
    if reference.end().is_some() && steps * dt > span * (1.0 + 1e-12) {
        return Err(Error::value(format!(
            "{steps} steps of {dt} s run past the end of the reference (its samples span {span} s)"
        ))
        .into());
    }
    let (steps, rows) = (steps as usize, steps as usize + 1);
    let outs = out_arrays(out, &["t", "x", "xd", "xdd", "tau"])?;
    let t = output::<f64, _>(py, outs[0].as_ref(), "t", &[rows])?;
    let [x, xd, xdd, f] = [
        output::<f64, ndarray::Ix2>(py, outs[1].as_ref(), "x", &[rows, 6])?,
        output(py, outs[2].as_ref(), "xd", &[rows, 6])?,
        output(py, outs[3].as_ref(), "xdd", &[rows, 6])?,
        output(py, outs[4].as_ref(), "tau", &[rows, 6])?,
    ];
    let (records, status) = {
        let mut wt = write(&t, "t")?;
        let (mut wx, mut wxd, mut wxdd, mut wf) =
            (write(&x, "x")?, write(&xd, "xd")?, write(&xdd, "xdd")?, write(&f, "tau")?);
        let mut vt = wt.as_array_mut();
        let [mut vx, mut vxd, mut vxdd, mut vf] =
            [wx.as_array_mut(), wxd.as_array_mut(), wxdd.as_array_mut(), wf.as_array_mut()].map(Out::new);
        py.detach(|| {
            let mut k = 0;
            let end = sim.run(State::of(&reference.first()), steps, |r| {
                vt[k] = r.sample.t;
                vx.put(k, &r.sample.x);
                vxd.put(k, &r.sample.xd);
                vxdd.put(k, &r.sample.xdd);
                vf.put(k, &r.tau);
                k += 1;
                ControlFlow::Continue(())
            });
            for i in k..rows {
                vt[i] = f64::NAN;
                for a in [&mut vx, &mut vxd, &mut vxdd, &mut vf] {
                    a.nan(i);
                }
            }
            (k, end.map_or_else(|e| e.status().code(), |_| 0))
        })
    };
    Ok((t, x, xd, xdd, f, records, status))
}
