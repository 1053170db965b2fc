//! The window solver against the single solve, sample by sample and bit for
//! bit: every reference trajectory in windows of several sizes, windows
//! mixing good samples with every kind of bad one (at every lane of a
//! chunk), random windows, and no allocation.

mod common;

use std::f64::consts::FRAC_PI_2;

use common::{assert_coverage, garbage_row, home, is_special, limb_vectors, platform, reach, trajectory, CASES};
use proptest::prelude::*;
use sgp_core::alloc_count::{counts, CountingAllocator};
use sgp_core::window::{solve_window, Simd, WindowTooLong, WindowWorkspace, LANES, WINDOW_MAX};
use sgp_core::{substructure, Platform, Sample, Solution, SolveError, Status, Workspace};

/// sgp's counting allocator: `counts().ours` counts this thread's.
#[global_allocator]
static GLOBAL: CountingAllocator = CountingAllocator;

/// Equal bits; a NaN detail equals any NaN (the payload of a NaN is not
/// something the solve promises).
fn same(a: f64, b: f64) -> bool {
    a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan())
}

fn same_all(a: &[f64], b: &[f64]) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits())
}

fn same_solution(a: &Solution, b: &Solution) -> bool {
    same_all(&a.tau, &b.tau)
        && same_all(&a.lambda, &b.lambda)
        && same_all(&a.d, &b.d)
        && same_all(&a.d_dot, &b.d_dot)
        && a.condition.to_bits() == b.condition.to_bits()
}

fn same_error(a: &SolveError, b: &SolveError) -> bool {
    use SolveError::*;
    match (a, b) {
        (NonFiniteInput { field: f }, NonFiniteInput { field: g }) => f == g,
        (LimbTooShort { limb: i, length: x }, LimbTooShort { limb: j, length: y }) => i == j && same(*x, *y),
        (
            OutOfStroke { limb: i, length: x, min: a0, max: a1 },
            OutOfStroke { limb: j, length: y, min: b0, max: b1 },
        ) => i == j && same(*x, *y) && same(*a0, *b0) && same(*a1, *b1),
        (LimbVertical { limb: i, tilt: x }, LimbVertical { limb: j, tilt: y }) => i == j && same(*x, *y),
        (SingularPose { condition: x }, SingularPose { condition: y }) => same(*x, *y),
        (PitchSingular { pitch: x }, PitchSingular { pitch: y }) => same(*x, *y),
        (NonFiniteResult, NonFiniteResult) => true,
        _ => false,
    }
}

/// Every build of the lane loops this CPU runs (the portable one always).
fn builds() -> Vec<Simd> {
    Simd::ALL.into_iter().filter(|s| s.available()).collect()
}

/// Solves `window` by single solves and by `solve_window` with every build
/// ([`builds`]) and checks every sample's outcome; returns the single
/// solves' outcomes.
fn check_window(
    model: &Platform,
    wws: &mut WindowWorkspace,
    window: &[Sample],
) -> Result<Vec<Result<Solution, SolveError>>, String> {
    let mut singles = Vec::new();
    for simd in builds() {
        assert!(wws.set_simd(simd));
        singles = check_build(model, wws, window).map_err(|e| format!("{}: {e}", simd.name()))?;
    }
    Ok(singles)
}

fn check_build(
    model: &Platform,
    wws: &mut WindowWorkspace,
    window: &[Sample],
) -> Result<Vec<Result<Solution, SolveError>>, String> {
    let mut ws = Workspace::new(model);
    let solved = solve_window(model, wws, window).map_err(|e| e.to_string())?;
    if wws.len() != window.len() || wws.outcomes().len() != window.len() {
        return Err(format!("window of {} reports {} outcomes", window.len(), wws.len()));
    }
    let mut singles = Vec::with_capacity(window.len());
    for (j, s) in window.iter().enumerate() {
        let single = substructure::solve(model, &mut ws, s).map(|()| *ws.solution());
        let ok = match (&single, wws.outcome(j)) {
            (Ok(a), Ok(b)) => same_solution(a, b),
            (Err(a), Err(b)) => same_error(a, b),
            _ => false,
        };
        if !ok {
            return Err(format!(
                "sample {j} of a window of {}: single {:?}, window {:?} (sample {s:?})",
                window.len(),
                single,
                wws.outcome(j)
            ));
        }
        singles.push(single);
    }
    let want = singles.iter().filter(|o| o.is_ok()).count();
    if solved != want {
        return Err(format!("solve_window says {solved} solved, the single solves {want}"));
    }
    Ok(singles)
}

