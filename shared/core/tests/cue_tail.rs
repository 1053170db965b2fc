//! The sgp cueing's check of a plan (`Backup::verified`, its samples solved
//! together by `sgp_core::cue_tail`) against the check one sample at a
//! time as `cue_backup`'s module doc states it, on random states and inputs
//! in and beyond the reach of both reference platforms with limits at
//! 1 kHz: the same answer every time, with plans taken, plans refused by a
//! sample, and tails too long among them. And its limits check against
//! `limits::check`, also with the geometric limits put at a pose's own
//! bends and distances (the cases it hands to `limits::check`). The tail's
//! samples (built with the sines and cosines on SIMD lanes) against the
//! library-built ones, and the check of the emitted sample that reuses the
//! plan's own solve against solving it again.

mod common;

use common::{data_dir, Rng};
use sgp_core::cue_backup::{
    axes_sample, axes_sample_lanes, clear, emitted_clear, Backup, Inputs, States, MAX_TAIL_SOLVES,
};
use sgp_core::cue_envelope::HeadFrame;
use sgp_core::cue_mpc::AxisBounds;
use sgp_core::cue_tail::{clear_limits, clear_limits_with, Bends, TailWorkspace};
use sgp_core::cueing::CueWorkspace;
use sgp_core::lanes::Simd;
use sgp_core::limits;
use sgp_core::platform_file::parse_platform;
use sgp_core::rotation::RpyTrig;
use sgp_core::substructure;
use sgp_core::trajectory::Sample;
use sgp_core::window::LANES;
use sgp_core::workspace::Workspace;
use sgp_core::Platform;

/// What the one-by-one check found.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Found {
    Clear,
    Broken,
    TooLong,
}

/// The check one sample at a time: the plan's sample (built as the step
/// emits it, `axes_sample`), then from the next state every `stride`-th
/// sample of the brake law (built as the tail builds them,
/// `axes_sample_lanes`) until the safe set (or rest, whose held pose is
/// solved), at most MAX_TAIL_SOLVES of them.
fn one_by_one(b: &Backup, model: &Platform, ws: &mut Workspace, frame: &HeadFrame, s: &States, u: &Inputs) -> Found {
    // `limits::check` itself (`clear` decides by `clear_limits`).
    let solved_broken = |ws: &mut Workspace, s: Sample| {
        !(substructure::solve(model, ws, &s).is_ok() && limits::check(model, &s.x, ws.solution()).is_clear())
    };
    let broken =
        |ws: &mut Workspace, st: &States, u: &Inputs| solved_broken(ws, axes_sample_lanes(frame, 0.0, st, u).0);
    if solved_broken(ws, axes_sample(frame, 0.0, s, u)) {
        return Found::Broken;
    }
    let mut st = b.advance(s, u);
    let (mut solves, mut k) = (0, 0usize);
    loop {
        if b.in_safe(&st) {
            return Found::Clear;
        }
        if st.iter().all(|a| a[1].abs() <= 1e-12 && a[3].abs() <= 1e-12) {
            return if broken(ws, &st, &[[0.0; 2]; 4]) { Found::Broken } else { Found::Clear };
        }
        let ub = b.brake(&st);
        if k % b.stride == 0 {
            if solves == MAX_TAIL_SOLVES {
                return Found::TooLong;
            }
            if broken(ws, &st, &ub) {
                return Found::Broken;
            }
            solves += 1;
        }
        st = b.advance(&st, &ub);
        k += 1;
    }
}

