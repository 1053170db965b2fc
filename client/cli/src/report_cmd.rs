//! `sgp report`: the actuator and joint sizing report of a platform over
//! the motions it must perform. Every trajectory is solved (inverse
//! dynamics, `substructure::solve`, the route of `sgp solve`), its figures
//! accumulated by [`crate::report`], and three files written into `--out DIR`:
//!
//! - `report.html`: one self-contained page (inline CSS and SVG, no script,
//!   nothing fetched): a table of contents linked to each section, the
//!   verdict per limit (the worst value, and the motion and time where it
//!   occurs), per run a table per limb and
//!   the plot of force, speed and power against time with the limits;
//! - `report.md`: the same tables in Markdown;
//! - `figures.csv`: the figures per run and limb, full precision.

use std::fmt::Write as _;
use std::path::PathBuf;

use clap::Args;
use sgp_core::platform_file::load_platform;
use sgp_core::trajectory::{load_trajectory, CASE_SAMPLES};
use sgp_core::{substructure, Case, Platform, Sample, Workspace, LIMBS};

use crate::exit::{Failure, OK};
use crate::output::{create_error, create_out_dir, OutputError};
use crate::report::{verdicts, RunFigures, Verdict};
use crate::report_plot::ReportPlot;
use sgp_plot::figure_svg;

/// Arguments of `sgp report`.
#[derive(Debug, Clone, Args)]
#[command(group = clap::ArgGroup::new("motions").required(true).multiple(true).args(["case", "trajectory", "all_cases"]))]
pub struct ReportArgs {
    /// Built-in platform name (tsai2000) or a platform TOML file (its stroke
    /// and `[limits]` give the verdicts).
    #[arg(long, default_value = "tsai2000", value_name = "tsai2000|FILE.toml")]
    pub platform: String,
    /// One of the paper's seven trajectories (repeat for more).
    #[arg(long, value_parser = clap::value_parser!(u8).range(1..=7))]
    pub case: Vec<u8>,
    /// A trajectory CSV in the reference format (repeat for more).
    #[arg(long, value_name = "FILE.csv")]
    pub trajectory: Vec<PathBuf>,
    /// All seven of the paper's trajectories.
    #[arg(long)]
    pub all_cases: bool,
    /// A payload (kg) at the platform's centre of mass, carried along every
    /// motion (the forces are those that move it).
    #[arg(long, value_name = "KG", allow_hyphen_values = true)]
    pub payload_mass: Option<f64>,
    /// Output directory (created if missing).
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
}

/// The motions of a report: (title, samples).
fn motions(a: &ReportArgs) -> Result<Vec<(String, Vec<Sample>)>, Failure> {
    let mut cases: Vec<u8> = if a.all_cases { (1..=7).collect() } else { Vec::new() };
    cases.extend(a.case.iter().filter(|c| !a.all_cases || !(1..=7).contains(*c)));
    let mut out = Vec::new();
    for n in cases {
        let case = Case::new(n).ok_or_else(|| Failure::input(format!("no case {n} (1..7)")))?;
        out.push((format!("case {n}, {}", case.title()), case.samples(CASE_SAMPLES)));
    }
    for p in &a.trajectory {
        out.push((p.display().to_string(), load_trajectory(p).map_err(Failure::input)?));
    }
    Ok(out)
}

/// Solves `samples` on `model` into the figures of a run titled `title`.
pub fn run_figures(model: &Platform, title: String, samples: &[Sample]) -> RunFigures {
    let mut ws = Workspace::new(model);
    let mut run = RunFigures::new(title);
    for s in samples {
        let outcome = substructure::solve(model, &mut ws, s).map_err(|e| e.status());
        run.add(model, s, outcome.map(|()| ws.solution()));
    }
    run
}

/// `x` with `digits` decimals, or `-` when not finite (no solved sample).
fn num(x: f64, digits: usize) -> String {
    if x.is_finite() {
        format!("{x:.digits$}")
    } else {
        "-".into()
    }
}

/// The per-limb table of a run: header and rows (text cells).
fn limb_table(r: &RunFigures) -> (Vec<&'static str>, Vec<Vec<String>>) {
    let header = vec![
        "limb",
        "peak abs(tau) (N)",
        "at t (s)",
        "RMS tau (N)",
        "peak abs(d') (m/s)",
        "peak abs(tau d') (W)",
        "RMS power (W)",
        "d min .. max (m)",
        "U-joint bend (deg)",
        "S-joint bend (deg)",
        "min distance to next limb (m)",
    ];
    let rows = (0..LIMBS)
        .map(|i| {
            let f = &r.limbs[i];
            vec![
                (i + 1).to_string(),
                num(f.peak_force.value, 3),
                num(f.peak_force.t, 4),
                num(r.rms_force(i), 3),
                num(f.peak_speed.value, 4),
                num(f.peak_power.value, 3),
                num(r.rms_power(i), 3),
                format!("{} .. {}", num(f.d_min.value, 4), num(f.d_max.value, 4)),
                num(f.universal_bend.value.to_degrees(), 2),
                num(f.spherical_bend.value.to_degrees(), 2),
                num(f.neighbour_distance.value, 4),
            ]
        })
        .collect();
    (header, rows)
}