#[test]
fn builds_are_detected() {
    let all = builds();
    println!("builds on this CPU: {:?}; a workspace runs {:?}", all, Simd::detect());
    assert_eq!(all[0], Simd::Portable);
    let want = if Simd::Avx2.available() { Simd::Avx2 } else { Simd::Portable };
    assert_eq!(WindowWorkspace::new(&platform("tsai2000")).simd(), want);
    let mut wws = WindowWorkspace::new(&platform("tsai2000"));
    for s in Simd::ALL {
        assert_eq!(wws.set_simd(s), s.available());
    }
}

#[test]
fn every_reference_sample_is_bit_identical_in_every_window_size() {
    for (case, plat) in CASES {
        let model = platform(plat);
        let samples = trajectory(case);
        let mut wws = WindowWorkspace::new(&model);
        for size in [1, 3, 8, 31, 32, 64] {
            let mut solved = 0;
            for window in samples.chunks(size) {
                let singles = check_window(&model, &mut wws, window).unwrap_or_else(|e| panic!("{case}: {e}"));
                solved += singles.iter().filter(|o| o.is_ok()).count();
            }
            // The reference trajectories solve everywhere: the equality is
            // on solutions, not on statuses.
            assert_eq!(solved, samples.len(), "{case}, windows of {size}");
        }
    }
}

/// `model` with a stroke 2 % wider on each side than the limb lengths of
/// trajectory `case` (so that it solves everywhere and a pose far from it
/// is out of stroke).
fn with_stroke(model: &Platform, case: &str) -> Platform {
    let (mut lo, mut hi) = (f64::INFINITY, 0.0f64);
    for s in trajectory(case) {
        for v in limb_vectors(model, &s.x) {
            (lo, hi) = (lo.min(v.norm()), hi.max(v.norm()));
        }
    }
    let mut spec = model.spec();
    spec.stroke = Some([0.98 * lo, 1.02 * hi]);
    Platform::new(&spec).unwrap()
}

/// Bad samples of every kind for `model` (`plat`'s home), with the status
/// each gets; `stroked`: the model has a stroke that the last one leaves.
fn bad_samples(model: &Platform, plat: &str, stroked: bool) -> Vec<(Sample, Status)> {
    let rest = Sample::at_rest(0.0, home(plat));
    let mut bad = Vec::new();
    let mut non_finite = |f: &dyn Fn(&mut Sample)| {
        let mut s = rest;
        f(&mut s);
        bad.push((s, Status::NonFiniteInput));
    };
    non_finite(&|s| s.t = f64::NAN);
    for k in [0, 2, 4, 5] {
        non_finite(&|s| s.x[k] = f64::NAN);
        non_finite(&|s| s.xd[k] = f64::INFINITY);
        non_finite(&|s| s.xdd[k] = f64::NEG_INFINITY);
    }
    // B_1 on A_1: a limb of zero length.
    let p = model.base_joint(0) - model.platform_joint(0);
    bad.push((Sample::at_rest(0.0, [p.x, p.y, p.z, 0.0, 0.0, 0.0]), Status::LimbTooShort));
    // B_3 straight above A_3.
    let p = model.base_joint(2) + nalgebra::Vector3::new(0.0, 0.0, 0.2) - model.platform_joint(2);
    // (With a stroke, its other limbs leave the stroke first.)
    let vertical = if stroked { Status::OutOfStroke } else { Status::LimbVertical };
    bad.push((Sample::at_rest(0.0, [p.x, p.y, p.z, 0.0, 0.0, 0.0]), vertical));
    let mut x = home(plat);
    x[4] = FRAC_PI_2;
    bad.push((Sample::at_rest(0.0, x), Status::PitchSingular));
    let mut x = home(plat);
    x[4] = -FRAC_PI_2 + 0.5e-3;
    bad.push((Sample::at_rest(0.0, x), Status::PitchSingular));
    let mut s = rest;
    s.xd[0] = 1e200; // finite, but its square overflows
    bad.push((s, Status::NonFiniteResult));
    if plat == "tsai2000" {
        // Every limb horizontal (exactly singular), then just off it (finite
        // condition, still refused).
        let mut x = home(plat);
        x[2] = 0.4;
        bad.push((Sample::at_rest(0.0, x), Status::SingularPose));
        x[2] = 0.4 + 1e-7;
        bad.push((Sample::at_rest(0.0, x), Status::SingularPose));
    }
    if stroked {
        let mut x = home(plat);
        x[2] *= 3.0; // every limb far too long
        bad.push((Sample::at_rest(0.0, x), Status::OutOfStroke));
        let mut x = home(plat);
        x[2] *= 0.3; // too short
        bad.push((Sample::at_rest(0.0, x), Status::OutOfStroke));
    }
    bad
}

