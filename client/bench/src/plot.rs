//! `sgp bench --plot FILE.svg` (or `.png`): two panels. Above, the percentile
//! distribution (latency against percentile on HdrHistogram's log
//! "1/(1-p)" axis, so that p99, p99.9, p99.99 are evenly spaced); below,
//! latency over time (the largest and the mean per interval). Legends
//! beside the panels; the title says what was measured ([`title`]).

use std::path::Path;

use hdrhistogram::Histogram;
use plotters::coord::Shift;
use plotters::prelude::*;

use super::args::BenchConfig;
use super::harness::{pacing_words, Target};
use super::report::Outcome;
use super::series::Series;
use sgp_plot::{draw_legend, mesh_style, titled, width, write_figure, Figure, LegendEntry, PlotError, PALETTE};

/// One curve of the percentile panel: (1/(1-p), latency in us).
fn distribution(h: &Histogram<u64>) -> Vec<(f64, f64)> {
    let n = h.len().max(1) as f64;
    h.iter_quantiles(5)
        .map(|v| {
            let q = v.quantile_iterated_to();
            let x = if q < 1.0 { (1.0 / (1.0 - q)).min(n) } else { n };
            (x.max(1.0), h.highest_equivalent(v.value_iterated_to()).max(1) as f64 / 1000.0)
        })
        .collect()
}

/// The label of an x position: the percentile it stands for.
fn percentile_label(x: f64) -> String {
    let p = 100.0 * (1.0 - 1.0 / x);
    let s = format!("{p:.4}");
    format!("{}%", s.trim_end_matches('0').trim_end_matches('.'))
}

/// A latency axis label (us): no trailing zeros.
fn us_label(v: f64) -> String {
    let s = format!("{v:.3}");
    s.trim_end_matches('0').trim_end_matches('.').to_string()
}

/// Contiguous runs of non-empty intervals: (t in s, value in us).
fn over_time(s: &Series, pick: impl Fn(&super::series::Bucket) -> f64) -> Vec<Vec<(f64, f64)>> {
    let gap = 1.5 * s.interval_ns() as f64 * 1e-9;
    let mut out: Vec<Vec<(f64, f64)>> = Vec::new();
    let mut last = f64::NEG_INFINITY;
    for (t, b) in s.points() {
        if t - last > gap || out.is_empty() {
            out.push(Vec::new());
        }
        if let Some(seg) = out.last_mut() {
            seg.push((t, pick(b).max(1.0) / 1000.0));
        }
        last = t;
    }
    out
}

/// A named line: its colour, width (displayed pixels) and points (several
/// segments for gaps).
struct Curve {
    name: String,
    color: RGBColor,
    width: f64,
    segments: Vec<Vec<(f64, f64)>>,
    /// Shown in the legend (the per-client curves share one entry).
    legend: bool,
}

fn curve(name: String, color: RGBColor, width: f64, segments: Vec<Vec<(f64, f64)>>) -> Curve {
    Curve { name, color, width, segments, legend: true }
}

/// Okabe-Ito: the daemon warm (vermillion, orange), raw iceoryx2 cool
/// (blue, sky blue), the scraped daemon reddish purple (black), the
/// daemon's service time bluish green.
fn color(t: Target, k: usize) -> RGBColor {
    match (t, k) {
        (Target::Daemon, 0) => PALETTE[1],
        (Target::Daemon, _) => PALETTE[5],
        (Target::Scraped, 0) => PALETTE[3],
        (Target::Scraped, _) => PALETTE[4],
        (Target::Raw, 0) => PALETTE[0],
        (Target::Raw, _) => PALETTE[6],
    }
}

const SERVICE_COLOR: RGBColor = PALETTE[2];

/// Draws each curve's segments at scale `s`; returns the legend entries.
fn draw_curves<'a, DB: DrawingBackend + 'a, CT: CoordTranslate<From = (f64, f64)>>(
    chart: &mut ChartContext<'a, DB, CT>,
    curves: Vec<Curve>,
    s: u32,
) -> Result<Vec<LegendEntry>, DrawingAreaErrorKind<DB::ErrorType>> {
    let mut entries = Vec::new();
    for c in curves {
        let style = c.color.stroke_width(width(c.width, s));
        for seg in c.segments {
            chart.draw_series(LineSeries::new(seg, style))?;
        }
        if c.legend {
            entries.push(LegendEntry { name: c.name, color: c.color, width: c.width });
        }
    }
    Ok(entries)
}

