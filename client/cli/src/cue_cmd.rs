//! `sgp cue`: motion cueing of a vehicle's motion (a CSV or a built-in
//! maneuver) into platform motion, offline: the trajectory columns plus
//! what the motion delivers and costs, a summary with the fidelity metric,
//! optionally a plot and the metrics as JSON. The algorithms are
//! `sgp_core::cueing`'s; `docs/cueing.md` has the equations.

use std::collections::BTreeMap;
use std::io::Write;
use std::path::{Path, PathBuf};

use clap::{Args, ValueEnum};
use plotters::coord::Shift;
use plotters::prelude::*;
use sgp_core::cueing::{self, fidelity, Algorithm, CueFlags, CueSample, Cueing, Fidelity, LAG_FREQUENCIES};
use sgp_core::limits::{self, LimitKind};
use sgp_core::maneuver::{load_vehicle, Maneuver, VehicleMotion};
use sgp_core::platform_file::load_platform;
use sgp_core::trajectory::TRAJECTORY_HEADER;
use sgp_core::{substructure, Platform, Workspace, LIMBS};

use crate::exit::{Failure, INFEASIBLE, OK};
use crate::output::{open_output, OutputError, Outputs};
use sgp_plot::{
    line_panel, padded_range, page_halves, time_span, write_figure, Figure, Line, PanelStyle, PALETTE, PANEL,
};

/// The cueing algorithm (`--algorithm`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum AlgorithmArg {
    /// Force-aware: a model-predictive controller of the delivered specific
    /// force within an envelope of the platform verified against the stroke
    /// and every limit.
    Sgp,
    /// The classical washout (Reid and Nahon 1985).
    Classical,
}

/// Arguments of `sgp cue`.
#[derive(Debug, Clone, Args)]
#[command(group = clap::ArgGroup::new("source").required(true).args(["input", "maneuver"]))]
pub struct CueArgs {
    /// Built-in platform name (tsai2000) or a platform TOML file; its
    /// `[cueing]` table gives the parameters, `[home]` (or `[cueing]
    /// neutral`) the neutral pose, `[limits]` and the stroke what the sgp
    /// algorithm keeps to.
    #[arg(long, default_value = "tsai2000", value_name = "tsai2000|FILE.toml")]
    pub platform: String,
    /// Vehicle motion: a CSV with the columns t,fx,fy,fz,wx,wy,wz (uniform
    /// t, s; specific force at the head, m/s^2, vehicle frame, fz = +g at
    /// rest; angular velocity, rad/s).
    #[arg(long, value_name = "FILE.csv")]
    pub input: Option<PathBuf>,
    /// A built-in maneuver: braking, slalom, lane_change, acceleration,
    /// multisine, yaw_turn, heave_bumps (docs/cueing.md gives their parameters).
    #[arg(long, value_name = "NAME")]
    pub maneuver: Option<String>,
    /// The sample rate of --maneuver (Hz).
    #[arg(long, default_value_t = 100.0, value_name = "HZ")]
    pub rate: f64,
    /// The algorithm (default: the platform file's `[cueing] algorithm`, else sgp).
    #[arg(long, value_enum)]
    pub algorithm: Option<AlgorithmArg>,
    /// The common gain of every channel (default: `[cueing] gain`, else 1).
    #[arg(long, conflicts_with = "fit_gain")]
    pub gain: Option<f64>,
    /// Find by bisection the largest gain in [0.001, 1] at which this motion
    /// stays within the stroke and every limit, and cue at it.
    #[arg(long)]
    pub fit_gain: bool,
    /// The sgp algorithm's preview (s, >= 0): its MPC tracks the vehicle's
    /// actual future over the first SECONDS of its horizon (the whole drive
    /// is known offline; the last sample held beyond its end). Default:
    /// `[cueing] preview`, else 4 (the horizon: all of it looks ahead). 0 is
    /// the causal algorithm, what the daemon's `cue` kind does (it has no
    /// future): `--preview 0` gives its rows (docs/cueing.md sections 5, 10).
    #[arg(long, value_name = "SECONDS")]
    pub preview: Option<f64>,
    /// Output CSV file, or - for stdout: the trajectory columns
    /// (t,x..phi_z,vx..dphi_z,ax..ddphi_z, which `sgp solve` reads as they
    /// are), then fx,fy,fz,wz (the vehicle's), fx_d,fy_d,fz_d,wz_d (what the
    /// platform delivers at the head), tau1..tau6 (N), d1..d6 (m), kappa (1;
    /// kept for the layout), cue (ok, governed: the plan within the reach
    /// failed its check and the safe box planned, or a QP was relaxed,
    /// held: braked, tilt_clipped, breach),
    /// status (the solve's) and limit (the limits broken, joined by +).
    #[arg(long, default_value = "-", value_name = "FILE.csv|-")]
    pub out: String,
    /// Write a plot: vehicle against delivered specific force, limb lengths
    /// against the stroke (.svg or .png).
    #[arg(long, value_name = "FILE.svg|FILE.png")]
    pub plot: Option<PathBuf>,
    /// Write the summary (gain, violations, the fidelity metric) as one JSON object.
    #[arg(long, value_name = "FILE.json")]
    pub metrics: Option<PathBuf>,
}

