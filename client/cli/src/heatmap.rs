//! The maps of `sgp workspace`: a grid of classified poses drawn as a heat
//! map (plotters, through [`sgp_plot::write_figure`]): the reachable
//! cells coloured by the condition number of their 6x6 system ([`BANDS`]
//! bands of equal steps in log10, on a viridis ramp), every other class in
//! its own colour,
//! a legend beside the plot (of the classes that occur), and optionally a path (the reference
//! trajectory) drawn over it.
//!
//! Cells of one colour next to each other in a row are drawn as one
//! rectangle, so the SVG stays small (a few hundred kB for 200 x 200).

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use sgp_core::reach::{Cell, Reach};

use sgp_plot::{hex_colors, mesh_style_f64, titled, width, Figure, PALETTE};

/// The colour bands of the reachable cells' condition numbers.
pub const BANDS: usize = 8;

/// Viridis at 8 evenly spaced points, dark (well conditioned) to light.
const VIRIDIS: [RGBColor; BANDS] =
    hex_colors([0x440154, 0x46327E, 0x365C8D, 0x277F8E, 0x1FA187, 0x4AC16D, 0x9FDA3A, 0xFDE725]);

/// The colour of a class that is not reachable.
fn class_color(r: Reach) -> RGBColor {
    match r {
        Reach::Reachable => VIRIDIS[0],
        Reach::OutOfStroke => RGBColor(0xC8, 0xC8, 0xC8),
        Reach::NearSingular => RGBColor(0x8B, 0x00, 0x00),
        // The series palette's orange, reddish purple and vermillion.
        Reach::JointLimit => PALETTE[5],
        Reach::Collision => PALETTE[3],
        Reach::ForceLimit => PALETTE[1],
        Reach::Infeasible => RGBColor(0xF2, 0xF2, 0xF2),
    }
}

/// `x` (> 0) to 3 significant digits.
fn significant(x: f64) -> String {
    if !(x.is_finite() && x > 0.0) {
        return "-".into();
    }
    let digits = (2 - x.log10().floor() as i32).max(0) as usize;
    format!("{x:.digits$}")
}

/// One map: cells on the grid `xs` x `ys` (row-major, `ys` outer), axis
/// labels, and an optional path in the same coordinates.
#[derive(Debug, Clone)]
pub struct HeatMap {
    /// Title above the plot.
    pub title: String,
    /// The horizontal axis' label.
    pub x_label: String,
    /// The vertical axis' label.
    pub y_label: String,
    /// Cell centres along the horizontal axis (increasing).
    pub xs: Vec<f64>,
    /// Cell centres along the vertical axis (increasing).
    pub ys: Vec<f64>,
    /// `cells[j * xs.len() + i]` is at (xs[i], ys[j]).
    pub cells: Vec<Cell>,
    /// A path drawn over the map (for instance the reference trajectory).
    pub path: Vec<(f64, f64)>,
    /// The path's name in the legend.
    pub path_name: String,
}

