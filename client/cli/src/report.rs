//! The figures of `sgp report` (an actuator and joint sizing report),
//! computed from the solver's outputs sample by sample, never re-derived:
//! tau_i, d_i, d_i' and the condition number come from the solution of
//! `substructure::solve`, the joint bends and limb distances from
//! `sgp_core::limits::measure` at the sample's pose (the numbers the limit
//! checks use).
//!
//! Per limb: the peak |tau_i| (N) and when, the RMS of tau_i (N), the peak
//! |d_i'| (m/s) and when, the peak |tau_i d_i'| (W, mechanical power) and
//! when, its RMS (W), the stroke used (min and max d_i, m), the peak
//! universal- and spherical-joint bends (rad) and the smallest distance to
//! the next limb's axis (m, limbs i and i + 1). Per run: the worst
//! condition number and when. RMS values are over the solved samples (the
//! time average when they are evenly spaced, as the cases and the
//! reference files are).
//!
//! [`verdicts`] compares the figures with the platform's stroke and
//! `[limits]`: the value, the limit, and how much of it is used.

use crate::peak::Peak;
use sgp_core::limits::{measure, Limits};
use sgp_core::{Platform, Sample, Solution, Status, LIMBS};

/// One limb's figures over a run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LimbFigures {
    /// Peak |tau_i| (N).
    pub peak_force: Peak,
    /// Smallest signed tau_i (N).
    pub force_min: Peak,
    /// Largest signed tau_i (N).
    pub force_max: Peak,
    /// Sum of tau_i^2 (N^2), for the RMS.
    force_sq: f64,
    /// Peak |d_i'| (m/s).
    pub peak_speed: Peak,
    /// Peak |tau_i d_i'| (W).
    pub peak_power: Peak,
    /// Sum of (tau_i d_i')^2 (W^2), for the RMS.
    power_sq: f64,
    /// Shortest length d_i (m).
    pub d_min: Peak,
    /// Longest length d_i (m).
    pub d_max: Peak,
    /// Peak universal-joint bend (rad).
    pub universal_bend: Peak,
    /// Peak spherical-joint bend (rad).
    pub spherical_bend: Peak,
    /// Smallest distance between the axes of this limb and the next (m).
    pub neighbour_distance: Peak,
}

impl Default for LimbFigures {
    fn default() -> Self {
        Self {
            peak_force: Peak::LOW,
            force_min: Peak::HIGH,
            force_max: Peak::LOW,
            force_sq: 0.0,
            peak_speed: Peak::LOW,
            peak_power: Peak::LOW,
            power_sq: 0.0,
            d_min: Peak::HIGH,
            d_max: Peak::LOW,
            universal_bend: Peak::LOW,
            spherical_bend: Peak::LOW,
            neighbour_distance: Peak::HIGH,
        }
    }
}

/// One solved sample's curves for the plots: tau_i (N), d_i' (m/s), tau_i d_i' (W).
pub type SampleCurves = ([f64; LIMBS], [f64; LIMBS], [f64; LIMBS]);

/// The figures of one run (one trajectory), accumulated sample by sample.
#[derive(Debug, Clone)]
pub struct RunFigures {
    /// What was run (for instance `case 1, linear motion`).
    pub title: String,
    /// Samples seen.
    pub samples: usize,
    /// Samples solved.
    pub solved: usize,
    /// Failed samples by status (`out_of_stroke` fails the stroke verdict).
    pub failures: std::collections::BTreeMap<Status, usize>,
    /// Per limb.
    pub limbs: [LimbFigures; LIMBS],
    /// Worst (largest) condition number of the 6x6 system.
    pub worst_condition: Peak,
    /// Per sample: t (s) and, when solved, its curves.
    pub curves: Vec<(f64, Option<SampleCurves>)>,
}

impl RunFigures {
    /// An empty run named `title`.
    pub fn new(title: String) -> Self {
        Self {
            title,
            samples: 0,
            solved: 0,
            failures: Default::default(),
            limbs: [LimbFigures::default(); LIMBS],
            worst_condition: Peak::LOW,
            curves: Vec::new(),
        }
    }

