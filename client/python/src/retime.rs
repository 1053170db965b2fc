//! `sgp.retime`: the time-optimal motion along a path under the
//! actuators' force and speed limits (`sgp_core::retime::retime`, the one
//! of `sgp retime`), from a case, a trajectory's arrays or waypoints, into
//! new arrays (the number of rows is the answer's: no `out=`).

use numpy::{PyArray1, PyArray2, PyArrayMethods, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use sgp_core::path::Path;
use sgp_core::retime::{retime as retime_path, RetimeLimits, RetimeWorkspace, RetimedSample};
use sgp_core::{Case, Sample};

use crate::arrays::{checked, read, Floats, Floats2, In};
use crate::errors::Error;
use crate::model::PyPlatform;

/// The largest grid (points), as `sgp retime --grid`.
pub const MAX_GRID: usize = 10_000_000;

/// What `retime` returns: t, x, xd, xdd, tau, d_dot, binding, report.
type Retimed<'py> = (
    Floats<'py, ndarray::Ix1>,
    Floats2<'py>,
    Floats2<'py>,
    Floats2<'py>,
    Floats2<'py>,
    Floats2<'py>,
    Vec<String>,
    Bound<'py, PyDict>,
);

/// The path: a case, (t, x, xd, xdd) arrays (s = t, x_s = x', x_ss =
/// x''), or waypoints (t (M,), x (M, 6)), copied into the path.
fn path(case: Option<u8>, samples: Option<&Bound<'_, PyAny>>, waypoints: Option<&Bound<'_, PyAny>>) -> PyResult<Path> {
    let bad = |e: sgp_core::path::PathError| Error::Retime(e.into());
    match (case, samples, waypoints) {
        (Some(n), None, None) => {
            Ok(Path::from_case(Case::new(n).ok_or_else(|| Error::value(format!("no case {n} (1..7)")))?))
        }
        (None, Some(p), None) => {
            let (t, x, xd, xdd): (Bound<'_, PyAny>, Bound<'_, PyAny>, Bound<'_, PyAny>, Bound<'_, PyAny>) =
                p.extract().map_err(|_| Error::ty("`path` must be a tuple (t, x, xd, xdd) of arrays"))?;
            let t = checked::<f64, ndarray::Ix1>(&t, "path t", &[None])?;
            let shape = [Some(t.shape()[0]), Some(6)];
            let [x, xd, xdd] = [
                checked::<f64, ndarray::Ix2>(&x, "path x", &shape)?,
                checked(&xd, "path xd", &shape)?,
                checked(&xdd, "path xdd", &shape)?,
            ];
            let (t, x, xd, xdd) = (read(&t, "t")?, read(&x, "x")?, read(&xd, "xd")?, read(&xdd, "xdd")?);
            let t = t.as_array();
            let (x, xd, xdd) = (In::new(x.as_array()), In::new(xd.as_array()), In::new(xdd.as_array()));
            let samples: Vec<Sample> =
                (0..t.len()).map(|i| Sample { t: t[i], x: x.row(i), xd: xd.row(i), xdd: xdd.row(i) }).collect();
            Ok(Path::from_samples(&samples).map_err(bad)?)
        }
        (None, None, Some(w)) => {
            let (t, x): (Bound<'_, PyAny>, Bound<'_, PyAny>) =
                w.extract().map_err(|_| Error::ty("`waypoints` must be a tuple (t, x) of arrays"))?;
            let t = checked::<f64, ndarray::Ix1>(&t, "waypoints t", &[None])?;
            let x = checked::<f64, ndarray::Ix2>(&x, "waypoints x", &[Some(t.shape()[0]), Some(6)])?;
            let (t, x) = (read(&t, "t")?, read(&x, "x")?);
            let (t, x) = (t.as_array(), In::new(x.as_array()));
            let points: Vec<(f64, [f64; 6])> = (0..t.len()).map(|i| (t[i], x.row(i))).collect();
            Ok(Path::from_waypoints(&points).map_err(bad)?)
        }
        _ => Err(Error::value("give exactly one of `case`, `path` and `waypoints`").into()),
    }
}

