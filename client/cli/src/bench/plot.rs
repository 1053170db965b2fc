//! `sgp bench --plot FILE.svg` (or `.png`): two panels. Above, the percentile
//! distribution (latency against percentile on HdrHistogram's log
//! "1/(1-p)" axis, so that p99, p99.9, p99.99 are evenly spaced); below,
//! latency over time (the largest and the mean per interval).

use std::path::Path;

use hdrhistogram::Histogram;
use plotters::coord::Shift;
use plotters::prelude::*;

use super::harness::Target;
use super::report::Outcome;
use super::series::Series;
use crate::plot::register_font;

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

/// A named line: its colour, width and points (several segments for gaps).
struct Curve {
    name: String,
    color: RGBColor,
    width: u32,
    segments: Vec<Vec<(f64, f64)>>,
}

fn curve(name: String, color: RGBColor, width: u32, segments: Vec<Vec<(f64, f64)>>) -> Curve {
    Curve { name, color, width, segments }
}

fn color(t: Target, k: usize) -> RGBColor {
    match (t, k) {
        (Target::Daemon, 0) => RGBColor(200, 30, 30),
        (Target::Daemon, _) => RGBColor(240, 140, 120),
        (Target::Raw, 0) => RGBColor(30, 70, 200),
        (Target::Raw, _) => RGBColor(120, 160, 240),
    }
}

/// Draws each curve's segments, the first with the legend entry.
fn draw_curves<'a, DB: DrawingBackend + 'a, CT: CoordTranslate<From = (f64, f64)>>(
    chart: &mut ChartContext<'a, DB, CT>,
    curves: Vec<Curve>,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    for c in curves {
        let style = c.color.stroke_width(c.width);
        for (k, seg) in c.segments.into_iter().enumerate() {
            let series = chart.draw_series(LineSeries::new(seg, style))?;
            if k == 0 {
                series.label(c.name.clone()).legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], style));
            }
        }
    }
    Ok(())
}

fn draw<DB: DrawingBackend>(root: DrawingArea<DB, Shift>, title: &str, o: &Outcome) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    root.fill(&WHITE).map_err(e)?;
    let root = root.titled(title, ("sans-serif", 20)).map_err(e)?;
    let (upper, lower) = root.split_vertically(root.dim_in_pixel().1 * 11 / 20);

    // Percentile distribution.
    let mut curves: Vec<Curve> = Vec::new();
    for (t, m) in &o.merged {
        let merged = if o.clients.len() > 1 { ", merged" } else { "" };
        curves.push(curve(format!("{} round trip{merged}", t.name()), color(*t, 0), 3, vec![distribution(&m.rtt)]));
        if *t == Target::Daemon {
            curves.push(curve("daemon service time".into(), RGBColor(40, 150, 60), 2, vec![distribution(&m.service)]));
        }
        if o.clients.len() > 1 {
            for c in &o.clients {
                if let Some(r) = c.get(*t) {
                    let name = format!("{} client {}", t.name(), c.client);
                    curves.push(curve(name, color(*t, 1), 1, vec![distribution(&r.rtt)]));
                }
            }
        }
    }
    let pts = || curves.iter().flat_map(|c| c.segments.iter().flatten());
    let x_max = pts().map(|p| p.0).fold(100.0, f64::max) * 1.5;
    let (y_lo, y_hi) = pts().fold((f64::INFINITY, 0.0f64), |(lo, hi), p| (lo.min(p.1), hi.max(p.1)));
    let (y_lo, y_hi) = if y_lo.is_finite() { (y_lo / 1.5, y_hi * 1.5) } else { (0.1, 10.0) };
    let mut chart = ChartBuilder::on(&upper)
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .caption("percentile distribution", ("sans-serif", 16))
        .build_cartesian_2d((1.0..x_max).log_scale(), (y_lo..y_hi.max(y_lo * 2.0)).log_scale())
        .map_err(e)?;
    chart
        .configure_mesh()
        .x_desc("percentile (axis: 1/(1-p))")
        .y_desc("latency (us)")
        .x_label_formatter(&|x| percentile_label(*x))
        .y_label_formatter(&|y| us_label(*y))
        .label_style(("sans-serif", 13))
        .axis_desc_style(("sans-serif", 15))
        .draw()
        .map_err(e)?;
    draw_curves(&mut chart, curves).map_err(e)?;
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperLeft)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 13))
        .draw()
        .map_err(e)?;

    // Latency over time.
    let mut lines: Vec<Curve> = Vec::new();
    let shift = o.merged.iter().map(|(_, m)| m.series.shift).max().unwrap_or(0);
    for (t, m) in &o.merged {
        let mut s = m.series.clone();
        s.coarsen_to(shift);
        let s = &s;
        let name = format!("{} max per {:.1} ms", t.name(), s.interval_ns() as f64 / 1e6);
        lines.push(curve(name, color(*t, 0), 2, over_time(s, |b| b.max_ns as f64)));
        let mean = over_time(s, |b| b.sum_ns as f64 / b.count as f64);
        lines.push(curve(format!("{} mean", t.name()), color(*t, 1), 1, mean));
    }
    let pts = || lines.iter().flat_map(|l| l.segments.iter().flatten());
    let t_max = pts().map(|p| p.0).fold(0.0, f64::max).max(1e-3) * 1.02;
    let (y_lo, y_hi) = pts().fold((f64::INFINITY, 0.0f64), |(lo, hi), p| (lo.min(p.1), hi.max(p.1)));
    let (y_lo, y_hi) = if y_lo.is_finite() { (y_lo / 1.5, y_hi * 1.5) } else { (0.1, 10.0) };
    let mut chart = ChartBuilder::on(&lower)
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .caption("latency over time", ("sans-serif", 16))
        .build_cartesian_2d(0.0..t_max, (y_lo..y_hi.max(y_lo * 2.0)).log_scale())
        .map_err(e)?;
    chart
        .configure_mesh()
        .x_desc("time since the start (s)")
        .y_desc("latency (us)")
        .y_label_formatter(&|y| us_label(*y))
        .label_style(("sans-serif", 13))
        .axis_desc_style(("sans-serif", 15))
        .draw()
        .map_err(e)?;
    draw_curves(&mut chart, lines).map_err(e)?;
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 13))
        .draw()
        .map_err(e)?;
    root.present().map_err(e)
}

/// Writes the plot, 1100 x 1000 pixels: SVG, or PNG when `path` ends in `.png`.
pub fn write_plot(path: &Path, title: &str, o: &Outcome) -> Result<(), String> {
    register_font();
    if o.merged.iter().all(|(_, m)| m.rtt.is_empty()) {
        return Err(format!("{}: nothing to plot (no request was answered)", path.display()));
    }
    let size = (1100, 1000);
    let png = path.extension().and_then(|e| e.to_str()).is_some_and(|e| e.eq_ignore_ascii_case("png"));
    let result = if png {
        draw(BitMapBackend::new(path, size).into_drawing_area(), title, o)
    } else {
        draw(SVGBackend::new(path, size).into_drawing_area(), title, o)
    };
    result.map_err(|m| format!("{}: cannot draw the plot: {m}", path.display()))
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
