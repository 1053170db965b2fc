//! Simulation (RK4 on forward dynamics): the exact feed-forward of every
//! built-in case replays the case; the error falls 16x per halving of dt
//! (fourth order); with tau = 0 and g = 0 the kinetic energy is conserved
//! to the same order; a PD loop holds a 20 % heavier platform on its
//! trajectory within the bound the stiffness gives, open loop it leaves it;
//! saturation holds; infeasible states stop the run; nothing allocates.
//! Release-friendly: `cargo test --release -p sgp-core --test simulate`.

use std::ops::ControlFlow;

use sgp_core::alloc_count::{counts, CountingAllocator};
use sgp_core::energy::energy;
use sgp_core::kinematics::inverse_kinematics;
use sgp_core::simulate::{
    Force, Options, Pd, Reference, SampledTrajectory, SimError, Simulator, State, StepRecord, TauTable, DEFAULT_DT,
};
use sgp_core::trajectory::CASE_DURATION;
use sgp_core::{substructure, Case, Platform, Sample, Status, Workspace};

#[global_allocator]
static GLOBAL: CountingAllocator = CountingAllocator;

fn tsai() -> Platform {
    Platform::preset("tsai2000").unwrap()
}

fn feed_forward(case: Case, pd: Option<Pd>) -> Force {
    Force::FeedForward { reference: Reference::Case(case), pd }
}

/// Every record of a run (panics on an infeasible state).
fn records(sim: &mut Simulator, initial: State, steps: usize) -> Vec<StepRecord> {
    let mut out = Vec::with_capacity(steps + 1);
    sim.run(initial, steps, |r| {
        out.push(*r);
        ControlFlow::Continue(())
    })
    .unwrap();
    out
}

/// max over the records of |x - x_case| (position m, angle rad alike).
fn max_deviation(recs: &[StepRecord], case: Case) -> f64 {
    let traj = case.trajectory();
    recs.iter()
        .flat_map(|r| {
            let want = traj.sample(r.sample.t);
            (0..6).map(move |c| (r.sample.x[c] - want.x[c]).abs())
        })
        .fold(0.0, f64::max)
}

/// A PD loop that exerts no force on the exact trajectory but holds the
/// platform against its open-loop instability (see
/// `under_fixed_forces_the_platform_is_unstable_at_the_measured_rate`).
const HOLD: Pd = Pd { kp: 1e3, kd: 30.0 };

/// The deviation of a feed-forward replay of `case` over `duration` at `dt`.
fn replay_error(case: Case, dt: f64, duration: f64, pd: Option<Pd>) -> f64 {
    let mut sim = Simulator::new(tsai(), feed_forward(case, pd), Options { dt, ..Options::default() }).unwrap();
    let steps = (duration / dt + 1e-9).floor() as usize;
    let recs = records(&mut sim, State::of(&case.trajectory().sample(0.0)), steps);
    assert_eq!(recs.len(), steps + 1);
    max_deviation(&recs, case)
}

/// Open loop, the platform under the exact feed-forward is unstable (all
/// six eigenvalues of d x'' / d x at fixed tau are positive, the largest
/// mu = 99.5 s^-2: an error grows as exp(sqrt(mu) t), 1e9 times over one
/// period). So the open-loop replay meets 1e-9 for 0.6 s; held by a PD
/// loop (which is zero on the exact trajectory) for the whole period.
#[test]
fn exact_feed_forward_replays_every_case_at_the_default_dt() {
    for case in Case::all() {
        let open = replay_error(case, DEFAULT_DT, 0.6, None);
        let held = replay_error(case, DEFAULT_DT, CASE_DURATION, Some(HOLD));
        println!(
            "case {}: max |x - x_case| at dt = {DEFAULT_DT} s: open loop over 0.6 s {open:.3e}, with PD over the period {held:.3e}",
            case.number()
        );
        assert!(open < 1e-9, "case {} open loop: {open:e}", case.number());
        assert!(held < 1e-9, "case {} with PD: {held:e}", case.number());
    }
}

