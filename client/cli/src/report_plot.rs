//! The plot of one run of `sgp report`: per limb against time, the
//! actuator force tau_i (N), the speed d_i' (m/s) and the mechanical power
//! tau_i d_i' (W), three panels, with the platform's force and speed limits
//! drawn in as dashed lines. Drawn by the shared helpers of [`crate::plot`].

use plotters::coord::Shift;
use plotters::prelude::*;
use sgp_core::LIMBS;

use crate::report::RunFigures;
use sgp_plot::{draw_legend, mesh_style_f64, time_span, titled, width, Figure, LegendEntry, PALETTE};

const LEGEND_WIDTH: u32 = 120;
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
    fn segments(&self, pick: impl Fn(&crate::report::SampleCurves) -> f64) -> Vec<Vec<(f64, f64)>> {
        let mut out: Vec<Vec<(f64, f64)>> = vec![Vec::new()];
        for (t, c) in &self.run.curves {
            match c {
                Some(c) => {
                    if let Some(last) = out.last_mut() {
                        last.push((*t, pick(c)));
                    }
                }
                None => out.push(Vec::new()),
            }
        }
        out.retain(|s| !s.is_empty());
        out
    }

    fn draw_panels<DB: DrawingBackend>(&self, root: DrawingArea<DB, Shift>, s: u32) -> Result<(), String>
    where
        DB::ErrorType: 'static,
    {
        let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
        root.fill(&WHITE).map_err(e)?;
        let (t0, t1) = time_span(self.run.curves.iter().map(|(t, _)| *t));
        let root = titled(&root, &self.run.title, 20, s).map_err(e)?;
        let panels = root.split_evenly((3, 1));
        let limits: [Vec<f64>; 3] = [
            self.force.map(|f| f.to_vec()).unwrap_or_default(),
            self.speed.map(|v| vec![-v, v]).unwrap_or_default(),
            Vec::new(),
        ];
        let labels = ["force tau_i (N)", "speed d_i' (m/s)", "power tau_i d_i' (W)"];
        for (k, area) in panels.iter().enumerate() {
            let pick = move |c: &crate::report::SampleCurves, i: usize| [c.0[i], c.1[i], c.2[i]][k];
            let (mut lo, mut hi) = self
                .run
                .curves
                .iter()
                .filter_map(|(_, c)| c.as_ref())
                .flat_map(|c| (0..LIMBS).map(move |i| pick(c, i)))
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(v), b.max(v)));
            for &l in &limits[k] {
                (lo, hi) = (lo.min(l), hi.max(l));
            }
            let pad = ((hi - lo) * 0.05).max(1e-9);
            let (area, legend) = area.split_horizontally(area.dim_in_pixel().0 - LEGEND_WIDTH * s);
            let mut chart = ChartBuilder::on(&area)
                .margin(10 * s)
                .x_label_area_size(36 * s)
                .y_label_area_size(64 * s)
                .build_cartesian_2d(t0..t1, (lo - pad)..(hi + pad))
                .map_err(e)?;
            mesh_style_f64(&mut chart.configure_mesh(), s, 13, 14)
                .x_desc("time t (s)")
                .y_desc(labels[k])
                .draw()
                .map_err(e)?;
            let mut entries = Vec::new();
            for i in 0..LIMBS {
                let w = 3.0 - 0.35 * i as f64;
                for seg in self.segments(move |c| pick(c, i)) {
                    chart.draw_series(LineSeries::new(seg, PALETTE[i].stroke_width(width(w, s)))).map_err(e)?;
                }
                entries.push(LegendEntry { name: format!("limb {}", i + 1), color: PALETTE[i], width: w });
            }
            for &l in &limits[k] {
                let style = LIMIT.stroke_width(width(1.5, s));
                let line = DashedLineSeries::new(vec![(t0, l), (t1, l)], 8 * s, 5 * s, style);
                chart.draw_series(line).map_err(e)?;
            }
            if !limits[k].is_empty() {
                entries.push(LegendEntry { name: "limit".into(), color: LIMIT, width: 1.5 });
            }
            draw_legend(&legend, 10, &entries, s).map_err(e)?;
        }
        root.present().map_err(e)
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