#[test]
fn the_check_solved_together_answers_as_the_one_by_one_check() {
    let platforms = [("tsai2000", [-1.5, 0.0, 1.0, 0.0, 0.0, 0.0]), ("desk6", [0.0, 0.0, 0.21, 0.0, 0.0, 0.0])];
    let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
    let mut seen = [0usize; 3];
    for (name, pose) in platforms {
        let text = std::fs::read_to_string(data_dir().join(format!("{name}_limits.toml"))).unwrap();
        let model = parse_platform(&format!("{text}\n[home]\npose = {pose:?}\n"), name).unwrap();
        let cue = *model.cueing();
        let cws = CueWorkspace::new(&model, &cue, 0.001).unwrap();
        let frame = HeadFrame::new(cws.neutral(), cue.head);
        let real = cws.backup().unwrap().clone();
        // The same with a twentieth of the reach's accelerations: long tails.
        let slow = |b: &AxisBounds| AxisBounds { a: b.a / 20.0, tilt_acc: b.tilt_acc / 20.0, ..*b };
        let slow = Backup::new(real.safe, std::array::from_fn(|i| slow(&real.reach[i])), real.dt);
        let (mut tw, mut ws) = (TailWorkspace::new(&model), Workspace::new(&model));
        for backup in [&real, &slow] {
            for case in 0..400 {
                // States up to 1.3 times the reach, inputs within its accelerations.
                let r = &backup.reach;
                let k = 1.3 * (0.5 + 0.5 * rng.next());
                let s: States =
                    std::array::from_fn(|i| [r[i].p, r[i].v, r[i].tilt, r[i].tilt_rate].map(|m| k * m * rng.next()));
                let u: Inputs = std::array::from_fn(|i| [r[i].a * rng.next(), r[i].tilt_acc * rng.next()]);
                let want = one_by_one(backup, &model, &mut ws, &frame, &s, &u);
                let got = backup.verified(&model, &mut tw, &frame, &s, &u);
                assert_eq!(got, want == Found::Clear, "{name} case {case}: {want:?}, states {s:?}, inputs {u:?}");
                seen[want as usize] += 1;
            }
        }
    }
    assert!(seen.iter().all(|&n| n > 20), "clear, broken, too long: {seen:?}");
}

/// Every bit of a sample (t, x, x', x''), so that -0 and 0 differ.
fn bits(s: &Sample) -> Vec<u64> {
    std::iter::once(s.t).chain(s.x).chain(s.xd).chain(s.xdd).map(f64::to_bits).collect()
}

#[test]
fn the_walk_builds_give_the_same_samples() {
    // The AVX2 walk (the brake law on every lane, clamped by max and min)
    // against the portable one, state by state as `Backup::brake` and
    // `Backup::advance` make them: the same samples to the bit, on states
    // in and beyond the reach with some rates exactly zero (either sign),
    // at the saturation's edge and tiny, at 1 kHz and 50 Hz.
    let mut rng = Rng(0x2545_f491_4f6c_dd1d);
    let mut seen = [0usize; 3];
    for (name, pose) in [("tsai2000", [-1.5, 0.0, 1.0, 0.0, 0.0, 0.0]), ("desk6", [0.0, 0.0, 0.21, 0.0, 0.0, 0.0])] {
        let text = std::fs::read_to_string(data_dir().join(format!("{name}_limits.toml"))).unwrap();
        let model = parse_platform(&format!("{text}\n[home]\npose = {pose:?}\n"), name).unwrap();
        let cue = *model.cueing();
        for dt in [0.001, 0.02] {
            let cws = CueWorkspace::new(&model, &cue, dt).unwrap();
            let frame = HeadFrame::new(cws.neutral(), cue.head);
            let real = cws.backup().unwrap().clone();
            // And with a twentieth of the reach's accelerations: long tails.
            let slow = |b: &AxisBounds| AxisBounds { a: b.a / 20.0, tilt_acc: b.tilt_acc / 20.0, ..*b };
            let slow = Backup::new(real.safe, std::array::from_fn(|i| slow(&real.reach[i])), real.dt);
            let (mut tw, mut tw2) = (TailWorkspace::new(&model), TailWorkspace::new(&model));
            for case in 0..300 {
                let backup = if case % 2 == 0 { &real } else { &slow };
                let (portable, avx2) = (backup.clone().with_simd(Simd::Portable), backup.clone().with_simd(Simd::Avx2));
                let r = &portable.reach;
                let k = 1.3 * (0.5 + 0.5 * rng.next());
                let mut s: States =
                    std::array::from_fn(|i| [r[i].p, r[i].v, r[i].tilt, r[i].tilt_rate].map(|m| k * m * rng.next()));
                for (i, a) in s.iter_mut().enumerate() {
                    for j in [1, 3] {
                        let acc = if j == 1 { r[i].a } else { r[i].tilt_acc };
                        match (case + i + j) % 7 {
                            0 => a[j] = 0.0,
                            1 => a[j] = -0.0,
                            2 => a[j] = acc * dt * (1.0 + 4.0 * f64::EPSILON) * rng.next().signum(),
                            3 => a[j] = acc * dt * rng.next(),
                            4 => a[j] *= 1e-14,
                            _ => {}
                        }
                    }
                }
                let u: Inputs = std::array::from_fn(|i| [r[i].a * rng.next(), r[i].tilt_acc * rng.next()]);
                let want = portable.tail(&frame, &mut tw, &s, &u);
                let got = avx2.tail(&frame, &mut tw2, &s, &u);
                assert_eq!(got, want, "{name} {dt} case {case}");
                let (a, b): (Vec<_>, Vec<_>) =
                    (tw.samples().iter().map(bits).collect(), tw2.samples().iter().map(bits).collect());
                assert_eq!(a, b, "{name} {dt} case {case}: states {s:?}, inputs {u:?}");
                seen[if !want {
                    0
                } else if tw.len() <= 2 {
                    1
                } else {
                    2
                }] += 1;
            }
        }
    }
    // Too long, ended within a few samples, ended after more.
    assert!(seen.iter().all(|&n| n > 20), "{seen:?}");
}

