//! `sgp simulate`: the platform's motion under actuator forces (a table, or
//! the feed-forward of a reference trajectory with an optional PD loop),
//! by RK4 on forward dynamics ([`sgp_core::simulate`]), with a payload and
//! a force limit as what-ifs. Output: the trajectory CSV (`t,x..ddphi_z`)
//! plus `tau1..tau6` and `status`, full precision; a summary on stderr; an
//! optional plot of the pose and its deviation from the reference.

use std::io::Write;
use std::ops::ControlFlow;
use std::path::{Path, PathBuf};

use clap::{ArgGroup, Args};
use plotters::coord::Shift;
use plotters::prelude::*;
use sgp_core::simulate::{
    Force, Options, Pd, Reference, SampledTrajectory, SetupError, SimError, Simulator, State, StepRecord, TauTable,
    DEFAULT_DT,
};
use sgp_core::trajectory::{load_trajectory, CASE_DURATION, POSE_NAMES, TRAJECTORY_HEADER};
use sgp_core::{Case, Platform, LIMBS};

use crate::exit::{Failure, INFEASIBLE, OK};
use crate::output::{open_output, OutputError, Outputs};
use crate::peak::{LargestMagnitude, Peak};
use sgp_plot::{line_panel, page, write_figure, Figure, Line, PanelStyle, PlotError, DENSE_PANEL, PALETTE};

/// Arguments of `sgp simulate`.
#[derive(Debug, Clone, Args)]
#[command(group = ArgGroup::new("reference").required(true).args(["case", "trajectory"]))]
#[command(group = ArgGroup::new("forces").required(true).args(["tau", "feedforward"]))]
pub struct SimulateArgs {
    #[command(flatten)]
    pub platform: crate::platform_arg::PlatformArg,
    /// The reference: one of the paper's seven trajectories (exact at any time).
    #[arg(long, value_parser = clap::value_parser!(u8).range(1..=7))]
    pub case: Option<u8>,
    /// The reference: a trajectory CSV (interpolated: cubic Hermite on x
    /// with x' as slopes, x'' linear between samples).
    #[arg(long, value_name = "FILE.csv")]
    pub trajectory: Option<PathBuf>,
    /// Actuator forces from a CSV with columns t,tau1..tau6 (N), held from
    /// one row to the next (zero-order hold).
    #[arg(long, value_name = "FILE.csv")]
    pub tau: Option<PathBuf>,
    /// Actuator forces: the inverse solution of the reference (on the
    /// platform without the payload).
    #[arg(long)]
    pub feedforward: bool,
    /// PD stiffness per limb (N/m) on d_ref - d (needs --feedforward).
    #[arg(long, value_name = "N/m", allow_negative_numbers = true)]
    pub kp: Option<f64>,
    /// PD damping per limb (N s/m) on d_ref' - d' (needs --feedforward).
    #[arg(long, value_name = "N s/m", allow_negative_numbers = true)]
    pub kd: Option<f64>,
    /// A payload (kg) at the platform's centre of mass, unknown to the
    /// feed-forward [default: the platform file's `[payload] mass`, else 0].
    #[arg(long, value_name = "KG", allow_negative_numbers = true)]
    pub payload_mass: Option<f64>,
    /// Clamp every tau_i to [-N, N] (the platform file's `[limits]` force
    /// limit, if any, clamps them too: the actuators cannot push past it).
    #[arg(long, value_name = "N", allow_negative_numbers = true)]
    pub tau_limit: Option<f64>,
    /// The RK4 time step (s); default 0.001.
    #[arg(long, value_name = "S", allow_negative_numbers = true)]
    pub dt: Option<f64>,
    /// How long to simulate (s); default: the reference's span (a case: one period).
    #[arg(long, value_name = "S", allow_negative_numbers = true)]
    pub duration: Option<f64>,
    /// The output CSV (--out).
    #[command(flatten)]
    pub out: crate::output::OutArg,
    /// Write a plot of the pose and of its deviation from the reference (.svg or .png).
    #[arg(long, value_name = "FILE.svg|FILE.png")]
    pub plot: Option<PathBuf>,
}

/// A validated `sgp simulate` configuration.
#[derive(Debug, Clone)]
pub struct SimulateConfig {
    /// The simulator (model, plant, force input, options).
    pub simulator: Simulator,
    /// The reference (initial state, deviation).
    pub reference: Reference,
    /// Steps to take.
    pub steps: usize,
    /// A title for the plot and the summary.
    pub title: String,
    /// The output CSV and the plot.
    pub outputs: Outputs,
}

