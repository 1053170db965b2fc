//! `sgp retime`: the time-optimal motion along a path under the actuators'
//! force and speed limits ([`sgp_core::retime`], TOPP-RA on the full
//! inverse dynamics), or, with `--check`, how far a given timing is from
//! them. Output: the trajectory CSV (`t,x..ddphi_z`) at a fixed rate plus
//! `binding` (the constraint that binds each row); a summary on stderr; an
//! optional plot of s' against s with the maximum-velocity curve and of
//! tau_i against time with the limits.

use std::io::Write;
use std::path::PathBuf;

use clap::{ArgGroup, Args};
use plotters::coord::Shift;
use plotters::prelude::*;
use sgp_core::csv_columns::{load_columns, ColumnSpec};
use sgp_core::path::Path;
use sgp_core::platform_file::load_platform;
use sgp_core::retime::{
    check_timing, retime, Binding, RetimeError, RetimeLimits, RetimeWorkspace, RetimedSample, TimingBreach, DEFAULT_DT,
    DEFAULT_GRID,
};
use sgp_core::trajectory::{load_trajectory, TRAJECTORY_HEADER};
use sgp_core::{Case, Platform, Sample, LIMBS};

use crate::exit::{Failure, INFEASIBLE, OK};
use crate::output::{open_output, OutputError, Outputs};
use sgp_plot::{line_panel, page_halves, write_figure, Figure, Line, PanelStyle, PALETTE, PANEL};

/// The columns of a waypoints file (others are ignored).
pub const WAYPOINT_COLUMNS: ColumnSpec =
    ColumnSpec { required: &["t", "x", "y", "z", "phi_x", "phi_y", "phi_z"], optional: &[] };

/// Arguments of `sgp retime`.
#[derive(Debug, Clone, Args)]
#[command(group = ArgGroup::new("path").required(true).args(["case", "trajectory", "waypoints"]))]
pub struct RetimeArgs {
    /// Built-in platform name (tsai2000) or a platform TOML file (its
    /// `[limits]` force and speed limits apply unless overridden, its
    /// `[payload]` is carried).
    #[arg(long, default_value = "tsai2000", value_name = "tsai2000|FILE.toml")]
    pub platform: String,
    /// The path of one of the paper's seven trajectories (its timing only
    /// parameterizes the path).
    #[arg(long, value_parser = clap::value_parser!(u8).range(1..=7))]
    pub case: Option<u8>,
    /// The path of a trajectory CSV: s = its t, x_s = x', x_ss = x''
    /// (quintic Hermite between rows).
    #[arg(long, value_name = "FILE.csv")]
    pub trajectory: Option<PathBuf>,
    /// Waypoints `t,x,y,z,phi_x,phi_y,phi_z` (t increasing, at least two):
    /// the path is the clamped cubic spline through them (C2, zero rates at
    /// both ends).
    #[arg(long, value_name = "FILE.csv")]
    pub waypoints: Option<PathBuf>,
    /// Force limit: every |tau_i| <= N [default: the platform's `[limits]`
    /// force range].
    #[arg(long, value_name = "N", allow_negative_numbers = true)]
    pub force_max: Option<f64>,
    /// Speed limit: every |d_i'| <= M/S [default: the platform's `[limits]`
    /// speed_max].
    #[arg(long, value_name = "M/S", allow_negative_numbers = true)]
    pub speed_max: Option<f64>,
    /// A payload (kg) at the platform's centre of mass, in the dynamics
    /// [default: the platform file's `[payload] mass`, else 0].
    #[arg(long, value_name = "KG", allow_negative_numbers = true)]
    pub payload_mass: Option<f64>,
    /// Grid points along the path.
    #[arg(long, default_value_t = DEFAULT_GRID as u64, value_parser = clap::value_parser!(u64).range(2..=10_000_000))]
    pub grid: u64,
    /// The output's sampling period (s).
    #[arg(long, default_value_t = DEFAULT_DT, value_name = "S", allow_negative_numbers = true)]
    pub dt: f64,
    /// Check the input's own timing instead: the largest uniform time
    /// scale k (t -> t / k) within the limits, the share of the path
    /// executable as it is, and the first sample that breaks a limit (exit
    /// 1 when one does).
    #[arg(long)]
    pub check: bool,
    /// The output CSV (--out).
    #[command(flatten)]
    pub out: crate::output::OutArg,
    /// Write a plot: s' against s with the maximum-velocity curve, and
    /// tau_i against time with the force limits (.svg or .png).
    #[arg(long, value_name = "FILE.svg|FILE.png")]
    pub plot: Option<PathBuf>,
}