#[test]
fn the_tails_limits_check_is_the_limits_check() {
    let mut rng = Rng(0x5851_f42d_4c95_7f2d);
    let (mut clear_seen, mut broken_seen) = (0, 0);
    for (name, pose) in [("tsai2000", [-1.5, 0.0, 1.0, 0.0, 0.0, 0.0]), ("desk6", [0.0, 0.0, 0.21, 0.0, 0.0, 0.0])] {
        let text = std::fs::read_to_string(data_dir().join(format!("{name}_limits.toml"))).unwrap();
        let model = parse_platform(&text, name).unwrap();
        let mut ws = Workspace::new(&model);
        let lim = *model.limits().unwrap();
        for case in 0..150 {
            // Poses about the neutral one (up to 0.3 m or rad), moving.
            let mut r = |k: f64| k * rng.next();
            let x: [f64; 6] = std::array::from_fn(|i| pose[i] + r(0.3));
            let s = Sample { t: 0.0, x, xd: [0.0; 6].map(|_| r(1.0)), xdd: [0.0; 6].map(|_| r(20.0)) };
            if substructure::solve(&model, &mut ws, &s).is_err() {
                continue;
            }
            let sol = *ws.solution();
            let m = limits::measure(&model, Some(&lim), &x);
            // The file's limits, then each geometric limit at this pose's
            // own worst value, a hair either side and exactly, and 10 % either side.
            let mut models = vec![model.clone()];
            for k in [0.9, 1.0 - 1e-12, 1.0, 1.0 + 1e-12, 1.1] {
                let worst = |v: &[f64; 6], most: bool| {
                    v.iter()
                        .copied()
                        .fold(if most { 0.0 } else { f64::INFINITY }, if most { f64::max } else { f64::min })
                };
                let mut spec = model.spec();
                let l = spec.limits.as_mut().unwrap();
                (l.force_max, l.force, l.speed_max) = (None, None, None);
                match case % 3 {
                    0 => l.universal_joint_max = Some(worst(&m.universal_bend, true) * k),
                    1 => l.spherical_joint_max = Some(worst(&m.spherical_bend, true) * k),
                    _ => l.limb_distance_min = Some(worst(&m.neighbour_distance, false) * k),
                }
                models.push(sgp_core::Platform::new(&spec).unwrap());
            }
            for (which, mk) in models.iter().enumerate() {
                let want = limits::check(mk, &x, &sol).is_clear();
                assert_eq!(
                    clear_limits(mk, &Bends::new(mk), &x, &sol),
                    want,
                    "{name} case {case}, limits {which}: {x:?}"
                );
                // The portable build (no AVX2) too.
                let portable = clear_limits_with(Simd::Portable, mk, &Bends::new(mk), &x, &sol);
                assert_eq!(portable, want, "{name} case {case}, limits {which}, portable: {x:?}");
                if want {
                    clear_seen += 1;
                } else {
                    broken_seen += 1;
                }
            }
        }
    }
    assert!(clear_seen > 50 && broken_seen > 50, "clear {clear_seen}, broken {broken_seen}");
}

