//! `--plot`: the six actuator forces against time (the paper's Table 1
//! figures) and, below, the constraint force magnitudes |F_i|. SVG needs
//! nothing installed; PNG text uses the DejaVu Sans font embedded in the
//! binary (`assets/`, Bitstream Vera licence).

use std::path::Path;
use std::sync::Once;

use plotters::coord::Shift;
use plotters::prelude::*;
use sgp_core::{Solution, LIMBS};

static FONT: &[u8] = include_bytes!("assets/DejaVuSans.ttf");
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
    /// Nothing to draw.
    #[error("no solved sample to plot")]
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

/// One solved sample's curves: tau_i (N) and |F_i| (N).
pub type Curves = ([f64; LIMBS], [f64; LIMBS]);

/// The series of a run: per sample its time and, when solved, tau and |F_i|.
#[derive(Debug, Clone, Default)]
pub struct PlotData {
    /// Title above the plot.
    pub title: String,
    /// Per sample: t (s), and tau (N) and |F_i| (N) when it was solved.
    pub points: Vec<(f64, Option<Curves>)>,
}

impl PlotData {
    /// Adds one sample.
    pub fn add(&mut self, t: f64, sol: Option<&Solution>) {
        self.points.push((t, sol.map(|s| (s.tau, std::array::from_fn(|i| s.force(i).norm())))));
    }
}

/// Contiguous runs of solved samples: failed samples break the lines.
fn segments(data: &PlotData, pick: impl Fn(&Curves) -> f64) -> Vec<Vec<(f64, f64)>> {
    let mut out: Vec<Vec<(f64, f64)>> = vec![Vec::new()];
    for (t, v) in &data.points {
        match v {
            Some(v) => out.last_mut().unwrap_or(&mut Vec::new()).push((*t, pick(v))),
            None if out.last().is_some_and(|s| !s.is_empty()) => out.push(Vec::new()),
            None => {}
        }
    }
    out.retain(|s| !s.is_empty());
    out
}

fn range(data: &PlotData, pick: impl Fn(&Curves) -> [f64; LIMBS]) -> (f64, f64) {
    let (lo, hi) = data
        .points
        .iter()
        .filter_map(|(_, v)| v.as_ref())
        .flat_map(pick)
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), x| (lo.min(x), hi.max(x)));
    let pad = ((hi - lo) * 0.05).max(1e-9);
    (lo - pad, hi + pad)
}

fn draw<DB: DrawingBackend>(root: DrawingArea<DB, Shift>, data: &PlotData) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    root.fill(&WHITE).map_err(e)?;
    let (t0, t1) = data.points.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), (t, _)| (a.min(*t), b.max(*t)));
    let t1 = if t1 > t0 { t1 } else { t0 + 1.0 };
    let root = root.titled(&data.title, ("sans-serif", 22)).map_err(e)?;
    let (upper, lower) = root.split_vertically(root.dim_in_pixel().1 / 2);
    let panels: [(&DrawingArea<DB, Shift>, &str, usize); 2] =
        [(&upper, "input force tau_i (N)", 0), (&lower, "constraint force |F_i| (N)", 1)];
    for (area, ylabel, which) in panels {
        let pick = move |v: &Curves| if which == 0 { v.0 } else { v.1 };
        let (y0, y1) = range(data, pick);
        let mut chart = ChartBuilder::on(area)
            .margin(12)
            .x_label_area_size(42)
            .y_label_area_size(64)
            .build_cartesian_2d(t0..t1, y0..y1)
            .map_err(e)?;
        chart
            .configure_mesh()
            .x_desc("time t (s)")
            .y_desc(ylabel)
            .label_style(("sans-serif", 14))
            .axis_desc_style(("sans-serif", 16))
            .draw()
            .map_err(e)?;
        for i in 0..LIMBS {
            let color = Palette99::pick(i).to_rgba();
            let name = if which == 0 { format!("tau{}", i + 1) } else { format!("|F{}|", i + 1) };
            for (k, seg) in segments(data, move |v| pick(v)[i]).into_iter().enumerate() {
                let series = chart.draw_series(LineSeries::new(seg, color.stroke_width(2))).map_err(e)?;
                if k == 0 {
                    series
                        .label(name.clone())
                        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2)));
                }
            }
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font(("sans-serif", 13))
            .draw()
            .map_err(e)?;
    }
    root.present().map_err(e)
}

/// Writes the plot to `path` (`.svg` or `.png`, 1100 x 900 pixels).
pub fn write_plot(path: &Path, data: &PlotData) -> Result<(), PlotError> {
    register_font();
    let name = path.display().to_string();
    if !data.points.iter().any(|(_, v)| v.is_some()) {
        return Err(PlotError::Empty);
    }
    let ext = path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase);
    let size = (1100, 900);
    let result = match ext.as_deref() {
        Some("svg") => draw(SVGBackend::new(path, size).into_drawing_area(), data),
        Some("png") => draw(BitMapBackend::new(path, size).into_drawing_area(), data),
        _ => return Err(PlotError::Format(name)),
    };
    result.map_err(|message| PlotError::Draw { path: name, message })
}