/// The plot's title: what was measured (targets, clients, pacing, wait
/// mode, amount, case), without the service names (generated ones say
/// nothing to the reader).
pub fn title(cfg: &BenchConfig) -> String {
    let targets: Vec<&str> = cfg
        .targets
        .iter()
        .map(|t| match t {
            Target::Daemon if cfg.spawn_daemon => "sgpd (spawned)",
            Target::Daemon => "sgpd",
            Target::Scraped => "sgpd scraped",
            Target::Raw => "raw iceoryx2 (sgpd --echo)",
        })
        .collect();
    let (pacing, amount) = (pacing_words(&cfg.pacing, " per client"), cfg.amount.words());
    format!(
        "sgp bench: {}, {} client{}, {pacing}, wait {}, {amount} per client and target, case {}",
        targets.join(" vs "),
        cfg.clients,
        if cfg.clients > 1 { "s" } else { "" },
        cfg.wait,
        cfg.case.number()
    )
}

const LEGEND_WIDTH: u32 = 250;

fn draw<DB: DrawingBackend>(root: DrawingArea<DB, Shift>, title: &str, o: &Outcome, s: u32) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    root.fill(&WHITE).map_err(e)?;
    let root = titled(&root, title, 18, s).map_err(e)?;
    let (upper, lower) = root.split_vertically(root.dim_in_pixel().1 * 11 / 20);
    let (upper, upper_legend) = upper.split_horizontally(upper.dim_in_pixel().0 - LEGEND_WIDTH * s);
    let (lower, lower_legend) = lower.split_horizontally(lower.dim_in_pixel().0 - LEGEND_WIDTH * s);

    // Percentile distribution.
    let mut curves: Vec<Curve> = Vec::new();
    for (t, m) in &o.merged {
        let merged = if o.clients.len() > 1 { ", merged" } else { "" };
        curves.push(curve(format!("{} round trip{merged}", t.name()), color(*t, 0), 3.0, vec![distribution(&m.rtt)]));
        if *t == Target::Daemon {
            curves.push(curve("daemon service time".into(), SERVICE_COLOR, 2.0, vec![distribution(&m.service)]));
        }
        if o.clients.len() > 1 {
            let n = o.clients.iter().filter(|c| c.get(*t).is_some()).count();
            for (k, c) in o.clients.iter().filter_map(|c| c.get(*t)).enumerate() {
                let name = format!("{} round trip, each client ({n})", t.name());
                curves.push(Curve { legend: k == 0, ..curve(name, color(*t, 1), 1.0, vec![distribution(&c.rtt)]) });
            }
        }
    }
    let x_max = curves.iter().flat_map(|c| c.segments.iter().flatten()).map(|p| p.0).fold(100.0, f64::max) * 1.5;
    let (y_lo, y_hi) = latency_span(&curves);
    let mut chart = panel(&upper, "percentile distribution", s)
        .build_cartesian_2d((1.0..x_max).log_scale(), (y_lo..y_hi.max(y_lo * 2.0)).log_scale())
        .map_err(e)?;
    mesh_style(&mut chart.configure_mesh(), s, 13, 15)
        .x_desc("percentile (axis: 1/(1-p))")
        .y_desc("latency (us)")
        .x_label_formatter(&|x| percentile_label(*x))
        .y_label_formatter(&|y| us_label(*y))
        .draw()
        .map_err(e)?;
    let entries = draw_curves(&mut chart, curves, s).map_err(e)?;
    draw_legend(&upper_legend, 40, &entries, s).map_err(e)?;

    // Latency over time.
    let mut lines: Vec<Curve> = Vec::new();
    let shift = o.merged.iter().map(|(_, m)| m.series.shift).max().unwrap_or(0);
    for (t, m) in &o.merged {
        let mut s = m.series.clone();
        s.coarsen_to(shift);
        let s = &s;
        let name = format!("{} max per {:.1} ms", t.name(), s.interval_ns() as f64 / 1e6);
        lines.push(curve(name, color(*t, 0), 2.0, over_time(s, |b| b.max_ns as f64)));
        let mean = over_time(s, |b| b.sum_ns as f64 / b.count as f64);
        lines.push(curve(format!("{} mean", t.name()), color(*t, 1), 1.0, mean));
    }
    let t_max =
        lines.iter().flat_map(|l| l.segments.iter().flatten()).map(|p| p.0).fold(0.0, f64::max).max(1e-3) * 1.02;
    let (y_lo, y_hi) = latency_span(&lines);
    let mut chart = panel(&lower, "latency over time", s)
        .build_cartesian_2d(0.0..t_max, (y_lo..y_hi.max(y_lo * 2.0)).log_scale())
        .map_err(e)?;
    mesh_style(&mut chart.configure_mesh(), s, 13, 15)
        .x_desc("time since the start (s)")
        .y_desc("latency (us)")
        .y_label_formatter(&|y| us_label(*y))
        .draw()
        .map_err(e)?;
    let entries = draw_curves(&mut chart, lines, s).map_err(e)?;
    draw_legend(&lower_legend, 40, &entries, s).map_err(e)?;
    root.present().map_err(e)
}