#[test]
fn bad_samples_get_their_own_status_and_leave_the_others_alone() {
    let tsai = platform("tsai2000");
    let desk = platform("desk6");
    let desk_stroked = with_stroke(&desk, "p1");
    let setups =
        [(&tsai, "tsai2000", "case1", false), (&desk, "desk6", "p1", false), (&desk_stroked, "desk6", "p1", true)];
    for (model, plat, case, stroked) in setups {
        let bad = bad_samples(model, plat, stroked);
        let mut wws = WindowWorkspace::new(model);
        let mut seen = std::collections::BTreeSet::new();
        // Windows of 2 LANES + 2 (two full chunks, then a last one of 2 that
        // the single solve takes) and 2 LANES + 6 (a last chunk by lane with
        // two empty lanes), the bad sample at every place in them.
        for extra in [1, 5] {
            let good: Vec<Sample> = trajectory(case).into_iter().take(2 * LANES + extra).collect();
            for (b, status) in &bad {
                for at in 0..=good.len() {
                    let mut window = good.clone();
                    window.insert(at, *b);
                    let singles = check_window(model, &mut wws, &window).unwrap_or_else(|e| panic!("{plat}: {e}"));
                    for (j, o) in singles.iter().enumerate() {
                        if j == at {
                            let e = o.as_ref().expect_err("a bad sample solved");
                            assert_eq!(e.status(), *status, "{plat}: {e}");
                            seen.insert(e.status());
                        } else {
                            assert!(o.is_ok(), "{plat}: good sample {j} failed: {o:?}");
                        }
                    }
                }
            }
        }
        let good = trajectory(case);
        // A window of nothing but bad samples, then of bad and good mixed.
        let all_bad: Vec<Sample> = bad.iter().map(|(s, _)| *s).collect();
        for window in all_bad.chunks(7) {
            check_window(model, &mut wws, window).unwrap();
        }
        let mixed: Vec<Sample> = all_bad.iter().zip(&good).flat_map(|(b, g)| [*b, *g, *g]).collect();
        check_window(model, &mut wws, &mixed[..mixed.len().min(WINDOW_MAX)]).unwrap();
        println!("{plat} (stroke: {stroked}): statuses seen {seen:?}");
    }
}

#[test]
fn window_lengths_and_reuse() {
    let model = platform("tsai2000");
    let samples = trajectory("case3");
    let mut wws = WindowWorkspace::new(&model);
    assert!(wws.is_empty());
    // Every length 0..=WINDOW_MAX, the same workspace from long to short.
    for len in (0..=WINDOW_MAX).rev() {
        check_window(&model, &mut wws, &samples[len..2 * len]).unwrap();
        assert_eq!(wws.len(), len);
    }
    assert_eq!(solve_window(&model, &mut wws, &[]), Ok(0));
    assert!(wws.is_empty());
    let too_long = &samples[..WINDOW_MAX + 1];
    assert_eq!(solve_window(&model, &mut wws, too_long), Err(WindowTooLong { len: WINDOW_MAX + 1, max: WINDOW_MAX }));
}

