//! `sgp workspace`: the reachable workspace of a platform, at rest, on a
//! grid: in x and y at fixed z slices and orientations (position maps), and
//! optionally in roll and pitch at a fixed position and yaw (the
//! orientation map). Every point is classified by `sgp_core::reach::classify`
//! (reachable, out of stroke, near-singular, joint limit, collision, force
//! limit, infeasible) on `--threads` threads; written as CSV and drawn as
//! heat maps (SVG) into `--out DIR`.
//!
//! Files: `position.csv` and `xy_o{j}_z{k}.svg` (orientation j, slice k,
//! 1-based); with `--at`: `orientation.csv` and `rp.svg`. CSV columns:
//! `x,y,z,phi_x,phi_y,phi_z,class,condition` (m, rad; condition empty when
//! not computed), numbers in full precision.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Instant;

use clap::Args;
use sgp_core::forward_kinematics::default_guess;
use sgp_core::reach::{axis, classify_all, Cell, Reach, DEFAULT_MAX_CONDITION};
use sgp_core::trajectory::{load_trajectory, CASE_SAMPLES};
use sgp_core::{Case, Platform, Sample, LIMBS};

use crate::exit::{Failure, OK};
use crate::heatmap::HeatMap;
use crate::output::{create_out_dir, open_output, OutputError};
use sgp_plot::{short, write_figure};

/// Arguments of `sgp workspace`.
#[derive(Debug, Clone, Args)]
#[command(group = clap::ArgGroup::new("path").args(["case", "trajectory"]))]
pub struct WorkspaceArgs {
    #[command(flatten)]
    pub platform: crate::platform_arg::PlatformArg,
    /// The x range of the position maps (m). Default: the base joints' centre
    /// +- 1.25 times their largest distance from it.
    #[arg(long, value_name = "MIN,MAX", allow_hyphen_values = true)]
    pub x: Option<String>,
    /// The y range of the position maps (m); default as for x.
    #[arg(long, value_name = "MIN,MAX", allow_hyphen_values = true)]
    pub y: Option<String>,
    /// Grid points along the two axes of every map (each 1..=2000).
    #[arg(long, value_name = "NX,NY", default_value = "101,101")]
    pub grid: String,
    /// The z slices of the position maps (m). Default: the home pose's z;
    /// else mid-stroke (the level pose whose mean square limb length is that
    /// of mid-stroke); else the `--case`/`--trajectory` path's first z; else
    /// the height of the paper's case 1 (1 m: the built-in tsai2000 has no
    /// home pose and no stroke).
    #[arg(long, value_name = "Z", num_args = 1.., value_delimiter = ',')]
    pub z: Vec<f64>,
    /// A platform orientation roll,pitch,yaw (rad) of the position maps;
    /// repeat for a set of them. Default 0,0,0.
    #[arg(long, value_name = "R,P,Y", allow_hyphen_values = true)]
    pub orientation: Vec<String>,
    /// Draw this case's path (x, y) over the position maps.
    #[arg(long, value_parser = clap::value_parser!(u8).range(1..=7))]
    pub case: Option<u8>,
    /// Draw this trajectory's path (x, y) over the position maps.
    #[arg(long, value_name = "FILE.csv")]
    pub trajectory: Option<PathBuf>,
    /// Also map the orientations at this position x,y,z (m): roll x pitch at `--yaw`.
    #[arg(long, value_name = "X,Y,Z", allow_hyphen_values = true)]
    pub at: Option<String>,
    /// The yaw of the orientation map (rad).
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    pub yaw: f64,
    /// The roll range of the orientation map (rad).
    #[arg(long, value_name = "MIN,MAX", default_value = "-0.6,0.6", allow_hyphen_values = true)]
    pub roll: String,
    /// The pitch range of the orientation map (rad).
    #[arg(long, value_name = "MIN,MAX", default_value = "-0.6,0.6", allow_hyphen_values = true)]
    pub pitch: String,
    /// Condition number above which a solved pose counts as near-singular.
    #[arg(long, default_value_t = DEFAULT_MAX_CONDITION)]
    pub max_condition: f64,
    /// Worker threads (default: every core).
    #[arg(long, value_parser = clap::value_parser!(u16).range(1..=1024))]
    pub threads: Option<u16>,
    /// Output directory (created if missing).
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
}

/// `n` finite numbers separated by commas, for option `--name`.
pub fn numbers<const N: usize>(name: &str, text: &str) -> Result<[f64; N], Failure> {
    let bad = |why: &str| Failure::input(format!("--{name} `{text}`: {why}"));
    let parts: Vec<&str> = text.split(',').map(str::trim).collect();
    if parts.len() != N {
        return Err(bad(&format!("expected {N} numbers separated by commas")));
    }
    let mut out = [0.0; N];
    for (o, p) in out.iter_mut().zip(&parts) {
        *o = p.parse::<f64>().map_err(|_| bad(&format!("`{p}` is not a number")))?;
        if !o.is_finite() {
            return Err(bad(&format!("`{p}` is not finite")));
        }
    }
    Ok(out)
}

