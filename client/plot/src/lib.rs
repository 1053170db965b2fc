//! `sgp-plot`: the figures of the command line and of the profiler drawn
//! the same way. SVG needs nothing installed; PNG text uses the DejaVu Sans
//! font embedded in the binary (`assets/`, Bitstream Vera licence).
//!
//! Every plot (`sgp solve`, `fk`, `simulate`, `retime`, `cue`, `report`,
//! `workspace`, `bench`) shares the helpers here: the SVG is drawn at
//! [`SVG_SCALE`] times its displayed size and shown at that size through
//! its `viewBox` (plotters' SVG backend writes whole numbers: at 1x smooth
//! curves turn into stair steps of one pixel, at 10x the steps are a tenth
//! of a pixel); the series colours are the Okabe-Ito palette without its
//! yellow ([`PALETTE`]); legends are drawn beside the plot area
//! ([`draw_legend`]), where they hide no data; a [`Figure`] is written by
//! [`write_figure`], SVG or PNG by the file's extension.

use std::path::Path;
use std::sync::Once;

use plotters::chart::MeshStyle;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

static FONT: &[u8] = include_bytes!("../assets/DejaVuSans.ttf");
static REGISTER: Once = Once::new();

/// Makes the embedded font the `sans-serif` family of plotters.
pub fn register_font() {
    REGISTER.call_once(|| {
        // The font is compiled in; failing to parse it is a build defect
        // that shows as missing text, not as a crash.
        let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, FONT);
    });
}

/// Why a plot could not be written.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// The file name ends neither in `.svg` nor in `.png`.
    #[error("{0}: the plot file must end in .svg or .png")]
    Format(String),
    /// Nothing to draw (no sample or row solved, no request answered).
    #[error("nothing to plot")]
    Empty,
    /// The drawing backend failed (for instance the file could not be written).
    #[error("{path}: cannot draw the plot: {message}")]
    Draw {
        /// The plot file.
        path: String,
        /// The backend's reason.
        message: String,
    },
}

/// The SVG is drawn at this multiple of its displayed size (a `viewBox` of
/// that size, `width` and `height` of the displayed one): plotters rounds
/// coordinates to whole units, here a tenth of a displayed pixel.
pub const SVG_SCALE: u32 = 10;

/// Series colours: Okabe & Ito's colour-blind-safe palette without its
/// yellow (too faint on white), darkest first. Blue, vermillion, bluish
/// green, reddish purple, black, orange, sky blue.
pub const PALETTE: [RGBColor; 7] = hex_colors([0x0072B2, 0xD55E00, 0x009E73, 0xCC79A7, 0x000000, 0xE69F00, 0x56B4E9]);

/// Colours from their hex codes 0xRRGGBB (as palettes are published: web
/// colours without the `#`).
pub const fn hex_colors<const N: usize>(codes: [u32; N]) -> [RGBColor; N] {
    let mut colors = [RGBColor(0, 0, 0); N];
    let mut i = 0;
    while i < N {
        let c = codes[i];
        colors[i] = RGBColor((c >> 16) as u8, (c >> 8) as u8, c as u8);
        i += 1;
    }
    colors
}

/// One legend row: a line of the series' colour and width, and its name.
#[derive(Debug, Clone)]
pub struct LegendEntry {
    /// The text.
    pub name: String,
    /// The line's colour.
    pub color: RGBColor,
    /// The line's width in displayed pixels.
    pub width: f64,
}

/// A line width of `px` displayed pixels at scale `s`, at least one unit.
pub fn width(px: f64, s: u32) -> u32 {
    ((px * s as f64).round() as u32).max(1)
}