/// The two reference platforms with their test limits about the cueing
/// tests' neutral poses.
fn limited_platforms() -> Vec<(&'static str, Platform)> {
    let platforms = [("tsai2000", [-1.5, 0.0, 1.0, 0.0, 0.0, 0.0]), ("desk6", [0.0, 0.0, 0.21, 0.0, 0.0, 0.0])];
    platforms
        .into_iter()
        .map(|(name, pose)| {
            let text = std::fs::read_to_string(data_dir().join(format!("{name}_limits.toml"))).unwrap();
            (name, parse_platform(&format!("{text}\n[home]\npose = {pose:?}\n"), name).unwrap())
        })
        .collect()
}

/// Random axes' states up to 1.3 times the reach of `b` and inputs within
/// its accelerations.
fn random_plan(rng: &mut Rng, b: &Backup) -> (States, Inputs) {
    let r = &b.reach;
    let k = 1.3 * (0.5 + 0.5 * rng.next());
    let s: States = std::array::from_fn(|i| [r[i].p, r[i].v, r[i].tilt, r[i].tilt_rate].map(|m| k * m * rng.next()));
    let u: Inputs = std::array::from_fn(|i| [r[i].a * rng.next(), r[i].tilt_acc * rng.next()]);
    (s, u)
}

#[test]
fn the_tails_samples_are_the_library_ones_to_rounding() {
    // `axes_sample_lanes` (the brake tail's samples: sines and cosines by
    // `sincos::sin_cos3`, whose builds give the same bits: its own tests)
    // against `axes_sample` (the library's, as every emitted sample): the
    // angles, their rates and accelerations the same bits (no trigonometry
    // in them), the translations within the rounding of one unit in the
    // last place of a sine or cosine carried through the lever arm of the
    // head point; and the rotation given with it `RpyTrig::new_lanes` of its
    // angles to the bit (what the limits check would compute).
    let mut rng = Rng(0x4f1b_bcdc_bfa5_3e0b);
    let (mut worst, mut differing) = (0.0f64, 0);
    for (name, model) in limited_platforms() {
        let cue = *model.cueing();
        let cws = CueWorkspace::new(&model, &cue, 0.001).unwrap();
        let frame = HeadFrame::new(cws.neutral(), cue.head);
        let b = cws.backup().unwrap();
        for case in 0..2000 {
            let (st, u) = random_plan(&mut rng, b);
            let want = axes_sample(&frame, 0.25, &st, &u);
            let (got, rot) = axes_sample_lanes(&frame, 0.25, &st, &u);
            let angles =
                |s: &Sample| [&s.x[3..], &s.xd[3..], &s.xdd[3..]].concat().iter().map(|v| v.to_bits()).collect();
            let (ga, wa): (Vec<u64>, Vec<u64>) = (angles(&got), angles(&want));
            assert_eq!((got.t, ga), (want.t, wa), "{name} case {case}");
            let trig = RpyTrig::new_lanes(&nalgebra::Vector3::new(got.x[3], got.x[4], got.x[5])).matrix();
            assert_eq!(rot.map(f64::to_bits), trig.map(f64::to_bits), "{name} case {case}");
            // Each translation's rounding is an ulp of a sine or cosine
            // (1.1e-16) times the terms it enters: the head's arm (m),
            // times the rates and their squares, the accelerations.
            let arm = cue.head.iter().map(|v| v.abs()).sum::<f64>();
            let w = want.xd[3..].iter().map(|v| v.abs()).sum::<f64>();
            let al = want.xdd[3..].iter().map(|v| v.abs()).sum::<f64>();
            for (g, wv, scale) in [
                (&got.x, &want.x, 1.0 + arm),
                (&got.xd, &want.xd, 1.0 + arm * w),
                (&got.xdd, &want.xdd, 1.0 + arm * (al + w * w)),
            ] {
                for k in 0..3 {
                    let d = (g[k] - wv[k]).abs() / (scale * f64::EPSILON);
                    assert!(d <= 8.0, "{name} case {case}: {k} {} vs {} ({d} eps)", g[k], wv[k]);
                    worst = worst.max(d);
                    differing += usize::from(g[k] != wv[k]);
                }
            }
        }
    }
    println!("worst {worst:.2} eps (scaled), {differing} components differing");
}

