//! The plot of one run of `sgp report`: per limb against time, the
//! actuator force tau_i (N), the speed d_i' (m/s) and the mechanical power
//! tau_i d_i' (W), three panels, with the platform's force and speed limits
//! drawn in as dashed lines. Drawn by the shared helpers of [`sgp_plot`].

use plotters::coord::Shift;
use plotters::prelude::*;
use sgp_core::LIMBS;

use crate::report::{RunFigures, SampleCurves};
use sgp_plot::{line_panel, padded_range, page, segments, time_span, Figure, Line, DENSE_PANEL, PALETTE};

/// The colour of the limit lines.
const LIMIT: RGBColor = RGBColor(0xB0, 0x00, 0x20);

/// The figure: one run and the limits to draw.
#[derive(Debug, Clone, Copy)]
pub struct ReportPlot<'a> {
    /// The run.
    pub run: &'a RunFigures,
    /// The force limit [min, max] (N), if any.
    pub force: Option<[f64; 2]>,
    /// The speed limit (m/s), if any: drawn at +- it.
    pub speed: Option<f64>,
}

impl ReportPlot<'_> {
    fn draw_panels<DB: DrawingBackend>(&self, root: DrawingArea<DB, Shift>, s: u32) -> Result<(), String>
    where
        DB::ErrorType: 'static,
    {
        let (t0, t1) = time_span(self.run.curves.iter().map(|(t, _)| *t));
        let root = page(&root, &self.run.title, 20, s)?;
        let panels = root.split_evenly((3, 1));
        let limits: [Vec<f64>; 3] = [
            self.force.map(|f| f.to_vec()).unwrap_or_default(),
            self.speed.map(|v| vec![-v, v]).unwrap_or_default(),
            Vec::new(),
        ];
        let labels = ["force tau_i (N)", "speed d_i' (m/s)", "power tau_i d_i' (W)"];
        for (k, area) in panels.iter().enumerate() {
            let pick = move |c: &SampleCurves, i: usize| [c.0[i], c.1[i], c.2[i]][k];
            let solved = self.run.curves.iter().filter_map(|(_, c)| c.as_ref());
            let values = solved.flat_map(|c| (0..LIMBS).map(move |i| pick(c, i))).chain(limits[k].iter().copied());
            let y = padded_range(values, 1e-9).unwrap_or((0.0, 1.0));
            let mut lines: Vec<Line> = (0..LIMBS)
                .map(|i| Line {
                    name: Some(format!("limb {}", i + 1)),
                    color: PALETTE[i],
                    width: 3.0 - 0.35 * i as f64,
                    dashed: false,
                    segments: segments(self.run.curves.iter().map(|(t, c)| (*t, c.as_ref().map(|c| pick(c, i))))),
                })
                .collect();
            if !limits[k].is_empty() {
                lines.push(Line::levels("limit", LIMIT, true, (t0, t1), &limits[k]));
            }
            line_panel(area, ((t0, t1), y), ["time t (s)", labels[k]], &lines, &DENSE_PANEL, s)?;
        }
        root.present().map_err(|e| e.to_string())
    }
}

impl Figure for ReportPlot<'_> {
    fn size(&self) -> (u32, u32) {
        (1000, 760)
    }
    fn has_data(&self) -> bool {
        self.run.solved > 0
    }
    fn draw<DB: DrawingBackend>(&self, root: DrawingArea<DB, Shift>, s: u32) -> Result<(), String>
    where
        DB::ErrorType: 'static,
    {
        self.draw_panels(root, s)
    }
}