/// Draws `entries` as a column at the top left of `area` (beside a chart,
/// never over it); `s` is the drawing scale (1, or [`SVG_SCALE`]).
pub fn draw_legend<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    top: u32,
    entries: &[LegendEntry],
    s: u32,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    let (x0, row) = (6 * s as i32, 20 * s as i32);
    let font = ("sans-serif", 13 * s).into_font().color(&BLACK).pos(Pos::new(HPos::Left, VPos::Center));
    for (k, e) in entries.iter().enumerate() {
        let y = (top * s) as i32 + row / 2 + k as i32 * row;
        area.draw(&PathElement::new(vec![(x0, y), (x0 + 24 * s as i32, y)], e.color.stroke_width(width(e.width, s))))?;
        area.draw(&Text::new(e.name.clone(), (x0 + 30 * s as i32, y), font.clone()))?;
    }
    Ok(())
}

/// The mesh of a chart at scale `s`: grid, axes and ticks as wide (in
/// displayed pixels) as plotters draws them at 1x, fonts of these sizes.
pub fn mesh_style<'m, 'a, 'b, X: Ranged, Y: Ranged, DB: DrawingBackend>(
    mesh: &'m mut MeshStyle<'a, 'b, X, Y, DB>,
    s: u32,
    label: u32,
    desc: u32,
) -> &'m mut MeshStyle<'a, 'b, X, Y, DB> {
    mesh.bold_line_style(BLACK.mix(0.2).stroke_width(s))
        .light_line_style(BLACK.mix(0.1).stroke_width(s))
        .axis_style(BLACK.stroke_width(s))
        .set_all_tick_mark_size(5 * s)
        .label_style(("sans-serif", label * s))
        .axis_desc_style(("sans-serif", desc * s))
}

/// [`mesh_style`] of a chart with linear f64 axes, whose tick labels are
/// [`tick_label`]'s.
pub fn mesh_style_f64<'m, 'a, 'b, X, Y, DB>(
    mesh: &'m mut MeshStyle<'a, 'b, X, Y, DB>,
    s: u32,
    label: u32,
    desc: u32,
) -> &'m mut MeshStyle<'a, 'b, X, Y, DB>
where
    X: Ranged<ValueType = f64>,
    Y: Ranged<ValueType = f64>,
    DB: DrawingBackend,
{
    mesh_style(mesh, s, label, desc).x_label_formatter(&tick_label).y_label_formatter(&tick_label)
}

/// A tick label: plotters' own for a linear f64 axis, except that a tick
/// that rounds to zero reads `0.0`, never `-0.0` (a key point such as
/// -1e-17, from summing the steps of the axis).
pub fn tick_label(v: &f64) -> String {
    let text = <plotters::coord::types::RangedCoordf64 as plotters::coord::ranged1d::ValueFormatter<f64>>::format(v);
    match text.strip_prefix('-') {
        Some(rest) if rest.parse::<f64>() == Ok(0.0) => rest.to_string(),
        _ => text,
    }
}

/// A number for a title or a label: at most 6 significant digits, no
/// trailing zeros, never `-0` (`0.20400000000000001` reads `0.204`,
/// `1e-7` reads `1e-7`); `-` when not finite. Full precision belongs in
/// the CSV files, not here.
pub fn short(v: f64) -> String {
    if !v.is_finite() {
        return "-".into();
    }
    if v == 0.0 {
        return "0".into();
    }
    let magnitude = v.abs().log10().floor() as i32;
    if !(-4..6).contains(&magnitude) {
        let text = format!("{v:.5e}");
        let (mantissa, exponent) = text.split_once('e').unwrap_or((&text, "0"));
        let mantissa = mantissa.trim_end_matches('0').trim_end_matches('.');
        return format!("{mantissa}e{exponent}");
    }
    let decimals = (5 - magnitude).max(0) as usize;
    let text = format!("{v:.decimals$}");
    let text = if text.contains('.') { text.trim_end_matches('0').trim_end_matches('.') } else { &text };
    if text == "-0" {
        "0".into()
    } else {
        text.to_string()
    }
}

/// `root.titled(..)` at scale `s`: plotters pads the title by 5 drawing
/// units, here 5 displayed pixels.
pub fn titled<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
    font: u32,
    s: u32,
) -> Result<DrawingArea<DB, Shift>, DrawingAreaErrorKind<DB::ErrorType>> {
    let pad = 5 * (s as i32 - 1);
    Ok(root.margin(pad, 0, 0, 0).titled(title, ("sans-serif", font * s))?.margin(pad, 0, 0, 0))
}