/// Where the vehicle motion comes from.
#[derive(Debug, Clone)]
pub enum CueSource {
    /// A CSV file.
    File(PathBuf),
    /// A built-in maneuver.
    Maneuver(Maneuver),
}

/// A validated `sgp cue` configuration.
#[derive(Debug, Clone)]
pub struct CueConfig {
    /// The model.
    pub platform: Platform,
    /// The cueing parameters (the file's, with --algorithm and --gain applied).
    pub cueing: Cueing,
    /// Where the motion comes from.
    pub source: CueSource,
    /// The vehicle motion.
    pub motion: VehicleMotion,
    /// Fit the gain first.
    pub fit_gain: bool,
    /// The output CSV and the plot.
    pub outputs: Outputs,
    /// Metrics file.
    pub metrics: Option<PathBuf>,
}

impl CueConfig {
    /// Validates the arguments: loads the platform and the motion.
    pub fn from_args(a: &CueArgs) -> Result<Self, Failure> {
        let platform = load_platform(&a.platform).map_err(Failure::input)?;
        let mut cue = *platform.cueing();
        if let Some(alg) = a.algorithm {
            cue.algorithm = match alg {
                AlgorithmArg::Sgp => Algorithm::Sgp,
                AlgorithmArg::Classical => Algorithm::Classical,
            };
        }
        if let Some(g) = a.gain {
            if !(g.is_finite() && g >= 0.0) {
                return Err(Failure::input(format!("--gain {g} must be a finite number >= 0")));
            }
            cue.gain = g;
        }
        if let Some(p) = a.preview {
            if !(p.is_finite() && p >= 0.0) {
                return Err(Failure::input(format!("--preview {p} must be a finite number of seconds >= 0")));
            }
            cue.preview = p;
        }
        if cue.neutral.is_none() {
            return Err(Failure::input(format!("{}: {}", a.platform, cueing::CueError::NoNeutral)));
        }
        let (source, motion) = match (&a.input, &a.maneuver) {
            (Some(path), None) => (CueSource::File(path.clone()), load_vehicle(path).map_err(Failure::input)?),
            (None, Some(name)) => {
                let m = Maneuver::from_name(name).ok_or_else(|| {
                    Failure::input(format!("no maneuver `{name}` (the maneuvers: {})", Maneuver::names()))
                })?;
                if !(a.rate.is_finite() && a.rate > 0.0 && a.rate <= 100_000.0) {
                    return Err(Failure::input(format!("--rate {} must be in (0, 100000] Hz", a.rate)));
                }
                (CueSource::Maneuver(m), m.samples(platform.gravity(), 1.0 / a.rate))
            }
            _ => return Err(Failure::input("give exactly one of --input and --maneuver")),
        };
        let outputs = Outputs::from_args(&a.out, a.plot.as_deref())?;
        Ok(Self { platform, cueing: cue, source, motion, fit_gain: a.fit_gain, outputs, metrics: a.metrics.clone() })
    }