#[test]
fn the_emitted_check_reusing_the_plans_solve_answers_as_solving_it() {
    // `emitted_clear` (the breach check of the step's sample, reusing the
    // tail check's solve of the plan's own sample on the tightened model)
    // against `clear` (solving it again on the model checked): the same
    // answer on random plans of both platforms, for the model itself and
    // for a model stricter than the tightened one (stroke, forces, speed,
    // bends, distance: the reused solution then fails by its stroke or its
    // limits), and for a sample other than the plan's (solved). And the
    // tightened model's solution is the model's to the bit.
    let mut rng = Rng(0x3c6e_f372_fe94_f82b);
    let mut seen = [0usize; 4];
    for (name, model) in limited_platforms() {
        let cue = *model.cueing();
        let cws = CueWorkspace::new(&model, &cue, 0.001).unwrap();
        let frame = HeadFrame::new(cws.neutral(), cue.head);
        let b = cws.backup().unwrap();
        // Stroke and limits shrunk by `k` of their half widths (as the cueing tightens).
        let shrunk = |k: f64| {
            let mut spec = model.spec();
            spec.home = None;
            spec.cueing = None;
            let narrow = |[lo, hi]: [f64; 2]| [lo + k * (hi - lo) / 2.0, hi - k * (hi - lo) / 2.0];
            spec.stroke = spec.stroke.map(narrow);
            let l = spec.limits.as_mut().unwrap();
            l.force = l.force.map(narrow);
            l.speed_max = l.speed_max.map(|v| v * (1.0 - k));
            l.universal_joint_max = l.universal_joint_max.map(|v| v * (1.0 - k / 10.0));
            l.spherical_joint_max = l.spherical_joint_max.map(|v| v * (1.0 - k / 10.0));
            l.limb_distance_min = l.limb_distance_min.map(|v| v * (1.0 + k / 10.0));
            Platform::new(&spec).unwrap()
        };
        let (tight, strict) = (shrunk(cue.margin), shrunk(cue.margin + 0.1));
        let mut tw = TailWorkspace::new(&tight);
        let (mut ws, mut wt) = (Workspace::new(&model), Workspace::new(&tight));
        for case in 0..1500 {
            let (st, u) = random_plan(&mut rng, b);
            let s = axes_sample(&frame, 0.0, &st, &u);
            if substructure::solve(&tight, &mut wt, &s).is_ok() {
                substructure::solve(&model, &mut ws, &s).unwrap();
                let (a, c) = (ws.solution(), wt.solution());
                let bits = |x: &sgp_core::Solution| {
                    [&x.tau[..], &x.lambda, &x.d, &x.d_dot, &[x.condition]]
                        .concat()
                        .iter()
                        .map(|v| v.to_bits())
                        .collect::<Vec<_>>()
                };
                assert_eq!(bits(a), bits(c), "{name} case {case}");
            }
            // The plan's sample first, then up to three of another plan's
            // (the first is recorded when clear, whatever those after it).
            tw.clear();
            tw.push(s);
            let (st2, u2) = random_plan(&mut rng, b);
            for _ in 0..case % 4 {
                let (s2, rot) = axes_sample_lanes(&frame, 0.0, &st2, &u2);
                tw.push_rotated(s2, rot);
            }
            let all = tw.all_clear(&tight);
            let reused = clear(&tight, &mut wt, &s);
            assert_eq!(tw.first_clear().is_some(), reused, "{name} case {case}");
            assert!(reused || !all, "{name} case {case}");
            // The step's sample is the plan's at time t (the tail's at 0).
            let emitted = Sample { t: 0.5, ..s };
            let other = axes_sample(&frame, 0.0, &st, &[[0.0; 2]; 4]);
            for (which, m) in [&model, &strict].into_iter().enumerate() {
                for e in [emitted, other] {
                    let want = clear(m, &mut ws, &e);
                    assert_eq!(
                        emitted_clear(m, &Bends::new(m), &mut ws, &tw, &e),
                        want,
                        "{name} case {case}, model {which}"
                    );
                    if reused && e == emitted {
                        seen[2 * which + usize::from(want)] += 1;
                    }
                }
            }
        }
    }
    println!("{seen:?}");
    // Reused: the model broken (never: it is wider), clear; the strict one broken, clear.
    assert!(seen[0] == 0 && seen[1] > 100 && seen[2] > 50 && seen[3] > 50, "{seen:?}");
}