/// A row in the physical ranges of [`garbage_row`], without special values.
fn clean_row(plat: &'static str) -> impl Strategy<Value = [f64; 19]> {
    let (h, r) = (home(plat), reach(plat));
    (
        0.0..10.0f64,
        proptest::array::uniform6(-1.5..1.5f64),
        proptest::array::uniform6(-10.0..10.0f64),
        proptest::array::uniform6(-100.0..100.0f64),
    )
        .prop_map(move |(t, x, xd, xdd)| {
            let mut row = [0.0; 19];
            row[0] = t;
            for k in 0..6 {
                row[1 + k] = h[k] + x[k] * r[k];
                row[7 + k] = xd[k] * r[k];
                row[13 + k] = xdd[k] * r[k];
            }
            row
        })
}

/// A random window on one of the platforms (desk6 with or without a
/// stroke, tsai2000): 1..=WINDOW_MAX rows, each a garbage row (one
/// special value in ten numbers) or a clean one.
fn random_window() -> impl Strategy<Value = (usize, Vec<[f64; 19]>)> {
    (0..3usize).prop_flat_map(|which| {
        let plat = if which == 0 { "tsai2000" } else { "desk6" };
        let row = prop_oneof![1 => garbage_row(plat), 1 => clean_row(plat)];
        proptest::collection::vec(row, 1..=WINDOW_MAX).prop_map(move |rows| (which, rows))
    })
}

#[test]
fn random_windows_are_bit_identical() {
    use std::sync::atomic::{AtomicUsize, Ordering::Relaxed};
    let desk = platform("desk6");
    let models = [platform("tsai2000"), with_stroke(&desk, "p1"), desk];
    let (total, reached, solved, specials) =
        (AtomicUsize::new(0), AtomicUsize::new(0), AtomicUsize::new(0), AtomicUsize::new(0));
    let mut runner = proptest::test_runner::TestRunner::new(ProptestConfig { cases: 256, ..ProptestConfig::default() });
    runner
        .run(&random_window(), |(which, rows)| {
            let model = &models[which];
            let window: Vec<Sample> = rows.iter().map(Sample::from_row).collect();
            let mut wws = WindowWorkspace::new(model);
            let singles = check_window(model, &mut wws, &window).map_err(TestCaseError::fail)?;
            total.fetch_add(window.len(), Relaxed);
            specials.fetch_add(rows.iter().filter(|r| r.iter().any(|v| is_special(*v))).count(), Relaxed);
            for o in &singles {
                reached.fetch_add(usize::from(!matches!(o, Err(SolveError::NonFiniteInput { .. }))), Relaxed);
                solved.fetch_add(usize::from(o.is_ok()), Relaxed);
            }
            Ok(())
        })
        .unwrap();
    let (n, sp) = (total.into_inner(), specials.into_inner());
    println!("random windows: {n} samples, {sp} with a special value");
    // About half the rows are clean and most of those solve; a quarter of
    // the garbage rows have no special value.
    assert_coverage("random windows", n, reached.into_inner(), solved.into_inner(), (0.5, 0.3));
}

#[test]
fn solving_windows_allocates_nothing() {
    let tsai = platform("tsai2000");
    let desk = with_stroke(&platform("desk6"), "p1");
    for (model, plat, case) in [(&tsai, "tsai2000", "case2"), (&desk, "desk6", "p1")] {
        let mut samples = trajectory(case);
        // Bad samples too: their path must not allocate either.
        let bad: Vec<Sample> = bad_samples(model, plat, plat == "desk6").into_iter().map(|(s, _)| s).collect();
        for (k, b) in bad.iter().enumerate() {
            samples.insert((7 * k) % samples.len(), *b);
        }
        let mut wws = WindowWorkspace::new(model);
        let simds = builds();
        let before = counts().ours;
        let mut solved = 0;
        for &simd in &simds {
            assert!(wws.set_simd(simd));
            for size in [1, 3, 8, 31, 32, 64] {
                for window in samples.chunks(size) {
                    solved += solve_window(model, &mut wws, window).unwrap();
                }
            }
        }
        let after = counts().ours;
        assert!(solved >= simds.len() * 6 * (samples.len() - bad.len()), "{case}: {solved} solved");
        assert_eq!(after - before, 0, "{case}: {} allocations", after - before);
    }
    // The counter does count: building a window workspace allocates.
    let before = counts().ours;
    let _wws = WindowWorkspace::new(&tsai);
    assert!(counts().ours > before);
}