    /// The motion's name for the summary and the plot.
    pub fn title(&self) -> String {
        let what = match &self.source {
            CueSource::File(p) => p.display().to_string(),
            CueSource::Maneuver(m) => m.name().to_string(),
        };
        format!("{}: {}, {} cueing", self.platform.name(), what, self.cueing.algorithm.name())
    }
}

/// One output row's solve: the limb forces and lengths, the status, the limits broken.
struct Solved {
    tau: Option<[f64; LIMBS]>,
    d: Option<[f64; LIMBS]>,
    status: &'static str,
    limits: u32,
}

fn solve(model: &Platform, ws: &mut Workspace, c: &CueSample) -> Solved {
    match substructure::solve(model, ws, &c.sample) {
        Ok(()) => {
            let sol = ws.solution();
            let check = limits::check(model, &c.sample.x, sol);
            Solved { tau: Some(sol.tau), d: Some(sol.d), status: "ok", limits: check.flags }
        }
        Err(e) => Solved { tau: None, d: None, status: e.status().name(), limits: 0 },
    }
}

/// The extra columns after the trajectory's.
fn extra_header() -> Vec<String> {
    let mut h: Vec<String> = ["fx", "fy", "fz", "wz", "fx_d", "fy_d", "fz_d", "wz_d"].map(String::from).to_vec();
    h.extend((1..=LIMBS).map(|i| format!("tau{i}")));
    h.extend((1..=LIMBS).map(|i| format!("d{i}")));
    h.extend(["kappa", "cue", "status", "limit"].map(String::from));
    h
}

/// What the summary and the metrics JSON report.
#[derive(Debug, Clone, Default)]
struct Report {
    samples: usize,
    failed: BTreeMap<&'static str, usize>,
    limits: BTreeMap<&'static str, usize>,
    violations: usize,
    governed: usize,
    held: usize,
    tilt_clipped: usize,
}

fn json_number(v: f64) -> serde_json::Value {
    serde_json::Number::from_f64(v).map_or(serde_json::Value::Null, serde_json::Value::Number)
}

/// `sgp cue`.
pub fn run(config: &CueConfig) -> Result<u8, Failure> {
    let model = &config.platform;
    let mut cue = config.cueing;
    if config.fit_gain {
        cue.gain = cueing::fit_gain(model, &cue, &config.motion).map_err(|e| match e {
            cueing::CueError::NoFeasibleGain { .. } => Failure { code: INFEASIBLE, message: e.to_string() },
            e => Failure::input(e),
        })?;
    }
    let out_samples = cueing::run(model, &cue, &config.motion).map_err(Failure::input)?;
    let mut out = open_output(config.outputs.out.as_deref())?;
    let io = |e: std::io::Error| Failure::from(OutputError::Write(e));
    let mut header: Vec<String> = TRAJECTORY_HEADER.map(String::from).to_vec();
    header.extend(extra_header());
    writeln!(out, "{}", header.join(",")).map_err(io)?;
    let mut ws = Workspace::new(model);
    let mut report = Report { samples: out_samples.len(), ..Report::default() };
    let mut plot =
        CuePlot { title: config.title(), stroke: model.stroke().map(|s| [s.min, s.max]), ..Default::default() };
    for (v, c) in config.motion.samples.iter().zip(&out_samples) {
        let solved = solve(model, &mut ws, c);
        if solved.status != "ok" {
            *report.failed.entry(solved.status).or_default() += 1;
        }
        for k in LimitKind::in_flags(solved.limits) {
            *report.limits.entry(k.name()).or_default() += 1;
        }
        report.violations += (solved.status != "ok" || solved.limits != 0) as usize;
        report.governed += c.flags.has(CueFlags::GOVERNED) as usize;
        report.held += c.flags.has(CueFlags::HELD) as usize;
        report.tilt_clipped += c.flags.has(CueFlags::TILT_CLIPPED) as usize;
        let mut row: Vec<String> = c.sample.to_row().iter().map(|x| format!("{x:?}")).collect();
        let d = &c.delivered;
        for x in [v.f[0], v.f[1], v.f[2], v.w[2], d.f[0], d.f[1], d.f[2], d.omega[2]] {
            row.push(format!("{x:?}"));
        }
        for group in [solved.tau, solved.d] {
            match group {
                Some(vals) => row.extend(vals.iter().map(|x| format!("{x:?}"))),
                None => row.extend(std::iter::repeat_n(String::new(), LIMBS)),
            }
        }
        row.push(format!("{:?}", c.kappa));
        row.push(c.flags.name());
        row.push(solved.status.to_string());
        row.push(LimitKind::in_flags(solved.limits).map(LimitKind::name).collect::<Vec<_>>().join("+"));
        writeln!(out, "{}", row.join(",")).map_err(io)?;
        plot.t.push(v.t);
        plot.f.push([v.f[0], v.f[1]]);
        plot.f_d.push([d.f[0], d.f[1]]);
        plot.d.push(solved.d);
    }
    out.flush().map_err(io)?;
    drop(out);
    let delivered: Vec<_> = out_samples.iter().map(|c| c.delivered).collect();
    let fid = fidelity(&config.motion.samples, &delivered);
    print_summary(config, &cue, &report, &fid);
    if let Some(path) = &config.metrics {
        write_metrics(path, config, &cue, &report, &fid)?;
    }
    if let Some(path) = &config.outputs.plot {
        write_figure(path, &plot).map_err(Failure::runtime)?;
        eprintln!("plot written to {}", path.display());
    }
    Ok(if report.failed.is_empty() { OK } else { INFEASIBLE })
}