impl SimulateConfig {
    /// Validates the arguments: loads the platform, the reference and the
    /// force table, checks every number, builds the simulator.
    pub fn from_args(a: &SimulateArgs) -> Result<Self, Failure> {
        let platform: Platform = a.platform.load().map_err(Failure::input)?;
        let (reference, what) = match (a.case, &a.trajectory) {
            (Some(n), None) => {
                let case = Case::new(n).ok_or_else(|| Failure::input(format!("no case {n} (1..7)")))?;
                (Reference::Case(case), format!("case {n}, {}", case.title()))
            }
            (None, Some(path)) => {
                let samples = load_trajectory(path).map_err(Failure::input)?;
                let origin = path.display().to_string();
                (Reference::Sampled(SampledTrajectory::new(samples, &origin).map_err(Failure::input)?), origin)
            }
            _ => return Err(Failure::input("give exactly one of --case and --trajectory")),
        };
        if (a.kp.is_some() || a.kd.is_some()) && !a.feedforward {
            return Err(Failure::input(
                "--kp and --kd set a PD loop on top of the feed-forward: they need --feedforward (not --tau)",
            ));
        }
        let number = |name: &str, v: f64, positive: bool| {
            let ok = v.is_finite() && if positive { v > 0.0 } else { v >= 0.0 };
            if ok {
                Ok(v)
            } else {
                let want = if positive { "> 0" } else { ">= 0" };
                Err(Failure::input(format!("{name} must be a finite number {want}, found {v}")))
            }
        };
        let dt = number("--dt (s)", a.dt.unwrap_or(DEFAULT_DT), true)?;
        let t0 = reference.start();
        let span = match reference.end() {
            Some(end) => end - t0,
            None => CASE_DURATION,
        };
        let duration = number("--duration (s)", a.duration.unwrap_or(span), true)?;
        if let Some(end) = reference.end() {
            if duration > span * (1.0 + 1e-12) {
                return Err(Failure::input(format!(
                    "--duration {duration} s runs past the end of the reference {what}: its samples span [{t0}, {end}] s"
                )));
            }
        }
        let steps = (duration / dt + 1e-9).floor();
        if steps < 1.0 {
            return Err(Failure::input(format!("--duration {duration} s is shorter than one step of --dt {dt} s")));
        }
        if steps > 1e8 {
            return Err(Failure::input(format!("{steps} steps (--duration / --dt) is more than 1e8")));
        }
        let mut label = String::new();
        let force = match &a.tau {
            Some(path) => {
                let table = TauTable::load(path).map_err(Failure::input)?;
                if table.start() > t0 {
                    return Err(Failure::input(format!(
                        "{}: the forces start at t = {} s, after the simulation's start {t0} s (the reference's first sample)",
                        path.display(),
                        table.start()
                    )));
                }
                label += &format!("forces from {}", path.display());
                Force::Table(table)
            }
            None => {
                let pd =
                    (a.kp.is_some() || a.kd.is_some()).then(|| Pd { kp: a.kp.unwrap_or(0.0), kd: a.kd.unwrap_or(0.0) });
                label += "feed-forward";
                if let Some(pd) = pd {
                    label += &format!(" + PD (kp = {} N/m, kd = {} N s/m)", pd.kp, pd.kd);
                }
                Force::FeedForward { reference: reference.clone(), pd }
            }
        };
        let payload = a.payload_mass.unwrap_or(platform.payload_mass());
        if payload != 0.0 || a.payload_mass.is_some() {
            label += &format!(", payload {payload} kg");
        }
        if let Some(l) = a.tau_limit {
            label += &format!(", |tau| <= {l} N");
        }
        let options = Options { dt, payload: Some(payload), tau_limit: a.tau_limit };
        let title = format!("{}: {what}; {label}", platform.name());
        let simulator =
            Simulator::new(platform, force, options).map_err(|e| Failure::input(format!("{}: {e}", flag(&e))))?;
        let outputs = Outputs::from_args(&a.out.name, a.plot.as_deref())?;
        Ok(Self { simulator, reference, steps: steps as usize, title, outputs })
    }
}