fn verdict_rows(v: &[Verdict]) -> Vec<Vec<String>> {
    v.iter()
        .map(|v| {
            vec![
                v.what.to_string(),
                v.value.clone(),
                v.at.clone(),
                v.limit.clone(),
                format!("{:.0} %", v.used),
                if v.ok { "ok".into() } else { "EXCEEDED".into() },
            ]
        })
        .collect()
}

fn markdown_table(header: &[&str], rows: &[Vec<String>]) -> String {
    let mut s = format!("| {} |\n|{}\n", header.join(" | "), "---|".repeat(header.len()));
    for r in rows {
        let _ = writeln!(s, "| {} |", r.join(" | "));
    }
    s
}

/// `&`, `<`, `>` and `"` as HTML entities.
fn escape(text: &str) -> String {
    text.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}

fn html_table(header: &[&str], rows: &[Vec<String>], bad_last: bool) -> String {
    let mut s = String::from("<table>\n<thead><tr>");
    for h in header {
        let _ = write!(s, "<th>{}</th>", escape(h));
    }
    s.push_str("</tr></thead>\n<tbody>\n");
    for r in rows {
        let bad = bad_last && r.last().is_some_and(|c| c != "ok");
        s.push_str(if bad { "<tr class=\"bad\">" } else { "<tr>" });
        for c in r {
            let _ = write!(s, "<td>{}</td>", escape(c));
        }
        s.push_str("</tr>\n");
    }
    s.push_str("</tbody>\n</table>\n");
    s
}

const CSS: &str = "body{font-family:sans-serif;margin:0 auto;max-width:1280px;padding:0 16px;color:#222}\
h1{font-size:1.5em}h2{font-size:1.2em;margin-top:1.6em}\
table{border-collapse:collapse;margin:8px 0;font-size:0.9em}\
th,td{border:1px solid #ccc;padding:3px 8px;text-align:right}th{background:#f2f2f2}\
td:first-child,th:first-child{text-align:left}tr.bad td{background:#fde0e0}\
figure{margin:8px 0}figure svg{max-width:100%;height:auto;display:block}\
p.note{color:#555;font-size:0.9em}";

/// The CSV of the figures.
fn figures_csv(runs: &[RunFigures]) -> String {
    let mut s = String::from(
        "run,limb,peak_abs_tau,t_peak_abs_tau,rms_tau,peak_abs_speed,t_peak_abs_speed,peak_abs_power,t_peak_abs_power,\
         rms_power,d_min,d_max,peak_universal_bend,peak_spherical_bend,min_neighbour_distance,worst_condition,\
         t_worst_condition\n",
    );
    for r in runs {
        let name = format!("\"{}\"", r.title.replace('"', "\"\""));
        for i in 0..LIMBS {
            let f = &r.limbs[i];
            let v = [
                f.peak_force.value,
                f.peak_force.t,
                r.rms_force(i),
                f.peak_speed.value,
                f.peak_speed.t,
                f.peak_power.value,
                f.peak_power.t,
                r.rms_power(i),
                f.d_min.value,
                f.d_max.value,
                f.universal_bend.value,
                f.spherical_bend.value,
                f.neighbour_distance.value,
                r.worst_condition.value,
                r.worst_condition.t,
            ];
            let _ = write!(s, "{name},{}", i + 1);
            for x in v {
                if x.is_finite() {
                    let _ = write!(s, ",{x:?}");
                } else {
                    s.push(',');
                }
            }
            s.push('\n');
        }
    }
    s
}