#[test]
fn the_check_as_walked_stops_at_the_first_failing_chunk() {
    // `Backup::verified` checks each chunk of the tail's samples as soon as
    // the walk has collected it: the same answer as collecting the whole
    // tail (`Backup::tail`) and checking it all (`TailWorkspace::all_clear`),
    // the samples it collected the first ones of the tail to the bit, and
    // a plan refused by a sample walked no further than the chunk of the
    // first failing sample (the chunks: the plan's sample and seven of the
    // tail, then eight at a time), a clear one to its end.
    let mut seen = [0usize; 3];
    let mut rng = Rng(0x1405_7b7e_f767_814f);
    for (name, model) in limited_platforms() {
        let (frame, real, slow) = head_and_backups(&model);
        let (mut tw, mut all) = (TailWorkspace::new(&model), TailWorkspace::new(&model));
        let mut ws = Workspace::new(&model);
        for (case, backup) in (0..600).map(|c| (c, if c % 3 == 0 { &slow } else { &real })) {
            let (s, u) = random_plan(&mut rng, backup);
            let got = backup.verified(&model, &mut tw, &frame, &s, &u);
            let walked = backup.tail(&frame, &mut all, &s, &u);
            let want = walked && all.clone().all_clear(&model);
            assert_eq!(got, want, "{name} case {case}");
            let (a, b): (Vec<_>, Vec<_>) =
                (tw.samples().iter().map(bits).collect(), all.samples().iter().map(bits).collect());
            assert_eq!(a, b[..a.len()], "{name} case {case}");
            let first_failing = all.samples().iter().position(|x| !clear(&model, &mut ws, x));
            match (walked, first_failing) {
                (true, Some(k)) => {
                    let end = ((k / LANES + 1) * LANES).min(all.len());
                    assert_eq!(tw.len(), end, "{name} case {case}: the first failing sample {k} of {}", all.len());
                    seen[usize::from(end < all.len())] += 1;
                }
                (true, None) => assert_eq!(tw.len(), all.len(), "{name} case {case}"),
                (false, _) => seen[2] += 1,
            }
        }
    }
    // Refused by the last chunk, by an earlier one (stopped early), too long.
    assert!(seen.iter().all(|&n| n > 20), "{seen:?}");
}

/// The head frame of `model`'s cueing at 1 kHz, its backup, and the same
/// with a twentieth of the reach's accelerations (long tails).
fn head_and_backups(model: &Platform) -> (HeadFrame, Backup, Backup) {
    let cue = *model.cueing();
    let cws = CueWorkspace::new(model, &cue, 0.001).unwrap();
    let real = cws.backup().unwrap().clone();
    let slow = |b: &AxisBounds| AxisBounds { a: b.a / 20.0, tilt_acc: b.tilt_acc / 20.0, ..*b };
    let slow = Backup::new(real.safe, std::array::from_fn(|i| slow(&real.reach[i])), real.dt);
    (HeadFrame::new(cws.neutral(), cue.head), real, slow)
}