/// The flag of the option a setup error is about: the field's name in
/// kebab case (`--dt`, `--tau-limit`, `--kp`), the payload's `--payload-mass`.
fn flag(e: &SetupError) -> String {
    match e.option() {
        "payload" => "--payload-mass".into(),
        option => format!("--{}", option.replace('_', "-")),
    }
}

/// The output header: the trajectory columns, tau1..tau6, status.
pub fn header() -> String {
    let mut h: Vec<String> = TRAJECTORY_HEADER.iter().map(|s| s.to_string()).collect();
    h.extend((1..=LIMBS).map(|i| format!("tau{i}")));
    h.push("status".into());
    h.join(",")
}

fn write_row<W: Write>(w: &mut W, r: &StepRecord) -> std::io::Result<()> {
    for (k, v) in r.sample.to_row().iter().chain(r.tau.iter()).enumerate() {
        if k > 0 {
            w.write_all(b",")?;
        }
        write!(w, "{v:?}")?;
    }
    writeln!(w, ",ok")
}

/// The row of the state where the run stopped: t, and x, x' when the
/// failure is about a state; empty numbers otherwise; the status.
fn write_failure<W: Write>(w: &mut W, e: &SimError) -> std::io::Result<()> {
    write!(w, "{:?}", e.t())?;
    let state = match e {
        SimError::Infeasible { state, .. } => Some(state),
        _ => None,
    };
    for k in 0..12 {
        match state {
            Some(s) => write!(w, ",{:?}", if k < 6 { s.x[k] } else { s.xd[k - 6] })?,
            None => w.write_all(b",")?,
        }
    }
    for _ in 0..6 + LIMBS {
        w.write_all(b",")?;
    }
    writeln!(w, ",{}", e.status())
}

/// What the plot draws: per record t, the pose and its deviation.
#[derive(Debug, Clone, Default)]
struct Series {
    t: Vec<f64>,
    x: Vec<[f64; 6]>,
    deviation: Vec<[f64; 6]>,
}

/// `sgp simulate`. Returns 0, or 1 when the run stopped at an infeasible state.
pub fn run(config: &SimulateConfig) -> Result<u8, Failure> {
    let mut out = open_output(config.outputs.out.as_deref())?;
    // A reader that went away (`| head`) ends the run quietly (exit 0).
    let io = |e: std::io::Error| Failure::from(OutputError::Write(e));
    writeln!(out, "{}", header()).map_err(io)?;
    let mut sim = config.simulator.clone();
    let reference = &config.reference;
    let initial = State::of(&reference.first());
    let limit = sim.options().tau_limit;
    let saturation = sim.plant().limits().and_then(|l| l.force);
    let mut saturated = 0usize;
    // The deviations from 0 at t = 0 (they are >= 0); the forces by magnitude.
    let zero = Peak { value: 0.0, t: 0.0 };
    let (mut position, mut angle) = (zero, zero);
    let mut peaks = [LargestMagnitude::default(); LIMBS];
    let (mut records, mut clamped) = (0usize, 0usize);
    let mut series = config.outputs.plot.as_ref().map(|_| Series::default());
    let mut write_error = None;
    let result = sim.run(initial, config.steps, |r| {
        if let Err(e) = write_row(&mut out, r) {
            write_error = Some(e);
            return ControlFlow::Break(());
        }
        records += 1;
        let t = r.sample.t;
        let dev: [f64; 6] = match reference.sample(t) {
            Some(want) => std::array::from_fn(|c| r.sample.x[c] - want.x[c]),
            None => [f64::NAN; 6],
        };
        position.max(dev[..3].iter().fold(0.0, |m, v| m.max(v.abs())), t);
        angle.max(dev[3..].iter().fold(0.0, |m, v| m.max(v.abs())), t);
        for (i, v) in r.tau.iter().enumerate() {
            peaks[i].add(*v, t);
            clamped += limit.is_some_and(|l| v.abs() == l) as usize;
            saturated += saturation.is_some_and(|[lo, hi]| *v == lo || *v == hi) as usize;
        }
        if let Some(s) = series.as_mut() {
            s.t.push(t);
            s.x.push(r.sample.x);
            s.deviation.push(dev);
        }
        ControlFlow::Continue(())
    });
    if let Some(e) = write_error {
        return Err(io(e));
    }
    if let Err(e) = &result {
        write_failure(&mut out, e).map_err(io)?;
    }
    out.flush().map_err(io)?;
    drop(out);
    let dt = sim.options().dt;
    eprintln!("{}", config.title);
    eprintln!(
        "steps: {} of {} (dt = {dt} s, t = {} .. {} s)",
        records.saturating_sub(1),
        config.steps,
        initial.t,
        initial.t + records.saturating_sub(1) as f64 * dt
    );
    eprintln!(
        "max deviation from the reference: position {:.3e} m (t = {:.6} s), orientation {:.3e} rad (t = {:.6} s)",
        position.value, position.t, angle.value, angle.t
    );
    eprintln!("peak |tau_i| (N):");
    for (i, p) in peaks.iter().enumerate() {
        let (tau, t) = p.get().unwrap_or((0.0, 0.0));
        eprintln!("  limb {}: {:10.4} N at t = {:.6} s", i + 1, tau.abs(), t);
    }
    if let Some(l) = limit {
        eprintln!("forces at the limit {l} N: {clamped} of {}", records * LIMBS);
    }
    if let Some([lo, hi]) = saturation {
        eprintln!("forces saturated at the platform's force limit [{lo}, {hi}] N: {saturated} of {}", records * LIMBS);
    }
    match &result {
        Ok(_) => eprintln!("final status: ok"),
        Err(e) => eprintln!("final status: {} ({e})", e.status()),
    }
    if let (Some(path), Some(s)) = (&config.outputs.plot, &series) {
        write_plot(path, &config.title, s).map_err(Failure::runtime)?;
        eprintln!("plot written to {}", path.display());
    }
    Ok(if result.is_ok() { OK } else { INFEASIBLE })
}