/// A validated `sgp retime` configuration.
#[derive(Debug, Clone)]
pub struct RetimeConfig {
    /// The model, with the payload.
    pub model: Platform,
    /// The path.
    pub path: Path,
    /// The input's own timing, for `--check`.
    pub timing: Vec<Sample>,
    /// The limits.
    pub limits: RetimeLimits,
    /// Grid points.
    pub grid: usize,
    /// Output sampling period (s).
    pub dt: f64,
    /// Check the input's timing instead.
    pub check: bool,
    /// A title for the summary and the plot.
    pub title: String,
    /// The output CSV and the plot.
    pub outputs: Outputs,
}

impl RetimeConfig {
    /// Validates the arguments: loads the platform and the path, checks the limits.
    pub fn from_args(a: &RetimeArgs) -> Result<Self, Failure> {
        let platform = load_platform(&a.platform).map_err(Failure::input)?;
        let grid = a.grid as usize;
        let payload = a.payload_mass.unwrap_or(platform.payload_mass());
        let model = platform.with_payload(payload).map_err(|e| Failure::input(format!("--payload-mass: {e}")))?;
        let (path, timing, what) = match (a.case, &a.trajectory, &a.waypoints) {
            (Some(n), None, None) => {
                let case = Case::new(n).ok_or_else(|| Failure::input(format!("no case {n} (1..7)")))?;
                (Path::from_case(case), case.samples(grid), format!("case {n}, {}", case.title()))
            }
            (None, Some(file), None) => {
                let samples = load_trajectory(file).map_err(Failure::input)?;
                let path = Path::from_samples(&samples)
                    .map_err(|e| Failure::input(format!("{}: {e} (data row numbers)", file.display())))?;
                (path, samples, file.display().to_string())
            }
            (None, None, Some(file)) => {
                let table = load_columns(file, &WAYPOINT_COLUMNS).map_err(Failure::input)?;
                let points: Vec<(f64, [f64; 6])> =
                    table.rows.iter().map(|(_, v)| (v[0], std::array::from_fn(|k| v[k + 1]))).collect();
                let path = Path::from_waypoints(&points).map_err(|e| {
                    let line = |row: usize| table.rows.get(row.wrapping_sub(1)).map_or(0, |r| r.0);
                    match &e {
                        sgp_core::path::PathError::NotIncreasing { row, .. }
                        | sgp_core::path::PathError::NonFinite { row, .. } => {
                            Failure::input(format!("{}:{}: {e}", file.display(), line(*row)))
                        }
                        sgp_core::path::PathError::TooShort { .. } => {
                            Failure::input(format!("{}: {e}", file.display()))
                        }
                    }
                })?;
                // The spline's own timing: s' = 1.
                let timing = grid_timing(&path, grid);
                (path, timing, format!("waypoints {}", file.display()))
            }
            _ => return Err(Failure::input("give exactly one of --case, --trajectory and --waypoints")),
        };
        let mut limits = RetimeLimits::of(&model);
        if let Some(f) = a.force_max {
            if !(f.is_finite() && f > 0.0) {
                return Err(Failure::input(format!("--force-max must be a finite number > 0 N, found {f}")));
            }
            limits.force = Some([-f, f]);
        }
        if let Some(v) = a.speed_max {
            if !(v.is_finite() && v > 0.0) {
                return Err(Failure::input(format!("--speed-max must be a finite number > 0 m/s, found {v}")));
            }
            limits.speed = Some(v);
        }
        limits.validate().map_err(|e| match e {
            RetimeError::NoLimits => Failure::input(
                "no limit to retime against: give --force-max, --speed-max, or a platform file with [limits] force or speed_max",
            ),
            other => Failure::input(other),
        })?;
        if !(a.dt.is_finite() && a.dt > 0.0) {
            return Err(Failure::input(format!("--dt must be a finite number > 0 s, found {}", a.dt)));
        }
        let outputs = Outputs::from_args(&a.out.name, a.plot.as_deref())?;
        let mut title = format!("{}: {what}", model.name());
        if let Some([lo, hi]) = limits.force {
            title += &format!(", tau in [{lo}, {hi}] N");
        }
        if let Some(v) = limits.speed {
            title += &format!(", |d'| <= {v} m/s");
        }
        Ok(Self { model, path, timing, limits, grid, dt: a.dt, check: a.check, title, outputs })
    }
}