/// Writes an SVG of `size` displayed pixels, drawn by `draw` at
/// [`SVG_SCALE`] times that size (which `draw` receives as its scale).
pub fn write_svg(
    path: &Path,
    size: (u32, u32),
    draw: impl FnOnce(DrawingArea<SVGBackend<'_>, Shift>, u32) -> Result<(), String>,
) -> Result<(), String> {
    let svg = svg_string(size, draw)?;
    std::fs::write(path, svg).map_err(|e| e.to_string())
}

/// The SVG text of [`write_svg`] (for pages that inline their figures).
pub fn svg_string(
    size: (u32, u32),
    draw: impl FnOnce(DrawingArea<SVGBackend<'_>, Shift>, u32) -> Result<(), String>,
) -> Result<String, String> {
    let (w, h) = (size.0 * SVG_SCALE, size.1 * SVG_SCALE);
    let mut buf = String::new();
    draw(SVGBackend::with_string(&mut buf, (w, h)).into_drawing_area(), SVG_SCALE)?;
    // plotters writes `<svg width="W" height="H" viewBox="0 0 W H" ...>`:
    // keep the viewBox, display at the intended size.
    let drawn = format!("<svg width=\"{w}\" height=\"{h}\" ");
    if !buf.starts_with(&drawn) {
        return Err(format!("unexpected SVG header from plotters: {:?}", buf.lines().next()));
    }
    Ok(format!("<svg width=\"{}\" height=\"{}\" {}", size.0, size.1, &buf[drawn.len()..]))
}

/// The SVG text of `figure` (see [`write_figure`]).
pub fn figure_svg(figure: &impl Figure) -> Result<String, PlotError> {
    register_font();
    if !figure.has_data() {
        return Err(PlotError::Empty);
    }
    svg_string(figure.size(), |root, s| figure.draw(root, s))
        .map_err(|message| PlotError::Draw { path: "(inline SVG)".into(), message })
}

/// The time axis of a plot: the finite times' range (s), one second wide
/// when it is a single instant.
pub fn time_span(times: impl Iterator<Item = f64>) -> (f64, f64) {
    let (t0, t1) =
        times.filter(|t| t.is_finite()).fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), t| (a.min(t), b.max(t)));
    (t0, if t1 > t0 { t1 } else { t0 + 1.0 })
}

/// A picture of sgp's: drawn on any plotters backend at scale `s` (1 for
/// PNG; [`SVG_SCALE`] for the sub-pixel SVG), written by [`write_figure`].
pub trait Figure {
    /// Its size in displayed pixels (width, height).
    fn size(&self) -> (u32, u32);
    /// Whether it has anything to draw.
    fn has_data(&self) -> bool;
    /// Draws it.
    fn draw<DB: DrawingBackend>(&self, root: DrawingArea<DB, Shift>, s: u32) -> Result<(), String>
    where
        DB::ErrorType: 'static;
}

/// Writes `figure` to `path`: SVG or PNG by the file's extension. The one
/// writer of every plot (`sgp solve`, `sgp fk`, `sgp bench`).
pub fn write_figure(path: &Path, figure: &impl Figure) -> Result<(), PlotError> {
    register_font();
    let name = path.display().to_string();
    if !figure.has_data() {
        return Err(PlotError::Empty);
    }
    let ext = path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase);
    let size = figure.size();
    let result = match ext.as_deref() {
        Some("svg") => write_svg(path, size, |root, s| figure.draw(root, s)),
        Some("png") => figure.draw(BitMapBackend::new(path, size).into_drawing_area(), 1),
        _ => return Err(PlotError::Format(name)),
    };
    result.map_err(|message| PlotError::Draw { path: name, message })
}
/// The layout of a [`line_panel`], in displayed pixels and font sizes.
#[derive(Debug, Clone, Copy)]
pub struct PanelStyle {
    /// Margin around the chart.
    pub margin: u32,
    /// Height of the x labels' area.
    pub x_labels: u32,
    /// Width of the y labels' area.
    pub y_labels: u32,
    /// Font size of the tick labels.
    pub label_font: u32,
    /// Font size of the axis descriptions.
    pub desc_font: u32,
    /// Width of the legend column beside the chart.
    pub legend_width: u32,
    /// Top of the legend's first row.
    pub legend_top: u32,
}