/// A chart of the figure on `area` with its margins and `caption`, at scale `s`.
fn panel<'a, DB: DrawingBackend>(area: &'a DrawingArea<DB, Shift>, caption: &str, s: u32) -> ChartBuilder<'a, 'a, DB> {
    let mut builder = ChartBuilder::on(area);
    builder.margin(12 * s).x_label_area_size(40 * s).y_label_area_size(60 * s).caption(caption, ("sans-serif", 16 * s));
    builder
}

/// The latency axis (us, log scale) of `curves`: their smallest and largest
/// latency with a margin of 1.5x, or 0.1..10 when they have no point.
fn latency_span(curves: &[Curve]) -> (f64, f64) {
    let points = curves.iter().flat_map(|c| c.segments.iter().flatten());
    let (lo, hi) = points.fold((f64::INFINITY, 0.0f64), |(lo, hi), p| (lo.min(p.1), hi.max(p.1)));
    if lo.is_finite() {
        (lo / 1.5, hi * 1.5)
    } else {
        (0.1, 10.0)
    }
}

/// The figure of a bench run: its title and its outcome.
struct BenchFigure<'a> {
    title: &'a str,
    outcome: &'a Outcome,
}

impl Figure for BenchFigure<'_> {
    fn size(&self) -> (u32, u32) {
        (1100, 1000)
    }
    fn has_data(&self) -> bool {
        self.outcome.merged.iter().any(|(_, m)| !m.rtt.is_empty())
    }
    fn draw<DB: DrawingBackend>(&self, root: DrawingArea<DB, Shift>, s: u32) -> Result<(), String>
    where
        DB::ErrorType: 'static,
    {
        draw(root, self.title, self.outcome, s)
    }
}

/// Writes the plot, 1100 x 1000 pixels: SVG, or PNG when `path` ends in `.png`.
pub fn write_plot(path: &Path, title: &str, o: &Outcome) -> Result<(), PlotError> {
    write_figure(path, &BenchFigure { title, outcome: o })
}

#[cfg(test)]
mod tests {
    use super::*;
    use sgp_ipc::latency::{new_histogram, record};

    #[test]
    fn percentile_axis_labels() {
        assert_eq!(percentile_label(1.0), "0%");
        assert_eq!(percentile_label(2.0), "50%");
        assert_eq!(percentile_label(10.0), "90%");
        assert_eq!(percentile_label(1000.0), "99.9%");
        assert_eq!(percentile_label(100_000.0), "99.999%");
    }

    #[test]
    fn latency_labels() {
        assert_eq!(us_label(100000.0), "100000");
        assert_eq!(us_label(2.5), "2.5");
    }

    #[test]
    fn distribution_runs_to_the_maximum_at_n() {
        let mut h = new_histogram();
        for v in 1..=10_000u64 {
            record(&mut h, v * 100);
        }
        let d = distribution(&h);
        assert!(d.windows(2).all(|w| w[0].0 <= w[1].0 && w[0].1 <= w[1].1));
        let last = d.last().unwrap();
        assert_eq!(last.0, 10_000.0);
        assert!((last.1 - 1000.0).abs() < 1.0, "{last:?}");
    }
}