/// `grid` samples of `path` at its own timing (s' = 1, s'' = 0).
fn grid_timing(path: &Path, grid: usize) -> Vec<Sample> {
    let (s0, s1) = (path.start(), path.end());
    (0..grid)
        .map(|k| {
            let p = path.eval(s0 + (s1 - s0) * k as f64 / (grid - 1) as f64);
            Sample { t: p.s, x: p.x, xd: p.xs, xdd: p.xss }
        })
        .collect()
}

/// The output header: the trajectory columns and `binding`.
pub fn header() -> String {
    let mut h = TRAJECTORY_HEADER.join(",");
    h += ",binding";
    h
}

fn write_row<W: Write>(w: &mut W, r: &RetimedSample) -> std::io::Result<()> {
    for (k, v) in r.sample.to_row().iter().enumerate() {
        if k > 0 {
            w.write_all(b",")?;
        }
        write!(w, "{v:?}")?;
    }
    writeln!(w, ",{}", r.binding)
}

/// `sgp retime`: exit 0, or 1 when the path has no timing within the
/// limits (or, with `--check`, when the given timing breaks one).
pub fn run(config: &RetimeConfig) -> Result<u8, Failure> {
    let mut rws = RetimeWorkspace::new(&config.model, config.grid).map_err(Failure::input)?;
    if config.check {
        return run_check(config, &mut rws);
    }
    let mut rows = Vec::new();
    let started = std::time::Instant::now();
    let result = retime(&config.model, &mut rws, &config.path, &config.limits, config.dt, &mut rows);
    let elapsed = started.elapsed();
    eprintln!("{}", config.title);
    let report = match result {
        Ok(r) => r,
        Err(e @ (RetimeError::Pose { .. } | RetimeError::Geometry { .. } | RetimeError::Infeasible { .. })) => {
            eprintln!("infeasible: {e}");
            eprintln!("no timing written");
            return Ok(INFEASIBLE);
        }
        Err(e @ RetimeError::NotVerified { .. }) => return Err(Failure::input(format!("{e} (--grid)"))),
        Err(e) => return Err(Failure::runtime(e)),
    };
    let mut out = open_output(config.outputs.out.as_deref())?;
    // A reader that went away (`| head`) ends the run quietly (exit 0).
    let io = |e: std::io::Error| Failure::from(OutputError::Write(e));
    writeln!(out, "{}", header()).map_err(io)?;
    for r in &rows {
        write_row(&mut out, r).map_err(io)?;
    }
    out.flush().map_err(io)?;
    drop(out);
    eprintln!(
        "duration: {:.6} s (the input's {:.6} s: {:.3}x), {} rows every {} s",
        report.duration,
        report.input_duration,
        report.duration / report.input_duration,
        rows.len(),
        config.dt
    );
    eprintln!(
        "grid: {} points ({} bytes), {} round(s) of checking, margin {:.3e} of the limits at {} point(s); {:.3} ms",
        config.grid,
        rws.grid_bytes(),
        report.rounds,
        report.margin,
        report.margin_points,
        elapsed.as_secs_f64() * 1e3
    );
    eprintln!("peak |tau_i| {:.6} N, peak |d_i'| {:.6} m/s", report.peak_force, report.peak_speed);
    eprintln!("share of the time at the limit (within 0.1 %), per limb:");
    for i in 0..LIMBS {
        let force = config.limits.force.map_or("-".into(), |_| format!("{:5.1} %", 100.0 * report.force_share[i]));
        let speed = config.limits.speed.map_or("-".into(), |_| format!("{:5.1} %", 100.0 * report.speed_share[i]));
        eprintln!("  limb {}: force {force}, speed {speed}", i + 1);
    }
    if let Some(path) = &config.outputs.plot {
        let figure = RetimeFigure { title: &config.title, rws: &rws, rows: &rows, limits: config.limits };
        write_figure(path, &figure).map_err(Failure::runtime)?;
        eprintln!("plot written to {}", path.display());
    }
    Ok(OK)
}