/// The panel of most plots: two or three panels on a page of 1100 pixels.
pub const PANEL: PanelStyle = PanelStyle {
    margin: 12,
    x_labels: 42,
    y_labels: 64,
    label_font: 14,
    desc_font: 16,
    legend_width: 120,
    legend_top: 12,
};

/// A tighter panel, for pages of three or four panels.
pub const DENSE_PANEL: PanelStyle = PanelStyle {
    margin: 10,
    x_labels: 36,
    y_labels: 64,
    label_font: 13,
    desc_font: 14,
    legend_width: 120,
    legend_top: 10,
};

/// One line of a [`line_panel`]: its pieces (broken where it has no
/// value), its colour and width, its legend row.
#[derive(Debug, Clone)]
pub struct Line {
    /// The legend text; `None`: no legend row (a line like the one before).
    pub name: Option<String>,
    /// The colour.
    pub color: RGBColor,
    /// The width in displayed pixels.
    pub width: f64,
    /// Dashed (a limit) or solid.
    pub dashed: bool,
    /// The pieces, each a polyline of (x, y).
    pub segments: Vec<Vec<(f64, f64)>>,
}

impl Line {
    /// A solid line of one piece.
    pub fn solid(name: impl Into<String>, color: RGBColor, width: f64, points: Vec<(f64, f64)>) -> Self {
        Self { name: Some(name.into()), color, width, dashed: false, segments: vec![points] }
    }
    /// Horizontal lines at each of `ys` from `x.0` to `x.1`, one legend row.
    pub fn levels(name: impl Into<String>, color: RGBColor, dashed: bool, x: (f64, f64), ys: &[f64]) -> Self {
        let segments = ys.iter().map(|&y| vec![(x.0, y), (x.1, y)]).collect();
        Self { name: Some(name.into()), color, width: 1.5, dashed, segments }
    }
}

/// The contiguous runs of points that have a value (x, y): a point
/// without one breaks the line.
pub fn segments(points: impl Iterator<Item = (f64, Option<f64>)>) -> Vec<Vec<(f64, f64)>> {
    let mut out: Vec<Vec<(f64, f64)>> = vec![Vec::new()];
    for (x, y) in points {
        match y {
            Some(y) => out.last_mut().unwrap_or(&mut Vec::new()).push((x, y)),
            None if out.last().is_some_and(|s| !s.is_empty()) => out.push(Vec::new()),
            None => {}
        }
    }
    out.retain(|s| !s.is_empty());
    out
}

/// The range of the finite `values`, padded by 5 % of its width and at
/// least `min_pad` on each side; `None` when there is no finite value.
pub fn padded_range(values: impl Iterator<Item = f64>, min_pad: f64) -> Option<(f64, f64)> {
    let (lo, hi) =
        values.filter(|v| v.is_finite()).fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(v), b.max(v)));
    let pad = ((hi - lo) * 0.05).max(min_pad);
    (lo <= hi).then_some((lo - pad, hi + pad))
}

/// Fills the page white and draws its title (`font` pixels) at scale `s`;
/// returns the area below the title.
pub fn page<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
    font: u32,
    s: u32,
) -> Result<DrawingArea<DB, Shift>, String>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    titled(root, title, font, s).map_err(|e| e.to_string())
}

/// [`page`], and the area below the title split into an upper and a
/// lower half.
pub fn page_halves<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
    font: u32,
    s: u32,
) -> Result<[DrawingArea<DB, Shift>; 2], String>
where
    DB::ErrorType: 'static,
{
    let below = page(root, title, font, s)?;
    let (upper, lower) = below.split_vertically(below.dim_in_pixel().1 / 2);
    Ok([upper, lower])
}