#[test]
fn under_fixed_forces_the_platform_is_unstable_at_the_measured_rate() {
    use sgp_core::forward_dynamics::{forward_dynamics, FdWorkspace};
    let p = tsai();
    let s0 = Case::new(1).unwrap().trajectory().sample(0.0);
    let mut ws = Workspace::new(&p);
    substructure::solve(&p, &mut ws, &s0).unwrap();
    let tau = ws.solution.tau;
    let mut fd = FdWorkspace::new(&p);
    let mut j = nalgebra::Matrix6::<f64>::zeros();
    for k in 0..6 {
        let (mut a, mut b) = (s0, s0);
        a.x[k] += 1e-6;
        b.x[k] -= 1e-6;
        forward_dynamics(&p, &mut fd, &a, &tau).unwrap();
        let fa = fd.solution.xdd;
        forward_dynamics(&p, &mut fd, &b, &tau).unwrap();
        for r in 0..6 {
            j[(r, k)] = (fa[r] - fd.solution.xdd[r]) / 2e-6;
        }
    }
    let mu = j.complex_eigenvalues().iter().map(|c| c.re).fold(f64::MIN, f64::max);
    let rate = mu.sqrt();
    // The replay error's growth between 0.6 s and 1.6 s.
    let (e1, e2) = (
        replay_error(Case::new(1).unwrap(), DEFAULT_DT, 0.6, None),
        replay_error(Case::new(1).unwrap(), DEFAULT_DT, 1.6, None),
    );
    let measured = (e2 / e1).ln() / 1.0;
    println!("largest eigenvalue of d x''/d x: {mu:.2} s^-2, growth rate {rate:.3} /s; replay error grows at {measured:.3} /s");
    assert!((measured / rate - 1.0).abs() < 0.15, "{measured} vs {rate}");
}

/// Errors per dt and the ratio of each to the next (dt halving).
fn ratios(errors: &[(f64, f64)]) -> Vec<f64> {
    errors.windows(2).map(|w| w[0].1 / w[1].1).collect()
}

fn assert_fourth_order(what: &str, errors: &[(f64, f64)]) {
    let r = ratios(errors);
    for (k, (dt, e)) in errors.iter().enumerate() {
        let ratio = if k > 0 { format!("  ratio {:.2}", r[k - 1]) } else { String::new() };
        println!("{what}: dt = {dt:.5} s: {e:.3e}{ratio}");
    }
    let good = r.iter().filter(|q| (12.0..=20.0).contains(*q)).count();
    assert!(good >= 2, "{what}: ratios {r:?} (want at least two in 12..20)");
}

#[test]
fn replay_error_falls_16x_per_halving_of_dt() {
    for case in [Case::new(3).unwrap(), Case::new(2).unwrap(), Case::new(7).unwrap()] {
        let dts = [0.004, 0.002, 0.001, 0.0005];
        let open: Vec<(f64, f64)> = dts.iter().map(|&dt| (dt, replay_error(case, dt, 1.0, None))).collect();
        assert_fourth_order(&format!("case {} open loop, 1 s", case.number()), &open);
        let held: Vec<(f64, f64)> = dts.iter().map(|&dt| (dt, replay_error(case, dt, 2.0, Some(HOLD)))).collect();
        assert_fourth_order(&format!("case {} with PD, 2 s", case.number()), &held);
    }
}

/// tsai2000 without gravity.
fn weightless() -> Platform {
    let mut spec = tsai().spec();
    spec.gravity = 0.0;
    spec.name = "tsai2000, g = 0".into();
    Platform::new(&spec).unwrap()
}