/// Runs `sgp report`.
pub fn run(a: &ReportArgs) -> Result<u8, Failure> {
    let mut model = load_platform(&a.platform).map_err(Failure::input)?;
    if let Some(kg) = a.payload_mass {
        model = model.with_payload(kg).map_err(|e| Failure::input(format!("--payload-mass: {e}")))?;
    }
    let motions = motions(a)?;
    create_out_dir(&a.out)?;
    let runs: Vec<RunFigures> = motions.iter().map(|(t, s)| run_figures(&model, t.clone(), s)).collect();
    let verdicts = verdicts(&model, &runs);
    let limits = model.limits();
    let (force, speed) = (limits.and_then(|l| l.force), limits.and_then(|l| l.speed));
    let title = format!("Sizing report: {}", model.name());
    let hash = model.content_hash();
    let vheader = ["limit", "worst value", "where (motion, time)", "limit", "used", "verdict"];

    let mut md =
        format!("# {title}\n\nPlatform `{}`, content hash `{hash}` ({}).\n\n", model.name(), sgp_core::HASH_SCHEME);
    let mut html = format!(
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n\
         <meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n<title>{}</title>\n\
         <style>{CSS}</style>\n</head>\n<body>\n<h1>{}</h1>\n<p>Platform <code>{}</code>, content hash <code>{hash}</code>.</p>\n",
        escape(&title),
        escape(&title),
        escape(model.name())
    );
    // The contents: the verdicts, then each run, linked to its heading.
    md.push_str("Contents: [Verdicts](#verdicts)");
    html.push_str("<nav id=\"contents\">\n<h2>Contents</h2>\n<ol>\n<li><a href=\"#verdicts\">Verdicts</a></li>\n");
    for (k, r) in runs.iter().enumerate() {
        let _ = write!(md, ", [{}](#run{})", r.title, k + 1);
        let _ = writeln!(html, "<li><a href=\"#run{}\">{}</a></li>", k + 1, escape(&r.title));
    }
    md.push_str(".\n\n");
    html.push_str("</ol>\n</nav>\n");
    md.push_str("<a id=\"verdicts\"></a>\n\n## Verdicts\n\n");
    html.push_str("<h2 id=\"verdicts\">Verdicts</h2>\n");
    if verdicts.is_empty() {
        md.push_str("The platform has no stroke and no `[limits]`: nothing to check.\n\n");
        html.push_str("<p>The platform has no stroke and no <code>[limits]</code>: nothing to check.</p>\n");
    } else {
        let rows = verdict_rows(&verdicts);
        md.push_str(&markdown_table(&vheader, &rows));
        md.push('\n');
        html.push_str(&html_table(&vheader, &rows, true));
    }
    let note =
        "Peaks over the solved samples; RMS over the solved samples; bends measured from the joints' neutral axes; \
                distance: between the axes of limb i and limb i + 1 (6 and 1).";
    let _ = writeln!(md, "{note}\n");
    let _ = writeln!(html, "<p class=\"note\">{}</p>", escape(note));
    for (k, r) in runs.iter().enumerate() {
        let (header, rows) = limb_table(r);
        let failed: Vec<String> = r.failures.iter().map(|(s, n)| format!("{n} {s}")).collect();
        let failed = if failed.is_empty() { String::new() } else { format!(" (failed: {})", failed.join(", ")) };
        let head = format!(
            "{}: {} samples, {} solved{failed}, worst condition number {} at t = {} s",
            r.title,
            r.samples,
            r.solved,
            num(r.worst_condition.value, 2),
            num(r.worst_condition.t, 4)
        );
        let _ = writeln!(md, "<a id=\"run{}\"></a>\n\n## {}\n\n{head}\n", k + 1, r.title);
        md.push_str(&markdown_table(&header, &rows));
        md.push('\n');
        let _ = writeln!(html, "<h2 id=\"run{}\">{}</h2>\n<p>{}</p>", k + 1, escape(&r.title), escape(&head));
        html.push_str(&html_table(&header, &rows, false));
        if r.solved > 0 {
            let svg =
                figure_svg(&ReportPlot { run: r, force, speed }).map_err(|e| Failure::from(OutputError::Plot(e)))?;
            let _ = writeln!(html, "<figure>\n{svg}\n</figure>");
        }
    }
    html.push_str("</body>\n</html>\n");
    let write = |name: &str, text: &str| {
        let path = a.out.join(name);
        std::fs::write(&path, text).map_err(|e| Failure::from(create_error(&path, e)))
    };
    write("report.html", &html)?;
    write("report.md", &md)?;
    write("figures.csv", &figures_csv(&runs))?;
    for r in &runs {
        let peaks: Vec<String> = r.limbs.iter().map(|f| num(f.peak_force.value, 4)).collect();
        eprintln!("{}: {} of {} samples solved; peak abs(tau) (N): {}", r.title, r.solved, r.samples, peaks.join(", "));
    }
    for v in &verdicts {
        eprintln!("{}: {} of {}, {:.0} % ({})", v.what, v.value, v.limit, v.used, if v.ok { "ok" } else { "EXCEEDED" });
    }
    eprintln!("report written to {}", a.out.join("report.html").display());
    Ok(OK)
}