    /// Adds one sample and its solve outcome (the solution, or the status
    /// of its failure).
    pub fn add(&mut self, model: &Platform, s: &Sample, outcome: Result<&Solution, Status>) {
        self.samples += 1;
        let sol = match outcome {
            Ok(sol) => sol,
            Err(status) => {
                *self.failures.entry(status).or_default() += 1;
                self.curves.push((s.t, None));
                return;
            }
        };
        self.solved += 1;
        let t = s.t;
        let m = measure(model, model.limits(), &s.x);
        let mut power = [0.0; LIMBS];
        for (i, f) in self.limbs.iter_mut().enumerate() {
            let (tau, v) = (sol.tau[i], sol.d_dot[i]);
            power[i] = tau * v;
            f.peak_force.max(tau.abs(), t);
            f.force_min.min(tau, t);
            f.force_max.max(tau, t);
            f.force_sq += tau * tau;
            f.peak_speed.max(v.abs(), t);
            f.peak_power.max(power[i].abs(), t);
            f.power_sq += power[i] * power[i];
            f.d_min.min(sol.d[i], t);
            f.d_max.max(sol.d[i], t);
            f.universal_bend.max(m.universal_bend[i], t);
            f.spherical_bend.max(m.spherical_bend[i], t);
            f.neighbour_distance.min(m.neighbour_distance[i], t);
        }
        self.worst_condition.max(sol.condition, t);
        self.curves.push((t, Some((sol.tau, sol.d_dot, power))));
    }

    /// RMS of tau_i (N) over the solved samples.
    pub fn rms_force(&self, i: usize) -> f64 {
        (self.limbs[i].force_sq / self.solved.max(1) as f64).sqrt()
    }

    /// RMS of tau_i d_i' (W) over the solved samples.
    pub fn rms_power(&self, i: usize) -> f64 {
        (self.limbs[i].power_sq / self.solved.max(1) as f64).sqrt()
    }
}

/// One line of the verdict table.
#[derive(Debug, Clone, PartialEq)]
pub struct Verdict {
    /// What is limited (`force`, `speed`, `stroke`, ...).
    pub what: &'static str,
    /// The worst value, with its unit and limb (`15.3 N, limb 4`).
    pub value: String,
    /// The limit (`20 N`).
    pub limit: String,
    /// Where the worst value occurs: the motion's title and the time
    /// (`case 6, an ellipse, t = 1.4137 s`).
    pub at: String,
    /// How much of the limit is used (%); for a minimum (stroke, collision)
    /// the limit over the value.
    pub used: f64,
    /// Within the limit.
    pub ok: bool,
}

/// The largest (or smallest) `pick` over the runs' limbs: where it occurs.
#[derive(Debug, Clone, Copy)]
struct Worst<'a> {
    /// The run.
    run: &'a RunFigures,
    /// The limb, 0-based.
    limb: usize,
    /// The value and when (s).
    peak: Peak,
}

impl Worst<'_> {
    /// The motion and the time: `case 1, linear motion, t = 0.5 s`.
    fn at(&self) -> String {
        format!("{}, t = {} s", self.run.title, sgp_plot::short(self.peak.t))
    }
}

/// The largest (`largest`) or smallest `pick` over the runs' limbs.
fn worst(runs: &[RunFigures], pick: impl Fn(&LimbFigures) -> Peak, largest: bool) -> Option<Worst<'_>> {
    let mut best: Option<Worst<'_>> = None;
    for run in runs.iter().filter(|r| r.solved > 0) {
        for (limb, f) in run.limbs.iter().enumerate() {
            let peak = pick(f);
            if best.is_none_or(|b| if largest { peak.value > b.peak.value } else { peak.value < b.peak.value }) {
                best = Some(Worst { run, limb, peak });
            }
        }
    }
    best
}