const LEGEND_WIDTH: u32 = 150;

fn y_range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) =
        values.filter(|v| v.is_finite()).fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| (lo.min(v), hi.max(v)));
    if lo > hi {
        return (-1.0, 1.0);
    }
    let pad = ((hi - lo) * 0.05).max(hi.abs().max(lo.abs()) * 1e-6).max(1e-15);
    (lo - pad, hi + pad)
}

fn draw<DB: DrawingBackend>(root: DrawingArea<DB, Shift>, title: &str, data: &Series, s: u32) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    let t0 = data.t.first().copied().unwrap_or(0.0);
    let t1 = data.t.last().copied().filter(|t| *t > t0).unwrap_or(t0 + 1.0);
    let root = page(&root, title, 20, s)?;
    let panels = root.split_evenly((4, 1));
    let specs: [(&str, bool, std::ops::Range<usize>); 4] = [
        ("position (m)", false, 0..3),
        ("orientation (rad)", false, 3..6),
        ("position deviation from the reference (m)", true, 0..3),
        ("orientation deviation from the reference (rad)", true, 3..6),
    ];
    let style = PanelStyle { y_labels: 80, legend_width: LEGEND_WIDTH, ..DENSE_PANEL };
    for (area, (ylabel, deviation, coords)) in panels.iter().zip(specs) {
        let rows = if deviation { &data.deviation } else { &data.x };
        let y = y_range(rows.iter().flat_map(|r| coords.clone().map(move |c| r[c])));
        let lines: Vec<Line> = coords
            .enumerate()
            .map(|(k, c)| {
                let points = data.t.iter().zip(rows).map(|(t, r)| (*t, r[c])).filter(|(_, v)| v.is_finite()).collect();
                let name = if deviation { format!("{} - ref", POSE_NAMES[c]) } else { POSE_NAMES[c].to_string() };
                Line::solid(name, PALETTE[k], 3.0 - 0.75 * k as f64, points)
            })
            .collect();
        line_panel(area, ((t0, t1), y), ["time t (s)", ylabel], &lines, &style, s)?;
    }
    root.present().map_err(|e| e.to_string())
}

/// The figure of a run: its title and series.
struct SimulationFigure<'a> {
    title: &'a str,
    series: &'a Series,
}

impl Figure for SimulationFigure<'_> {
    fn size(&self) -> (u32, u32) {
        (1100, 1200)
    }
    fn has_data(&self) -> bool {
        !self.series.t.is_empty()
    }
    fn draw<DB: DrawingBackend>(&self, root: DrawingArea<DB, Shift>, s: u32) -> Result<(), String>
    where
        DB::ErrorType: 'static,
    {
        draw(root, self.title, self.series, s)
    }
}

/// Writes the plot (`.svg` or `.png`, 1100 x 1200 pixels).
fn write_plot(path: &Path, title: &str, series: &Series) -> Result<(), PlotError> {
    write_figure(path, &SimulationFigure { title, series })
}