fn range(name: &str, text: &str) -> Result<(f64, f64), Failure> {
    let [lo, hi] = numbers::<2>(name, text)?;
    if lo >= hi {
        return Err(Failure::input(format!("--{name} `{text}`: MIN must be below MAX")));
    }
    Ok((lo, hi))
}

/// The default x and y ranges: the base joints' centre +- 1.25 times their
/// largest distance from it (m).
fn default_ranges(model: &Platform) -> ((f64, f64), (f64, f64)) {
    let (cx, cy) = (0..LIMBS).fold((0.0, 0.0), |(x, y), i| (x + model.base_joint(i).x, y + model.base_joint(i).y));
    let (cx, cy) = (cx / LIMBS as f64, cy / LIMBS as f64);
    let r = (0..LIMBS)
        .map(|i| ((model.base_joint(i).x - cx).powi(2) + (model.base_joint(i).y - cy).powi(2)).sqrt())
        .fold(0.0, f64::max);
    ((cx - 1.25 * r, cx + 1.25 * r), (cy - 1.25 * r, cy + 1.25 * r))
}

/// Mid-stroke: the z (m) of the level pose, above the base joints' centre,
/// whose mean square limb length is that of mid-stroke (forward kinematics'
/// closed-form default start), if the platform has a stroke.
fn mid_stroke_z(model: &Platform) -> Option<f64> {
    let s = model.stroke()?;
    Some(default_guess(model, &[0.5 * (s.min + s.max); LIMBS])[2])
}

/// A map's poses: `second` outer, `first` inner, from `pose(first, second)`.
fn poses(first: &[f64], second: &[f64], pose: impl Fn(f64, f64) -> [f64; 6]) -> Vec<[f64; 6]> {
    second.iter().flat_map(|&b| first.iter().map(move |&a| (a, b))).map(|(a, b)| pose(a, b)).collect()
}

fn write_csv(path: &Path, poses: &[[f64; 6]], cells: &[Cell]) -> Result<(), OutputError> {
    let mut out = open_output(Some(path))?;
    let mut rows = || -> std::io::Result<()> {
        writeln!(out, "x,y,z,phi_x,phi_y,phi_z,class,condition")?;
        for (x, c) in poses.iter().zip(cells) {
            for v in x {
                write!(out, "{v:?},")?;
            }
            if c.condition.is_nan() {
                writeln!(out, "{},", c.reach.name())?;
            } else {
                writeln!(out, "{},{:?}", c.reach.name(), c.condition)?;
            }
        }
        out.flush()
    };
    rows().map_err(OutputError::Write)
}

/// Counts of each class, for the summary.
fn tally(cells: &[Cell]) -> String {
    Reach::ALL
        .iter()
        .map(|r| (r, cells.iter().filter(|c| c.reach == *r).count()))
        .filter(|(_, n)| *n > 0)
        .map(|(r, n)| format!("{} {n}", r.name()))
        .collect::<Vec<_>>()
        .join(", ")
}