/// The verdict per limit of `model` (its stroke and `[limits]`) over `runs`.
pub fn verdicts(model: &Platform, runs: &[RunFigures]) -> Vec<Verdict> {
    let mut out = Vec::new();
    let v = |what, value: String, limit: String, w: &Worst, used: f64| Verdict {
        what,
        value,
        limit,
        at: w.at(),
        used,
        ok: used <= 100.0,
    };
    let lim: Option<&Limits> = model.limits();
    if let Some([lo, hi]) = lim.and_then(|l| l.force) {
        // The larger share of either bound used.
        let hi_used = worst(runs, |f| f.force_max, true);
        let lo_used = worst(runs, |f| f.force_min, false);
        if let (Some(h), Some(l)) = (hi_used, lo_used) {
            let share = |x: f64, bound: f64| if bound != 0.0 && x * bound > 0.0 { 100.0 * x / bound } else { 0.0 };
            let (w, bound) = if share(h.peak.value, hi) >= share(l.peak.value, lo) { (h, hi) } else { (l, lo) };
            let x = w.peak.value;
            out.push(v("force", format!("{x:.1} N, limb {}", w.limb + 1), format!("{bound} N"), &w, share(x, bound)));
        }
    }
    if let (Some(max), Some(w)) = (lim.and_then(|l| l.speed), worst(runs, |f| f.peak_speed, true)) {
        let x = w.peak.value;
        out.push(v("speed", format!("{x:.3} m/s, limb {}", w.limb + 1), format!("{max} m/s"), &w, 100.0 * x / max));
    }
    if let Some(st) = model.stroke() {
        if let (Some(short), Some(long)) = (worst(runs, |f| f.d_min, false), worst(runs, |f| f.d_max, true)) {
            let (i, lo, j, hi) = (short.limb, short.peak.value, long.limb, long.peak.value);
            // The share of the stroke the solved samples span, and whether
            // every sample stays inside (a sample out of stroke has no solution).
            let used = 100.0 * (hi - lo) / (st.max - st.min);
            let outside: usize = runs.iter().filter_map(|r| r.failures.get(&Status::OutOfStroke)).sum();
            let inside = lo >= st.min && hi <= st.max && outside == 0;
            let beyond = if outside > 0 { format!("; {outside} samples out of stroke") } else { String::new() };
            out.push(Verdict {
                what: "stroke",
                value: format!("{lo:.3} m (limb {}) .. {hi:.3} m (limb {}){beyond}", i + 1, j + 1),
                limit: format!("{} .. {} m", st.min, st.max),
                at: format!("shortest: {}; longest: {}", short.at(), long.at()),
                used,
                ok: inside,
            });
        }
    }
    let joints = [
        ("universal joint", lim.and_then(|l| l.universal_joint), worst(runs, |f| f.universal_bend, true)),
        ("spherical joint", lim.and_then(|l| l.spherical_joint), worst(runs, |f| f.spherical_bend, true)),
    ];
    for (what, max, w) in joints {
        if let (Some(max), Some(w)) = (max, w) {
            let (x, deg) = (w.peak.value, w.peak.value.to_degrees());
            let value = format!("{x:.3} rad ({deg:.1} deg), limb {}", w.limb + 1);
            out.push(v(what, value, format!("{max} rad"), &w, 100.0 * x / max));
        }
    }
    if let (Some(min), Some(w)) = (lim.and_then(|l| l.limb_distance), worst(runs, |f| f.neighbour_distance, false)) {
        let (i, x) = (w.limb, w.peak.value);
        let pair = format!("limbs {} and {}", i + 1, (i + 1) % LIMBS + 1);
        out.push(v("limb distance", format!("{x:.4} m, {pair}"), format!(">= {min} m"), &w, 100.0 * min / x));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use sgp_core::platform_file::parse_platform;
    use sgp_core::{substructure, Case, Workspace};

    /// tsai2000 as `tests/data/tsai2000_limits.toml` has it, with its
    /// stroke (0.7 - 1.7 m) or without, and the `[limits]` table `limits`.
    fn platform(stroke: bool, limits: &str) -> Platform {
        let text = include_str!("../../../tests/data/tsai2000_limits.toml");
        let mut base = text[..=text.find("\n[limits]").unwrap()].to_string();
        if !stroke {
            base = base.replace("stroke = [0.7, 1.7]", "");
        }
        parse_platform(&format!("{base}[limits]\n{limits}\n"), "test").unwrap()
    }

    /// Case `case` (201 samples) through [`RunFigures::add`], and every
    /// sample's solution (None where it fails).
    fn run(model: &Platform, case: u8) -> (RunFigures, Vec<(Sample, Option<Solution>)>) {
        let mut ws = Workspace::new(model);
        let mut figures = RunFigures::new(format!("case {case}"));
        let mut solved = Vec::new();
        for s in Case::new(case).unwrap().samples(201) {
            let outcome = substructure::solve(model, &mut ws, &s).map(|_| ws.solution()).map_err(|e| e.status());
            figures.add(model, &s, outcome);
            solved.push((s, outcome.ok().copied()));
        }
        (figures, solved)
    }

    /// Every figure, taken again from the solutions by hand: the peaks of
    /// |tau|, |d'| and |tau d'| with their times, the signed extremes, the
    /// RMS over the solved samples only, the stroke used, the nearest
    /// neighbour. Case 7 within the stroke fails 146 of 201 samples; in
    /// the other runs some limbs reach their peak speed retracting.
    #[test]
    fn every_figure_is_that_of_the_solved_samples() {
        let (mut failed, mut retracting) = (0, 0);
        for (stroke, case) in [(true, 7), (false, 1), (false, 4), (false, 7)] {
            let model = platform(stroke, "force_max = 40.0");
            let (figures, solved) = run(&model, case);
            let ok: Vec<(&Sample, &Solution)> = solved.iter().filter_map(|(s, o)| o.as_ref().map(|o| (s, o))).collect();
            assert_eq!((figures.samples, figures.solved), (201, ok.len()));
            assert!(!ok.is_empty());
            failed += 201 - ok.len();
            let peak = |f: &dyn Fn(&Solution) -> f64, largest: bool| {
                let mut best = if largest { Peak::LOW } else { Peak::HIGH };
                for (s, sol) in &ok {
                    let v = f(sol);
                    if (largest && v > best.value) || (!largest && v < best.value) {
                        best = Peak { value: v, t: s.t };
                    }
                }
                best
            };
            let rms = |f: &dyn Fn(&Solution) -> f64| {
                (ok.iter().map(|(_, s)| f(s) * f(s)).sum::<f64>() / ok.len() as f64).sqrt()
            };
            for i in 0..LIMBS {
                let what = |name: &str| format!("case {case}, limb {} {name}", i + 1);
                let f = &figures.limbs[i];
                assert_eq!(f.peak_force, peak(&|s| s.tau[i].abs(), true), "{}", what("peak |tau|"));
                assert_eq!(f.force_min, peak(&|s| s.tau[i], false), "{}", what("min tau"));
                assert_eq!(f.force_max, peak(&|s| s.tau[i], true), "{}", what("max tau"));
                assert_eq!(f.peak_speed, peak(&|s| s.d_dot[i].abs(), true), "{}", what("peak |d'|"));
                assert_eq!(f.peak_power, peak(&|s| (s.tau[i] * s.d_dot[i]).abs(), true), "{}", what("peak power"));
                assert_eq!(f.d_min, peak(&|s| s.d[i], false), "{}", what("d min"));
                assert_eq!(f.d_max, peak(&|s| s.d[i], true), "{}", what("d max"));
                let close =
                    |a: f64, b: f64, name: &str| assert!((a - b).abs() <= 1e-12 * b, "{}: {a} against {b}", what(name));
                close(figures.rms_force(i), rms(&|s| s.tau[i]), "RMS tau");
                close(figures.rms_power(i), rms(&|s| s.tau[i] * s.d_dot[i]), "RMS power");
                let near = ok.iter().map(|(s, _)| measure(&model, model.limits(), &s.x).neighbour_distance[i]);
                assert_eq!(f.neighbour_distance.value, near.fold(f64::INFINITY, f64::min), "{}", what("nearest"));
                let at_peak = ok.iter().find(|(s, _)| s.t == f.peak_speed.t).unwrap().1;
                retracting += usize::from(at_peak.d_dot[i] < 0.0);
            }
            assert_eq!(figures.worst_condition, peak(&|s| s.condition, true), "case {case}");
        }
        assert!(failed > 0 && retracting > 0, "failed {failed}, retracting {retracting}: the test misses a case");
    }

    /// A force range whose lower bound is the nearer: the verdict names the
    /// most negative tau, its limb and that bound; the upper bound when it
    /// is the nearer.
    #[test]
    fn the_force_verdict_takes_the_bound_used_most() {
        // Case 7 is the one whose forces change sign.
        let (figures, _) = run(&platform(false, "force_max = 40.0"), 7);
        let extreme = |pick: fn(&LimbFigures) -> Peak, largest: bool| {
            let it = figures.limbs.iter().enumerate().map(|(i, f)| (i, pick(f).value));
            if largest {
                it.max_by(|a, b| a.1.total_cmp(&b.1)).unwrap()
            } else {
                it.min_by(|a, b| a.1.total_cmp(&b.1)).unwrap()
            }
        };
        let ((lo_limb, lo), (hi_limb, hi)) = (extreme(|f| f.force_min, false), extreme(|f| f.force_max, true));
        assert!(lo < 0.0 && hi > 0.0);
        for (range, value, limb, bound) in
            [([1.25 * lo, 4.0 * hi], lo, lo_limb, 1.25 * lo), ([4.0 * lo, 1.25 * hi], hi, hi_limb, 1.25 * hi)]
        {
            let model = platform(false, &format!("force = [{:?}, {:?}]", range[0], range[1]));
            let v = verdicts(&model, std::slice::from_ref(&figures));
            let force = v.iter().find(|v| v.what == "force").unwrap();
            assert_eq!(force.value, format!("{value:.1} N, limb {}", limb + 1), "{range:?}");
            assert_eq!(force.limit, format!("{bound} N"), "{range:?}");
            assert!((force.used - 80.0).abs() < 1e-9 && force.ok, "{range:?}: {}", force.used);
        }
    }

    /// The limb-distance verdict names the pair: limb 6's neighbour is limb 1.
    #[test]
    fn the_limb_distance_verdict_names_the_pair_around_the_ring() {
        let model = platform(true, "limb_distance_min = 0.01");
        for limb in [2, 5] {
            let mut figures = RunFigures::new("made up".into());
            figures.solved = 1;
            for (i, f) in figures.limbs.iter_mut().enumerate() {
                f.neighbour_distance = Peak { value: if i == limb { 0.05 } else { 0.2 }, t: 0.5 };
            }
            let v = verdicts(&model, &[figures]);
            let d = v.iter().find(|v| v.what == "limb distance").unwrap();
            let pair = if limb == 5 { "limbs 6 and 1" } else { "limbs 3 and 4" };
            assert_eq!(d.value, format!("0.0500 m, {pair}"));
            assert!((d.used - 20.0).abs() < 1e-9 && d.ok);
        }
    }
}