/// A limit given as an argument: a finite number > 0.
fn positive(name: &str, unit: &str, v: Option<f64>) -> Result<Option<f64>, Error> {
    match v {
        Some(v) if !(v.is_finite() && v > 0.0) => {
            Err(Error::value(format!("`{name}` must be a finite number > 0 {unit}, not {v}")))
        }
        _ => Ok(v),
    }
}

/// The time-optimal motion along a path (`case` 1..7, `path=(t, x, xd,
/// xdd)` arrays: s = t, or `waypoints=(t, x)`: the clamped cubic spline)
/// under the force limit |tau_i| <= `force_max` N and the speed limit
/// |d_i'| <= `speed_max` m/s (default: the platform's `[limits]` force and
/// speed), with a `payload` (kg; default the platform's own), on `grid`
/// points, sampled every `dt` s. Returns (t (R,), x, xd, xdd, tau, d_dot
/// (R, 6), binding (R names: `none`, `force_limb3_max`, `speed_limb1`,
/// ...), report (a dict: duration, input_duration, rounds, margin,
/// margin_points, force_share, speed_share, peak_force, peak_speed)), the
/// rows of `sgp retime`. A path without a timing raises
/// `sgp.RetimeInfeasible`, bad arguments `sgp.RetimeError` or
/// `ValueError`. The GIL is released while it runs.
#[pyfunction]
#[pyo3(signature = (model, *, case = None, path = None, waypoints = None, force_max = None, speed_max = None,
    payload = None, grid = 1000, dt = 0.001))]
#[allow(clippy::too_many_arguments)]
pub fn retime<'py>(
    py: Python<'py>,
    model: &Bound<'py, PyPlatform>,
    case: Option<u8>,
    path: Option<&Bound<'py, PyAny>>,
    waypoints: Option<&Bound<'py, PyAny>>,
    force_max: Option<f64>,
    speed_max: Option<f64>,
    payload: Option<f64>,
    grid: usize,
    dt: f64,
) -> PyResult<Retimed<'py>> {
    let platform = &model.get().model;
    let model = platform
        .with_payload(payload.unwrap_or(platform.payload_mass()))
        .map_err(|e| Error::value(format!("`payload`: {e}")))?;
    let path = self::path(case, path, waypoints)?;
    let mut limits = RetimeLimits::of(&model);
    if let Some(f) = positive("force_max", "N", force_max)? {
        limits.force = Some([-f, f]);
    }
    if let Some(v) = positive("speed_max", "m/s", speed_max)? {
        limits.speed = Some(v);
    }
    if grid > MAX_GRID {
        return Err(Error::value(format!("`grid` must be 2 to {MAX_GRID} points, not {grid}")).into());
    }
    let mut rows: Vec<RetimedSample> = Vec::new();
    let report = py
        .detach(|| {
            let mut rws = RetimeWorkspace::new(&model, grid)?;
            retime_path(&model, &mut rws, &path, &limits, dt, &mut rows)
        })
        .map_err(Error::Retime)?;
    let n = rows.len();
    let t = PyArray1::from_iter(py, rows.iter().map(|r| r.sample.t));
    let table = |f: &dyn Fn(&RetimedSample) -> [f64; 6]| {
        let flat: Vec<f64> = rows.iter().flat_map(f).collect();
        PyArray1::from_vec(py, flat).reshape([n, 6])
    };
    let x: Bound<'py, PyArray2<f64>> = table(&|r| r.sample.x)?;
    let (xd, xdd) = (table(&|r| r.sample.xd)?, table(&|r| r.sample.xdd)?);
    let (tau, d_dot) = (table(&|r| r.tau)?, table(&|r| r.d_dot)?);
    let binding = rows.iter().map(|r| r.binding.to_string()).collect();
    let d = fields_dict!(py, report; duration, input_duration, rounds, margin, margin_points, force_share, speed_share, peak_force, peak_speed);
    Ok((t, x, xd, xdd, tau, d_dot, binding, d))
}