fn print_summary(config: &CueConfig, cue: &Cueing, r: &Report, f: &Fidelity) {
    eprintln!("{}", config.title());
    eprintln!(
        "samples: {} at {} Hz, gain {}{}",
        r.samples,
        1.0 / config.motion.dt,
        cue.gain,
        if config.fit_gain { " (fitted)" } else { "" }
    );
    if cue.algorithm == Algorithm::Sgp {
        if cue.preview > 0.0 {
            eprintln!("preview: {} s of the drive's future (offline)", cue.preview);
        } else {
            eprintln!("preview: none (causal)");
        }
        eprintln!(
            "mpc: {} samples planned within the safe box or for the next sample only (governed), {} braked (held)",
            r.governed, r.held
        );
    }
    if r.tilt_clipped > 0 {
        eprintln!("tilt capped at tilt_max: {} samples", r.tilt_clipped);
    }
    if r.violations == 0 {
        eprintln!("violations: none (stroke, force, speed, joints, limb distance)");
    } else {
        eprintln!("violations: {} samples", r.violations);
        for (k, n) in r.failed.iter().chain(&r.limits) {
            eprintln!("  {k}: {n}");
        }
    }
    // A lag is NaN where the vehicle's f has no content at that frequency:
    // say so instead of printing "NaN deg".
    let lag = |deg: f64, hz: f64| {
        if deg.is_nan() {
            format!("no lag at {hz} Hz (no signal there)")
        } else {
            format!("{deg:.1} deg at {hz} Hz")
        }
    };
    eprintln!(
        "fidelity: specific-force RMSE (x, y) {:.4} m/s^2, correlation {:.4}, yaw-rate RMSE {:.4} rad/s, lag {}, {}",
        f.rmse_xy,
        f.correlation_xy,
        f.yaw_rate_rmse,
        lag(f.lag_deg[0], LAG_FREQUENCIES[0]),
        lag(f.lag_deg[1], LAG_FREQUENCIES[1])
    );
}