/// Runs `sgp workspace`.
pub fn run(a: &WorkspaceArgs) -> Result<u8, Failure> {
    let model = a.platform.load().map_err(Failure::input)?;
    let [nx, ny] = numbers::<2>("grid", &a.grid)?;
    if !(nx.fract() == 0.0 && ny.fract() == 0.0 && (1.0..=2000.0).contains(&nx) && (1.0..=2000.0).contains(&ny)) {
        return Err(Failure::input(format!("--grid `{}`: two whole numbers in 1..=2000", a.grid)));
    }
    let (nx, ny) = (nx as usize, ny as usize);
    let (dx, dy) = default_ranges(&model);
    let xr = a.x.as_deref().map(|t| range("x", t)).transpose()?.unwrap_or(dx);
    let yr = a.y.as_deref().map(|t| range("y", t)).transpose()?.unwrap_or(dy);
    let orientations = if a.orientation.is_empty() {
        vec![[0.0; 3]]
    } else {
        a.orientation.iter().map(|t| numbers::<3>("orientation", t)).collect::<Result<_, _>>()?
    };
    let reference: Option<(String, Vec<Sample>)> = match (a.case, &a.trajectory) {
        (Some(n), _) => {
            let case = Case::new(n).ok_or_else(|| Failure::input(format!("no case {n} (1..7)")))?;
            Some((format!("case {n}"), case.samples(CASE_SAMPLES)))
        }
        (None, Some(p)) => {
            let name = p.file_name().map_or_else(|| p.display().to_string(), |n| n.to_string_lossy().into_owned());
            Some((name, load_trajectory(p).map_err(Failure::input)?))
        }
        (None, None) => None,
    };
    let zs = if !a.z.is_empty() {
        a.z.clone()
    } else if let Some(h) = model.home() {
        vec![h[2]]
    } else if let Some(z) = mid_stroke_z(&model) {
        vec![z]
    } else if let Some((_, s)) = reference.as_ref().filter(|(_, s)| !s.is_empty()) {
        vec![s[0].x[2]]
    } else {
        // Case 1's start, the height of the paper's cases 1-3 and 7 (1 m).
        vec![Case::new(1).map_or(1.0, |c| c.samples(1)[0].x[2])]
    };
    if let Some(z) = zs.iter().find(|z| !z.is_finite()) {
        return Err(Failure::input(format!("--z {z} is not finite")));
    }
    if !(a.max_condition.is_finite() && a.max_condition >= 1.0) {
        return Err(Failure::input(format!("--max-condition {} must be a finite number >= 1", a.max_condition)));
    }
    let at = a.at.as_deref().map(|t| numbers::<3>("at", t)).transpose()?;
    let (rr, pr) = (range("roll", &a.roll)?, range("pitch", &a.pitch)?);
    let threads = a.threads.map_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()), |n| n as usize);
    create_out_dir(&a.out)?;

    let (xs, ys) = (axis(xr.0, xr.1, nx), axis(yr.0, yr.1, ny));
    let mut all_poses = Vec::new();
    for o in &orientations {
        for &z in &zs {
            all_poses.extend(poses(&xs, &ys, |x, y| [x, y, z, o[0], o[1], o[2]]));
        }
    }
    let started = Instant::now();
    let cells = classify_all(&model, &all_poses, a.max_condition, threads);
    let took = started.elapsed();
    eprintln!(
        "{}: {} x {} x {} slices x {} orientations = {} poses on {threads} threads in {:.3} s",
        model.name(),
        nx,
        ny,
        zs.len(),
        orientations.len(),
        all_poses.len(),
        took.as_secs_f64()
    );
    eprintln!("  {}", tally(&cells));
    write_csv(&a.out.join("position.csv"), &all_poses, &cells)?;
    let path: Vec<(f64, f64)> =
        reference.as_ref().map(|(_, s)| s.iter().map(|s| (s.x[0], s.x[1])).collect()).unwrap_or_default();
    let per_map = nx * ny;
    for (j, o) in orientations.iter().enumerate() {
        for (k, &z) in zs.iter().enumerate() {
            let start = (j * zs.len() + k) * per_map;
            let map = HeatMap {
                title: format!(
                    "{}: z = {} m, roll, pitch, yaw = {}, {}, {} rad",
                    model.name(),
                    short(z),
                    short(o[0]),
                    short(o[1]),
                    short(o[2])
                ),
                x_label: "x (m)".into(),
                y_label: "y (m)".into(),
                xs: xs.clone(),
                ys: ys.clone(),
                cells: cells[start..start + per_map].to_vec(),
                path: path.clone(),
                path_name: reference.as_ref().map(|(n, _)| n.clone()).unwrap_or_default(),
            };
            let file = a.out.join(format!("xy_o{}_z{}.svg", j + 1, k + 1));
            write_figure(&file, &map).map_err(|e| Failure::from(OutputError::Plot(e)))?;
        }
    }
    if let Some([px, py, pz]) = at {
        let (rs, ps) = (axis(rr.0, rr.1, nx), axis(pr.0, pr.1, ny));
        let o_poses = poses(&rs, &ps, |r, p| [px, py, pz, r, p, a.yaw]);
        let o_cells = classify_all(&model, &o_poses, a.max_condition, threads);
        eprintln!("  orientations at ({px}, {py}, {pz}) m, yaw {} rad: {}", a.yaw, tally(&o_cells));
        write_csv(&a.out.join("orientation.csv"), &o_poses, &o_cells)?;
        let map = HeatMap {
            title: format!(
                "{}: orientations at x, y, z = {}, {}, {} m, yaw {} rad",
                model.name(),
                short(px),
                short(py),
                short(pz),
                short(a.yaw)
            ),
            x_label: "roll phi_x (rad)".into(),
            y_label: "pitch phi_y (rad)".into(),
            xs: rs,
            ys: ps,
            cells: o_cells,
            path: Vec::new(),
            path_name: String::new(),
        };
        write_figure(&a.out.join("rp.svg"), &map).map_err(|e| Failure::from(OutputError::Plot(e)))?;
    }
    eprintln!("written to {}", a.out.display());
    Ok(OK)
}