fn run_check(config: &RetimeConfig, rws: &mut RetimeWorkspace) -> Result<u8, Failure> {
    let check = check_timing(&config.model, rws, &config.timing, &config.limits).map_err(Failure::runtime)?;
    let mut out = open_output(config.outputs.out.as_deref())?;
    let io = |e: std::io::Error| Failure::from(OutputError::Write(e));
    eprintln!("{}", config.title);
    match check.k_max {
        Some(k) => writeln!(out, "time_scale_max: {k:.6} (t -> t / k: k > 1 is faster than the input)"),
        None => writeln!(out, "time_scale_max: none (a sample breaks a limit at any speed)"),
    }
    .map_err(io)?;
    writeln!(out, "executable: {:.2} % of the path at the input's timing", 100.0 * check.executable).map_err(io)?;
    writeln!(out, "samples_within: {} of {}", check.within, config.timing.len()).map_err(io)?;
    match check.first_breach {
        None => writeln!(out, "first_breach: none"),
        Some((index, t, TimingBreach::Limit(binding, value))) => {
            let unit = if matches!(binding, Binding::Speed(_)) { "m/s" } else { "N" };
            writeln!(out, "first_breach: sample {} (t = {t} s): {binding} ({value} {unit})", index + 1)
        }
        Some((index, t, TimingBreach::Pose(e))) => {
            writeln!(out, "first_breach: sample {} (t = {t} s): {} ({e})", index + 1, e.status())
        }
    }
    .map_err(io)?;
    out.flush().map_err(io)?;
    Ok(if check.first_breach.is_some() { INFEASIBLE } else { OK })
}

const LEGEND_WIDTH: u32 = 190;

/// The plot: s' against s with the maximum-velocity curve and the
/// controllable sets' bound, and tau_i against time with the limits.
struct RetimeFigure<'a> {
    title: &'a str,
    rws: &'a RetimeWorkspace,
    rows: &'a [RetimedSample],
    limits: RetimeLimits,
}

impl Figure for RetimeFigure<'_> {
    fn size(&self) -> (u32, u32) {
        (1100, 900)
    }
    fn has_data(&self) -> bool {
        !self.rows.is_empty()
    }
    fn draw<DB: DrawingBackend>(&self, root: DrawingArea<DB, Shift>, s: u32) -> Result<(), String>
    where
        DB::ErrorType: 'static,
    {
        draw(root, self, s)
    }
}

fn draw<DB: DrawingBackend>(root: DrawingArea<DB, Shift>, f: &RetimeFigure<'_>, s: u32) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    let [upper, lower] = page_halves(&root, f.title, 20, s)?;
    let style = PanelStyle { legend_width: LEGEND_WIDTH, ..PANEL };
    // Upper: s' (sqrt of s'^2) against s.
    let rws = f.rws;
    let grid = rws.s();
    let (s0, s1) = (grid[0], grid[grid.len() - 1]);
    let timing: Vec<f64> = rws.x().iter().map(|x| x.sqrt()).collect();
    let top = timing.iter().fold(0.0f64, |m, v| m.max(*v)).max(1e-9) * 1.6;
    let curve = |v: &[f64]| -> Vec<(f64, f64)> {
        grid.iter().zip(v).filter(|(_, x)| **x >= 0.0).map(|(s, x)| (*s, x.sqrt().min(top))).collect()
    };
    let lines = [
        Line::solid("maximum-velocity curve", PALETTE[1], 2.0, curve(rws.mvc())),
        Line::solid("controllable bound", PALETTE[2], 1.5, curve(rws.controllable())),
        Line::solid("time-optimal s'", PALETTE[0], 3.0, grid.iter().copied().zip(timing.iter().copied()).collect()),
    ];
    let desc = ["path parameter s", "path speed s' (1/s per unit of s)"];
    line_panel(&upper, ((s0, s1), (0.0, top)), desc, &lines, &style, s)?;
    // Lower: tau_i against t, the force limits dashed.
    let t1 = f.rows.last().map_or(1.0, |r| r.sample.t).max(1e-9);
    let (mut lo, mut hi) = f.rows.iter().flat_map(|r| r.tau).fold((0.0f64, 0.0f64), |(a, b), v| (a.min(v), b.max(v)));
    if let Some([l, h]) = f.limits.force {
        lo = lo.min(l);
        hi = hi.max(h);
    }
    let pad = 0.05 * (hi - lo).max(1e-9);
    let mut lines: Vec<Line> = (0..LIMBS)
        .map(|i| {
            let points = f.rows.iter().map(|r| (r.sample.t, r.tau[i])).collect();
            Line::solid(format!("tau{}", i + 1), PALETTE[i], 3.0 - 0.35 * i as f64, points)
        })
        .collect();
    if let Some(force) = f.limits.force {
        lines.push(Line::levels("force limits", BLACK, true, (0.0, t1), &force));
    }
    line_panel(&lower, ((0.0, t1), (lo - pad, hi + pad)), ["time t (s)", "tau_i (N)"], &lines, &style, s)?;
    root.present().map_err(|e| e.to_string())
}