/// A chart of `lines` over linear axes `x` and `y` in `area`, with its
/// axis descriptions `desc` (x, y) and, in a column at its right, the
/// legend: the one way every time-series panel of sgp is drawn.
pub fn line_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    (x, y): ((f64, f64), (f64, f64)),
    desc: [&str; 2],
    lines: &[Line],
    style: &PanelStyle,
    s: u32,
) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    let (area, legend) = area.split_horizontally(area.dim_in_pixel().0 - style.legend_width * s);
    let mut chart = ChartBuilder::on(&area)
        .margin(style.margin * s)
        .x_label_area_size(style.x_labels * s)
        .y_label_area_size(style.y_labels * s)
        .build_cartesian_2d(x.0..x.1, y.0..y.1)
        .map_err(e)?;
    mesh_style_f64(&mut chart.configure_mesh(), s, style.label_font, style.desc_font)
        .x_desc(desc[0])
        .y_desc(desc[1])
        .draw()
        .map_err(e)?;
    let mut entries = Vec::new();
    for line in lines {
        let stroke = line.color.stroke_width(width(line.width, s));
        for seg in &line.segments {
            if line.dashed {
                chart.draw_series(DashedLineSeries::new(seg.clone(), 8 * s, 5 * s, stroke)).map_err(e)?;
            } else {
                chart.draw_series(LineSeries::new(seg.clone(), stroke)).map_err(e)?;
            }
        }
        if let Some(name) = &line.name {
            entries.push(LegendEntry { name: name.clone(), color: line.color, width: line.width });
        }
    }
    draw_legend(&legend, style.legend_top, &entries, s).map_err(e)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hex_codes_are_red_green_blue() {
        assert_eq!(hex_colors([0x0072B2, 0xFDE725]), [RGBColor(0x00, 0x72, 0xB2), RGBColor(0xFD, 0xE7, 0x25)]);
        assert_eq!(PALETTE[1], RGBColor(0xD5, 0x5E, 0x00));
    }

    #[test]
    fn short_numbers_for_titles() {
        for (v, want) in [
            (0.20400000000000001, "0.204"),
            (0.2 + 0.004, "0.204"),
            (1.0, "1"),
            (-1.5, "-1.5"),
            (1e-7, "1e-7"),
            (-0.0, "0"),
            (-1e-12 * 0.0, "0"),
            (123456.7, "123457"),
            (1234567.0, "1.23457e6"),
            (12345.67, "12345.7"),
            (0.1 + 0.2, "0.3"),
            (-0.000012345678, "-1.23457e-5"),
            (0.00012345678, "0.000123457"),
            (f64::NAN, "-"),
        ] {
            assert_eq!(short(v), want, "{v:?}");
        }
    }

    #[test]
    fn points_without_a_value_break_the_line() {
        let points = [(0.0, None), (1.0, Some(10.0)), (2.0, Some(20.0)), (3.0, None), (4.0, None), (5.0, Some(50.0))];
        assert_eq!(segments(points.into_iter()), vec![vec![(1.0, 10.0), (2.0, 20.0)], vec![(5.0, 50.0)]]);
        assert!(segments([(0.0, None)].into_iter()).is_empty());
    }

    #[test]
    fn ranges_are_padded_and_skip_what_is_not_finite() {
        assert_eq!(padded_range([1.0, f64::NAN, 3.0, f64::INFINITY].into_iter(), 1e-9), Some((0.9, 3.1)));
        // A single value: the minimum pad on each side.
        assert_eq!(padded_range([2.0].into_iter(), 0.5), Some((1.5, 2.5)));
        assert_eq!(padded_range([f64::NAN].into_iter(), 1e-9), None);
        assert_eq!(padded_range(std::iter::empty(), 1e-9), None);
    }

    #[test]
    fn tick_labels_never_read_minus_zero() {
        assert_eq!(tick_label(&-1e-17), "0.0");
        assert_eq!(tick_label(&-0.0), "0.0");
        assert_eq!(tick_label(&-0.5), "-0.5");
        assert_eq!(tick_label(&0.25), "0.25");
    }
}