/// Coasting (tau = 0, g = 0) from the home pose with a velocity on all six
/// coordinates: the kinetic energy of the 13 bodies is constant.
fn kinetic_drift(dt: f64, duration: f64) -> (f64, f64) {
    let table = TauTable::from_rows(&[(0.0, [0.0; 6])]).unwrap();
    let mut sim = Simulator::new(weightless(), Force::Table(table), Options { dt, ..Options::default() }).unwrap();
    let initial = State { t: 0.0, x: [-1.5, 0.0, 1.0, 0.0, 0.0, 0.0], xd: [0.15, -0.1, 0.12, 0.2, -0.15, 0.3] };
    let steps = (duration / dt + 1e-9).floor() as usize;
    let recs = records(&mut sim, initial, steps);
    let t0 = energy(sim.plant(), &recs[0].sample).kinetic;
    let drift = recs.iter().map(|r| (energy(sim.plant(), &r.sample).kinetic - t0).abs()).fold(0.0, f64::max);
    (drift / t0, recs.last().unwrap().sample.x[2] - initial.x[2])
}

#[test]
fn coasting_without_gravity_conserves_kinetic_energy_to_fourth_order() {
    let mut errors = Vec::new();
    for dt in [0.04, 0.02, 0.01, 0.005] {
        let (drift, moved) = kinetic_drift(dt, 2.0);
        assert!(moved.abs() > 0.1, "the platform moves ({moved} m in z)");
        errors.push((dt, drift));
    }
    assert_fourth_order("relative kinetic-energy drift", &errors);
    let (fine, _) = kinetic_drift(DEFAULT_DT, 2.0);
    println!("relative kinetic-energy drift at dt = {DEFAULT_DT} s: {fine:.3e}");
    assert!(fine < 1e-10, "{fine:e}");
}

/// max over the records and the limbs of |d_i - d_i,ref| (m).
fn joint_error(model: &Platform, recs: &[StepRecord], case: Case) -> f64 {
    let (mut ws, mut wr) = (Workspace::new(model), Workspace::new(model));
    let traj = case.trajectory();
    let mut worst: f64 = 0.0;
    for r in recs {
        let s = Sample { xdd: [0.0; 6], ..r.sample };
        inverse_kinematics(model, &mut ws, &s).unwrap();
        inverse_kinematics(model, &mut wr, &traj.sample(s.t)).unwrap();
        for i in 0..6 {
            worst = worst.max((ws.limbs.d[i] - wr.limbs.d[i]).abs());
        }
    }
    worst
}

/// The records of a feed-forward run of `case` with a payload, until the
/// end or the first infeasible state.
fn payload_run(case: Case, payload: f64, pd: Option<Pd>) -> (Vec<StepRecord>, Option<SimError>) {
    let options = Options { payload: Some(payload), ..Options::default() };
    let mut sim = Simulator::new(tsai(), feed_forward(case, pd), options).unwrap();
    let steps = (CASE_DURATION / DEFAULT_DT) as usize;
    let mut recs = Vec::new();
    let end = sim.run(State::of(&case.trajectory().sample(0.0)), steps, |r| {
        recs.push(*r);
        ControlFlow::Continue(())
    });
    (recs, end.err())
}