fn write_metrics(path: &Path, config: &CueConfig, cue: &Cueing, r: &Report, f: &Fidelity) -> Result<(), Failure> {
    let source = match &config.source {
        CueSource::File(p) => p.display().to_string(),
        CueSource::Maneuver(m) => m.name().to_string(),
    };
    let json = serde_json::json!({
        "platform": config.platform.name(),
        "motion": source,
        "algorithm": cue.algorithm.name(),
        "gain": json_number(cue.gain),
        "fitted": config.fit_gain,
        "preview_s": json_number(cue.preview),
        "samples": r.samples,
        "rate_hz": json_number(1.0 / config.motion.dt),
        "violations": r.violations,
        "failed": r.failed,
        "limits": r.limits,
        "governed": r.governed,
        "held": r.held,
        "tilt_clipped": r.tilt_clipped,
        "rmse_xy": json_number(f.rmse_xy),
        "correlation_xy": json_number(f.correlation_xy),
        "yaw_rate_rmse": json_number(f.yaw_rate_rmse),
        "lag_deg_0_5_hz": json_number(f.lag_deg[0]),
        "lag_deg_1_hz": json_number(f.lag_deg[1]),
    });
    std::fs::write(path, format!("{json:#}\n"))
        .map_err(|e| Failure::runtime(format!("{}: cannot write: {e}", path.display())))
}

/// The plot of `sgp cue`: fx, fy of the vehicle against the platform's
/// delivered fx_d, fy_d; the limb lengths against the stroke.
#[derive(Debug, Clone, Default)]
struct CuePlot {
    title: String,
    stroke: Option<[f64; 2]>,
    t: Vec<f64>,
    f: Vec<[f64; 2]>,
    f_d: Vec<[f64; 2]>,
    d: Vec<Option<[f64; LIMBS]>>,
}

fn span(values: impl Iterator<Item = f64>) -> (f64, f64) {
    padded_range(values, 1e-6).unwrap_or((0.0, 1.0))
}

impl Figure for CuePlot {
    fn size(&self) -> (u32, u32) {
        (1100, 900)
    }
    fn has_data(&self) -> bool {
        !self.t.is_empty()
    }
    fn draw<DB: DrawingBackend>(&self, root: DrawingArea<DB, Shift>, s: u32) -> Result<(), String>
    where
        DB::ErrorType: 'static,
    {
        let (t0, t1) = time_span(self.t.iter().copied());
        let [upper, lower] = page_halves(&root, &self.title, 20, s)?;
        let style = PanelStyle { legend_width: 150, ..PANEL };
        // Specific force.
        let y = span(self.f.iter().chain(&self.f_d).flatten().copied());
        let curves = [("vehicle fx", &self.f, 0, 0, 3.0), ("delivered fx_d", &self.f_d, 0, 1, 2.0)];
        let curves_y = [("vehicle fy", &self.f, 1, 2, 3.0), ("delivered fy_d", &self.f_d, 1, 3, 2.0)];
        let lines: Vec<Line> = curves
            .into_iter()
            .chain(curves_y)
            .map(|(name, series, axis, color, w)| {
                let points = self.t.iter().zip(series.iter()).map(|(t, v)| (*t, v[axis])).collect();
                Line::solid(name, PALETTE[color], w, points)
            })
            .collect();
        line_panel(&upper, ((t0, t1), y), ["time t (s)", "specific force (m/s^2)"], &lines, &style, s)?;
        // Limb lengths.
        let stroke = self.stroke.iter().flatten().copied();
        let y = span(self.d.iter().flatten().flatten().copied().chain(stroke));
        let mut lines: Vec<Line> = (0..LIMBS)
            .map(|i| {
                let points = self.t.iter().zip(&self.d).filter_map(|(t, d)| d.map(|d| (*t, d[i]))).collect();
                Line::solid(format!("d{}", i + 1), PALETTE[i], 3.0 - 0.4 * i as f64, points)
            })
            .collect();
        if let Some(stroke) = self.stroke {
            lines.push(Line::levels("stroke", BLACK, false, (t0, t1), &stroke));
        }
        line_panel(&lower, ((t0, t1), y), ["time t (s)", "limb length d_i (m)"], &lines, &style, s)?;
        root.present().map_err(|e| e.to_string())
    }
}