impl HeatMap {
    /// log10 of the reachable cells' smallest and largest condition numbers.
    fn condition_range(&self) -> (f64, f64) {
        let (lo, hi) = self
            .cells
            .iter()
            .filter(|c| c.reach == Reach::Reachable && c.condition.is_finite())
            .map(|c| c.condition.log10())
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(v), b.max(v)));
        if lo.is_finite() {
            (lo, if hi > lo { hi } else { lo + 1e-9 })
        } else {
            (0.0, 1.0)
        }
    }

    /// The classes that occur on the map, in the legend's order: the
    /// legend lists these only.
    pub fn classes(&self) -> Vec<Reach> {
        Reach::ALL.into_iter().filter(|r| self.cells.iter().any(|c| c.reach == *r)).collect()
    }

    fn color(&self, c: &Cell, (lo, hi): (f64, f64)) -> RGBColor {
        if c.reach != Reach::Reachable {
            return class_color(c.reach);
        }
        let f = ((c.condition.log10() - lo) / (hi - lo)).clamp(0.0, 1.0);
        VIRIDIS[((f * BANDS as f64) as usize).min(BANDS - 1)]
    }

    /// Half the spacing of `v` at index k (one on a single-value axis).
    fn edges(v: &[f64], k: usize) -> (f64, f64) {
        let step = if v.len() > 1 { (v[v.len() - 1] - v[0]) / (v.len() - 1) as f64 } else { 1.0 };
        (v[k] - 0.5 * step, v[k] + 0.5 * step)
    }

    fn draw_map<DB: DrawingBackend>(&self, root: DrawingArea<DB, Shift>, s: u32) -> Result<(), String>
    where
        DB::ErrorType: 'static,
    {
        let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
        root.fill(&WHITE).map_err(e)?;
        let root = titled(&root, &self.title, 18, s).map_err(e)?;
        let (area, legend) = root.split_horizontally(root.dim_in_pixel().0 - 230 * s);
        let (nx, ny) = (self.xs.len(), self.ys.len());
        let (x0, x1) = (Self::edges(&self.xs, 0).0, Self::edges(&self.xs, nx - 1).1);
        let (y0, y1) = (Self::edges(&self.ys, 0).0, Self::edges(&self.ys, ny - 1).1);
        let mut chart = ChartBuilder::on(&area)
            .margin(12 * s)
            .x_label_area_size(42 * s)
            .y_label_area_size(64 * s)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(e)?;
        mesh_style_f64(&mut chart.configure_mesh(), s, 14, 16)
            .disable_mesh()
            .x_desc(self.x_label.as_str())
            .y_desc(self.y_label.as_str())
            .draw()
            .map_err(e)?;
        let range = self.condition_range();
        let mut rects = Vec::new();
        for j in 0..ny {
            let (ya, yb) = Self::edges(&self.ys, j);
            let mut i = 0;
            while i < nx {
                let color = self.color(&self.cells[j * nx + i], range);
                let start = i;
                while i + 1 < nx && self.color(&self.cells[j * nx + i + 1], range) == color {
                    i += 1;
                }
                // Each rectangle reaches a third of a cell into the next
                // row and run (drawn after it, over it): no hairline seams
                // where two edges round to neighbouring units.
                let (xa, xb) = (Self::edges(&self.xs, start).0, Self::edges(&self.xs, i).1);
                let (xb, yb) =
                    ((xb + (xb - xa) / (i - start + 1) as f64 / 3.0).min(x1), (yb + (yb - ya) / 3.0).min(y1));
                rects.push(Rectangle::new([(xa, ya), (xb, yb)], color.filled()));
                i += 1;
            }
        }
        chart.draw_series(rects).map_err(e)?;
        if !self.path.is_empty() {
            let line = BLACK.stroke_width(width(2.5, s));
            chart.draw_series(LineSeries::new(self.path.iter().copied(), line)).map_err(e)?;
        }
        self.draw_legend(&legend, range, s).map_err(e)
    }

    fn draw_legend<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
        (lo, hi): (f64, f64),
        s: u32,
    ) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
        let si = s as i32;
        let font = ("sans-serif", 13 * s).into_font().color(&BLACK).pos(Pos::new(HPos::Left, VPos::Center));
        let (x0, row) = (8 * si, 20 * si);
        let mut y = 24 * si;
        let swatch = |area: &DrawingArea<DB, Shift>, y: i32, c: RGBColor| {
            area.draw(&Rectangle::new([(x0, y - 7 * si), (x0 + 22 * si, y + 7 * si)], c.filled()))?;
            area.draw(&Rectangle::new([(x0, y - 7 * si), (x0 + 22 * si, y + 7 * si)], BLACK.mix(0.4).stroke_width(s)))
        };
        let present = self.classes();
        if present.contains(&Reach::Reachable) {
            area.draw(&Text::new("reachable: condition number", (x0, y), font.clone()))?;
            y += row;
            for (k, c) in VIRIDIS.iter().enumerate().rev() {
                let a = lo + (hi - lo) * k as f64 / BANDS as f64;
                let b = lo + (hi - lo) * (k + 1) as f64 / BANDS as f64;
                swatch(area, y, *c)?;
                let label = format!("{} .. {}", significant(10f64.powf(a)), significant(10f64.powf(b)));
                area.draw(&Text::new(label, (x0 + 30 * si, y), font.clone()))?;
                y += row;
            }
            y += row / 2;
        }
        for r in present.into_iter().filter(|r| *r != Reach::Reachable) {
            swatch(area, y, class_color(r))?;
            area.draw(&Text::new(r.name().replace('_', " "), (x0 + 30 * si, y), font.clone()))?;
            y += row;
        }
        if !self.path.is_empty() {
            area.draw(&PathElement::new(vec![(x0, y), (x0 + 22 * si, y)], BLACK.stroke_width(width(2.5, s))))?;
            area.draw(&Text::new(self.path_name.clone(), (x0 + 30 * si, y), font))?;
        }
        Ok(())
    }
}

impl Figure for HeatMap {
    fn size(&self) -> (u32, u32) {
        (900, 680)
    }
    fn has_data(&self) -> bool {
        !self.cells.is_empty() && self.cells.len() == self.xs.len() * self.ys.len()
    }
    fn draw<DB: DrawingBackend>(&self, root: DrawingArea<DB, Shift>, s: u32) -> Result<(), String>
    where
        DB::ErrorType: 'static,
    {
        self.draw_map(root, s)
    }
}