#[test]
fn a_pd_loop_holds_a_heavier_platform_within_the_stiffness_bound() {
    let model = tsai();
    let payload = 0.2 * model.mass();
    let heavy = model.with_payload(payload).unwrap();
    let (kp, kd) = (2e4, 300.0);
    for case in [Case::new(1).unwrap(), Case::new(6).unwrap()] {
        // The force the feed-forward lacks: the inverse solution on the
        // heavy plant minus the one on the model, along the trajectory. A
        // stiff loop takes it up quasi-statically, kp e = delta tau: the
        // bound is max |delta tau_i| / kp (twice that allows for the
        // coupling of the limbs and the dynamic part).
        let (mut wm, mut wh) = (Workspace::new(&model), Workspace::new(&heavy));
        let mut missing: f64 = 0.0;
        for s in case.samples(401) {
            substructure::solve(&model, &mut wm, &s).unwrap();
            substructure::solve(&heavy, &mut wh, &s).unwrap();
            for i in 0..6 {
                missing = missing.max((wh.solution.tau[i] - wm.solution.tau[i]).abs());
            }
        }
        let bound = 2.0 * missing / kp;
        let (with_pd, err) = payload_run(case, payload, Some(Pd { kp, kd }));
        assert!(err.is_none(), "{err:?}");
        let e_pd = joint_error(&model, &with_pd, case);
        let (open, err) = payload_run(case, payload, None);
        let e_open = joint_error(&model, &open, case);
        println!(
            "case {}: missing force {missing:.3} N, bound {bound:.3e} m; |d - d_ref| with PD {e_pd:.3e} m, open loop {e_open:.3e} m ({} of {} steps{})",
            case.number(),
            open.len(),
            with_pd.len(),
            err.map(|e| format!(", stopped: {e}")).unwrap_or_default()
        );
        assert!(e_pd <= bound, "with PD: {e_pd:e} > {bound:e}");
        assert!(e_pd > 0.2 * bound, "the loop does work against the payload: {e_pd:e}");
        assert!(e_open > 10.0 * bound, "open loop: {e_open:e} <= 10 x {bound:e}");
        // Without the payload the PD loop has nothing to correct.
        let (exact, _) = payload_run(case, 0.0, Some(Pd { kp, kd }));
        assert!(joint_error(&model, &exact, case) < 1e-8);
    }
}

#[test]
fn saturation_clamps_every_force() {
    let case = Case::new(4).unwrap();
    let mut free = Simulator::new(tsai(), feed_forward(case, None), Options::default()).unwrap();
    let start = State::of(&case.trajectory().sample(0.0));
    let steps = 500;
    let peak = records(&mut free, start, steps).iter().flat_map(|r| r.tau).map(f64::abs).fold(0.0, f64::max);
    let limit = 0.9 * peak;
    let options = Options { tau_limit: Some(limit), ..Options::default() };
    let mut sim = Simulator::new(tsai(), feed_forward(case, Some(Pd { kp: 1e4, kd: 100.0 })), options).unwrap();
    let recs = records(&mut sim, start, steps);
    let all = recs.iter().flat_map(|r| r.tau);
    assert!(all.clone().all(|v| v.abs() <= limit), "a force beyond {limit}");
    let clamped = all.filter(|v| v.abs() == limit).count();
    println!("peak |tau| {peak:.4} N, limit {limit:.4} N: {clamped} forces clamped");
    assert!(clamped > 0);
    // Every stage's force, not only the recorded one, and at any state.
    let far = State { t: 0.1, x: [-1.4, 0.1, 0.9, 0.05, -0.05, 0.1], xd: [1.0; 6] };
    let tau = sim.tau(far.t, &far.x, &far.xd, 2).unwrap();
    assert!(tau.iter().any(|v| v.abs() == limit), "{tau:?}");
    assert!(max_deviation(&recs, case) > 1e-6, "saturation changes the motion");
}

#[test]
fn the_platform_force_limit_saturates_the_actuators() {
    let case = Case::new(4).unwrap();
    let start = State::of(&case.trajectory().sample(0.0));
    let pd = Some(Pd { kp: 1e4, kd: 100.0 });
    let mut free = Simulator::new(tsai(), feed_forward(case, pd), Options::default()).unwrap();
    let peak = records(&mut free, start, 500).iter().flat_map(|r| r.tau).fold(f64::NEG_INFINITY, f64::max);
    let hi = (0.9 * peak).round();
    let text = sgp_core::platform_file::PRESETS[0].1;
    let table = format!("{text}\n[limits]\nforce = [-15.0, {hi:?}]\n");
    let limited = sgp_core::platform_file::parse_platform(&table, "l").unwrap();
    let mut sim = Simulator::new(limited, feed_forward(case, pd), Options::default()).unwrap();
    let recs = records(&mut sim, start, 500);
    let all = recs.iter().flat_map(|r| r.tau);
    assert!(all.clone().all(|v| (-15.0..=hi).contains(&v)), "a force beyond the limit");
    assert!(all.clone().filter(|&v| v == hi).count() > 0, "the limit {hi} N is reached (peak {peak} N)");
    assert!(max_deviation(&recs, case) > 1e-6, "saturation changes the motion");
}