/// A bad sample of `bad_samples` moved at random: its position and rates
/// shifted by up to `wobble` of the reach (small enough that it keeps its
/// status; the status is checked against the window and the builds, not
/// assumed).
fn wobbled(plat: &'static str, s: &Sample, offsets: &[f64; 18], wobble: f64) -> Sample {
    let r = reach(plat);
    let mut s = *s;
    for k in 0..6 {
        let (dx, dv, da) = (offsets[k], offsets[6 + k], offsets[12 + k]);
        // Leave special values (NaN, infinities, 1e200) as they are.
        if s.x[k].is_finite() && s.x[k].abs() < 1e3 {
            s.x[k] += wobble * dx * r[k];
        }
        if s.xd[k].is_finite() && s.xd[k].abs() < 1e3 {
            s.xd[k] += dv * r[k];
        }
        if s.xdd[k].is_finite() && s.xdd[k].abs() < 1e3 {
            s.xdd[k] += 10.0 * da * r[k];
        }
    }
    s
}

/// The single solve's builds (portable and, where the CPU has it, AVX2:
/// `substructure::solve_with`), the dispatching `substructure::solve` and
/// the window solver in every build give every sample the same outcome bit
/// for bit, on random poses of both platforms (desk6 with and without a
/// stroke, tsai2000), and the poses reach every status of the inverse solve.
#[test]
fn single_builds_and_window_agree_bit_for_bit_for_every_status() {
    let desk = platform("desk6");
    let setups =
        [(platform("tsai2000"), "tsai2000", false), (with_stroke(&desk, "p1"), "desk6", true), (desk, "desk6", false)];
    let bad: Vec<Vec<(Sample, Status)>> = setups.iter().map(|(m, p, st)| bad_samples(m, p, *st)).collect();
    let seen = std::cell::RefCell::new(std::collections::BTreeMap::new());
    let mut runner = proptest::test_runner::TestRunner::new(ProptestConfig { cases: 256, ..ProptestConfig::default() });
    // Per case: a platform, a random clean window, and bad samples moved at
    // random (a tiny wobble, and one of 1e-3 of the reach) put into it.
    let case = (0..3usize).prop_flat_map(|which| {
        let plat = if which == 0 { "tsai2000" } else { "desk6" };
        (
            Just(which),
            proptest::collection::vec(clean_row(plat), 1..=24),
            proptest::collection::vec(
                (any::<prop::sample::Index>(), proptest::array::uniform18(-1.0..1.0f64), any::<bool>()),
                1..=8,
            ),
        )
    });
    runner
        .run(&case, |(which, rows, picks)| {
            let (model, plat, _) = &setups[which];
            let mut window: Vec<Sample> = rows.iter().map(Sample::from_row).collect();
            for (pick, offsets, tiny) in &picks {
                let (b, _) = pick.get(&bad[which]);
                let at = pick.index(window.len() + 1);
                window.insert(at, wobbled(plat, b, offsets, if *tiny { 1e-9 } else { 1e-3 }));
            }
            window.truncate(WINDOW_MAX);
            let mut wws = WindowWorkspace::new(model);
            let singles = check_window(model, &mut wws, &window).map_err(TestCaseError::fail)?;
            let mut ws = Workspace::new(model);
            for (j, (s, single)) in window.iter().zip(&singles).enumerate() {
                for simd in builds() {
                    let got = substructure::solve_with(simd, model, &mut ws, s).map(|()| *ws.solution());
                    let ok = match (single, &got) {
                        (Ok(a), Ok(b)) => same_solution(a, b),
                        (Err(a), Err(b)) => same_error(a, b),
                        _ => false,
                    };
                    prop_assert!(ok, "{plat}, sample {j}, {}: {got:?} against solve's {single:?}", simd.name());
                }
                let status = single.as_ref().err().map_or(Status::Ok, SolveError::status);
                *seen.borrow_mut().entry(status).or_insert(0usize) += 1;
            }
            Ok(())
        })
        .unwrap();
    let seen = seen.into_inner();
    println!("statuses seen (samples): {seen:?}");
    // Every status of the inverse solve: those before the wire's BadRequest.
    for &status in Status::ALL.iter().take_while(|&&s| s != Status::BadRequest) {
        assert!(seen.get(&status).copied().unwrap_or(0) >= 3, "{status:?} seen {:?} times", seen.get(&status));
    }
}
