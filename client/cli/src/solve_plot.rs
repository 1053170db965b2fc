//! `--plot` of `sgp solve`: the six actuator forces against time (the
//! paper's Table 1 figures) and, below, the magnitudes |lambda_i| of the
//! constraint forces lambda_i = [X_Bi, Y_Bi, Z_Bi], the force of limb i on
//! the platform at B_i (the README's lambda). Drawn with the helpers of
//! [`sgp_plot`], shared with every other plot.

use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;
use sgp_core::{Solution, LIMBS};
use sgp_plot::{
    line_panel, padded_range, page_halves, segments, time_span, write_figure, Figure, Line, PlotError, PALETTE, PANEL,
};

/// One solved sample's curves: tau_i (N) and |lambda_i| (N).
pub type Curves = ([f64; LIMBS], [f64; LIMBS]);

/// The series of a run: per sample its time and, when solved, tau and |lambda_i|.
#[derive(Debug, Clone, Default)]
pub struct PlotData {
    /// Title above the plot.
    pub title: String,
    /// Per sample: t (s), and tau (N) and |lambda_i| (N) when it was solved.
    pub points: Vec<(f64, Option<Curves>)>,
}

impl PlotData {
    /// Adds one sample.
    pub fn add(&mut self, t: f64, sol: Option<&Solution>) {
        self.points.push((t, sol.map(|s| (s.tau, std::array::from_fn(|i| s.force(i).norm())))));
    }
}

fn draw<DB: DrawingBackend>(root: DrawingArea<DB, Shift>, data: &PlotData, s: u32) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    let (t0, t1) = time_span(data.points.iter().map(|(t, _)| *t));
    let areas = page_halves(&root, &data.title, 22, s)?;
    let panels = [("input force tau_i (N)", 0), ("|lambda_i| = |F_i on the platform| (N)", 1)];
    for (area, (ylabel, which)) in areas.iter().zip(panels) {
        let pick = move |v: &Curves, i: usize| if which == 0 { v.0[i] } else { v.1[i] };
        let values =
            data.points.iter().filter_map(|(_, v)| v.as_ref()).flat_map(|v| (0..LIMBS).map(move |i| pick(v, i)));
        let y = padded_range(values, 1e-9).unwrap_or((0.0, 1.0));
        let lines: Vec<Line> = (0..LIMBS)
            .map(|i| Line {
                name: Some(if which == 0 { format!("tau{}", i + 1) } else { format!("|lambda{}|", i + 1) }),
                color: PALETTE[i],
                // Limbs often pair up (symmetric motions): each line is
                // narrower than the one before, so coincident curves show as
                // nested bands instead of the last one hiding the others.
                width: 4.0 - 0.5 * i as f64,
                dashed: false,
                segments: segments(data.points.iter().map(|(t, v)| (*t, v.as_ref().map(|v| pick(v, i))))),
            })
            .collect();
        line_panel(area, ((t0, t1), y), ["time t (s)", ylabel], &lines, &PANEL, s)?;
    }
    root.present().map_err(|e| e.to_string())
}

impl Figure for PlotData {
    fn size(&self) -> (u32, u32) {
        (1100, 900)
    }
    fn has_data(&self) -> bool {
        self.points.iter().any(|(_, v)| v.is_some())
    }
    fn draw<DB: DrawingBackend>(&self, root: DrawingArea<DB, Shift>, s: u32) -> Result<(), String>
    where
        DB::ErrorType: 'static,
    {
        draw(root, self, s)
    }
}

/// Writes the plot of `sgp solve` to `path` (`.svg` or `.png`, 1100 x 900 pixels).
pub fn write_plot(path: &Path, data: &PlotData) -> Result<(), PlotError> {
    write_figure(path, data)
}