#[test]
fn a_falling_platform_stops_at_its_first_infeasible_state() {
    let table = TauTable::from_rows(&[(0.0, [0.0; 6])]).unwrap();
    let mut sim = Simulator::new(tsai(), Force::Table(table), Options::default()).unwrap();
    let start = State { t: 0.0, x: [-1.5, 0.0, 1.0, 0.0, 0.0, 0.0], xd: [0.0; 6] };
    let mut recs = Vec::new();
    let err = sim
        .run(start, 100_000, |r| {
            recs.push(*r);
            ControlFlow::Continue(())
        })
        .unwrap_err();
    println!("tau = 0 under gravity: {err} after {} records", recs.len());
    let SimError::Infeasible { t, status, state, .. } = err else { panic!("{err}") };
    assert_ne!(status, Status::Ok);
    assert!(t > 0.1 && t < 100.0, "{t}");
    assert!(state.x[2] < 1.0, "it fell");
    assert!(recs.iter().all(|r| r.sample.x.iter().all(|v| v.is_finite())));
    // Free fall at first: z'' = -g while the limbs are light.
    assert!(recs[1].sample.xdd[2] < -5.0, "{:?}", recs[1].sample.xdd);
}

#[test]
fn a_sampled_reference_converges_to_the_exact_one() {
    // Feed-forward (held by the PD loop) from case 5 sampled at n points,
    // interpolated: the replay error falls as the sampling refines (the acceleration is
    // linear between samples: O(h^2)).
    let case = Case::new(5).unwrap();
    let mut prev = f64::INFINITY;
    for n in [101, 201, 401] {
        let reference = SampledTrajectory::new(case.samples(n), "mem").unwrap();
        let force = Force::FeedForward { reference: Reference::Sampled(reference), pd: Some(HOLD) };
        let mut sim = Simulator::new(tsai(), force, Options::default()).unwrap();
        let recs = records(&mut sim, State::of(&case.trajectory().sample(0.0)), 2000);
        let e = max_deviation(&recs, case);
        println!("case 5 sampled at {n} points: {e:.3e}");
        assert!(e < prev / 3.0, "{e:e} vs {prev:e}");
        prev = e;
    }
}

#[test]
fn stepping_allocates_nothing() {
    let case = Case::new(6).unwrap();
    let table = TauTable::from_rows(&[(0.0, [0.0; 6]), (0.01, [1.0; 6]), (0.02, [-1.0; 6])]).unwrap();
    let sampled = SampledTrajectory::new(case.samples(201), "mem").unwrap();
    let forces = [
        Force::Table(table),
        feed_forward(case, Some(Pd { kp: 1e4, kd: 100.0 })),
        Force::FeedForward { reference: Reference::Sampled(sampled), pd: Some(Pd { kp: 1e3, kd: 10.0 }) },
    ];
    for force in forces {
        let options = Options { payload: Some(0.3), tau_limit: Some(20.0), ..Options::default() };
        let mut sim = Simulator::new(tsai(), force, options).unwrap();
        let start = State::of(&case.trajectory().sample(0.0));
        let mut bad = start;
        bad.x[4] = std::f64::consts::FRAC_PI_2;
        let before = counts();
        let mut n = 0usize;
        let end = sim.run(start, 200, |_| {
            n += 1;
            ControlFlow::Continue(())
        });
        let failed = sim.step(&bad).is_err();
        let used = counts() - before;
        assert!(end.is_ok() && failed && n == 201, "{end:?}");
        assert_eq!(used.ours, 0, "{} allocations in 200 steps", used.ours);
    }
}
