//! Motion cueing (`sgp_core::cueing`): the filters against their analytic
//! transfer functions, the physics of the classical washout (steady tilt,
//! DC gains, the delivered specific force against finite differences),
//! zero violations and the fidelity goal of both algorithms on both
//! reference platforms, bad input, and no allocation per step.

mod common;

use common::data_dir;
use nalgebra::{Complex, SMatrix, Vector3};
use sgp_core::alloc_count::{counts, CountingAllocator};
use sgp_core::cueing::{
    self, delivered, fidelity, second_order, translation_denominator, Algorithm, CueError, CueFlags, CueWorkspace,
    Tustin,
};
use sgp_core::maneuver::{read_vehicle, Maneuver, VehicleError, VehicleMotion, VehicleSample};
use sgp_core::platform::InvalidPlatform;
use sgp_core::platform_file::{parse_platform, PlatformError};
use sgp_core::rotation::rpy_matrix;
use sgp_core::Platform;

#[global_allocator]
static GLOBAL: CountingAllocator = CountingAllocator;

/// The neutral poses of the two reference platforms with limits (limbs near mid-stroke).
pub fn neutral(name: &str) -> [f64; 6] {
    match name {
        "tsai2000" => [-1.5, 0.0, 1.0, 0.0, 0.0, 0.0],
        _ => [0.0, 0.0, 0.21, 0.0, 0.0, 0.0],
    }
}

/// The text of `tests/data/<name>_limits.toml` with a `[home]` at the neutral
/// pose and `[cueing]` holding `cueing` (TOML lines).
fn platform_text(name: &str, cueing: &str) -> String {
    let text = std::fs::read_to_string(data_dir().join(format!("{name}_limits.toml"))).unwrap();
    let n = neutral(name);
    format!("{text}\n[home]\npose = {n:?}\n\n[cueing]\n{cueing}\n")
}

fn cue_platform(name: &str, cueing: &str) -> Platform {
    parse_platform(&platform_text(name, cueing), name).unwrap()
}

/// H(s) = s^m / den(s) at complex s.
fn analytic(a: &[f64], m: u32, s: Complex<f64>) -> Complex<f64> {
    let mut den = Complex::new(1.0, 0.0);
    for ak in a.iter().rev() {
        den = den * s + ak;
    }
    // den above is s^N + a_{N-1} s^{N-1} + ... + a_0 by Horner.
    s.powu(m) / den
}

/// The discrete transfer function of state `k` of `t`: e_k (zI - Ad)^-1 Bh (1 + z).
fn discrete<const N: usize>(t: &Tustin<N>, k: usize, z: Complex<f64>) -> Complex<f64> {
    let ad = t.ad.map(|v| Complex::new(v, 0.0));
    let bh = t.bh.map(|v| Complex::new(v, 0.0));
    let m = SMatrix::<Complex<f64>, N, N>::identity() * z - ad;
    let x = m.try_inverse().unwrap() * bh * (z + 1.0);
    x[k]
}

#[test]
fn tustin_is_the_analytic_response_at_the_prewarped_frequency() {
    let h = 0.01;
    let trans = translation_denominator(2.5, 1.0, 0.25);
    let lp = second_order(2.5, 0.8);
    let t3 = Tustin::new(trans, h);
    let t2 = Tustin::new(lp, h);
    for hz in [0.02, 0.3, 1.0, 5.0, 20.0] {
        let w = 2.0 * std::f64::consts::PI * hz;
        let z = Complex::new(0.0, w * h).exp();
        let s = Complex::new(0.0, 2.0 / h * (w * h / 2.0).tan());
        // Each state z^(k) of the canonical form is s^k / den.
        for k in 0..3 {
            let (got, want) = (discrete(&t3, k, z), analytic(&trans, k as u32, s));
            assert!((got - want).norm() <= 1e-11 * want.norm().max(1e-3), "{hz} Hz, state {k}: {got} vs {want}");
        }
        for k in 0..2 {
            let (got, want) = (discrete(&t2, k, z), analytic(&lp, k as u32, s));
            assert!((got - want).norm() <= 1e-11 * want.norm().max(1e-3), "{hz} Hz, state {k}: {got} vs {want}");
        }
    }
}

#[test]
fn filter_dc_gains() {
    let h = 0.01;
    // A held unit input: the low-pass (w^2 z) goes to 1, the high-pass
    // position z' to 0, z to 1 / a0.
    let lp = Tustin::new(second_order(2.5, 1.0), h);
    let hp = Tustin::new(translation_denominator(2.5, 1.0, 0.25), h);
    let (mut s2, mut s3) = (Default::default(), Default::default());
    for k in 0..20_000 {
        let u_prev = if k == 0 { 0.0 } else { 1.0 };
        s2 = lp.step(&s2, u_prev, 1.0);
        s3 = hp.step(&s3, u_prev, 1.0);
    }
    assert!((2.5f64.powi(2) * s2[0] - 1.0).abs() < 1e-13, "{s2:?}");
    assert!(s2[1].abs() < 1e-13);
    assert!((s3[0] * hp.a[0] - 1.0).abs() < 1e-12, "{s3:?}");
    assert!(s3[1].abs() < 1e-13 && s3[2].abs() < 1e-13 && hp.top(&s3, 1.0).abs() < 1e-13);
    // The held-input tables agree with stepping.
    let (p, g) = hp.ahead(7);
    let mut s = nalgebra::SVector::<f64, 3>::new(0.1, -0.2, 0.3);
    let want = p * s + g * 0.7;
    for _ in 0..7 {
        s = hp.step(&s, 0.7, 0.7);
    }
    assert!((s - want).norm() < 1e-15, "{s:?} vs {want:?}");
}

/// A sustained forward specific force of `fx` from t = 0 for `seconds`.
fn sustained(fx: f64, g: f64, dt: f64, seconds: f64) -> VehicleMotion {
    let n = (seconds / dt) as usize;
    let samples = (0..n).map(|k| VehicleSample { t: k as f64 * dt, f: [fx, 0.0, g], w: [0.0; 3] }).collect();
    VehicleMotion { samples, dt }
}

#[test]
fn classical_steady_tilt_is_asin_of_the_specific_force() {
    let model = cue_platform("tsai2000", "algorithm = \"classical\"");
    let g = model.gravity();
    for fx in [1.5, -2.0] {
        let out = cueing::run(&model, model.cueing(), &sustained(fx, g, 0.01, 150.0)).unwrap();
        let last = out.last().unwrap();
        let pitch = last.sample.x[4];
        assert!((pitch - -(fx / g).asin()).abs() < 1e-12, "fx {fx}: pitch {pitch}");
        assert!(last.sample.x[3].abs() < 1e-15 && last.sample.xd[4].abs() < 1e-15);
        // The translation is washed out; the tilt delivers fx exactly.
        let x = last.sample.x;
        let n = neutral("tsai2000");
        assert!((x[0] - n[0]).abs() < 1e-10 && (x[2] - n[2]).abs() < 1e-10, "{x:?}");
        assert!((last.delivered.f[0] - fx).abs() < 1e-9, "{:?}", last.delivered);
        // The tilt moved at its rate limit while far from the target.
        let rate = out.iter().map(|c| c.sample.xd[4].abs()).fold(0.0, f64::max);
        assert!((rate - cueing::DEFAULT_TILT_RATE_MAX).abs() < 1e-12, "{rate}");
    }
}

#[test]
fn translation_is_trapezoid_consistent_and_delivered_force_matches_finite_differences() {
    // Head 0: the translational channel integrates by the trapezoidal rule exactly.
    let model = cue_platform("tsai2000", "algorithm = \"classical\"\ngain = 0.3");
    let motion = Maneuver::Multisine.samples(model.gravity(), 0.01);
    let out = cueing::run(&model, model.cueing(), &motion).unwrap();
    let h = motion.dt;
    for w in out.windows(2) {
        let (a, b) = (&w[0].sample, &w[1].sample);
        for j in 0..3 {
            assert!((b.x[j] - a.x[j] - h / 2.0 * (a.xd[j] + b.xd[j])).abs() < 1e-14);
            assert!((b.xd[j] - a.xd[j] - h / 2.0 * (a.xdd[j] + b.xdd[j])).abs() < 1e-13);
        }
    }
    // A head 0.5 m above the reference point: f_d from the formula against
    // A^T (a_head + g e_z) with a_head the central second difference of the
    // head point's world position computed from x alone.
    let model = cue_platform("tsai2000", "algorithm = \"classical\"\ngain = 0.3\nhead = [0.1, -0.2, 0.5]");
    let head = Vector3::new(0.1, -0.2, 0.5);
    let out = cueing::run(&model, model.cueing(), &motion).unwrap();
    let p = |k: usize| {
        let x = out[k].sample.x;
        Vector3::new(x[0], x[1], x[2]) + rpy_matrix(&Vector3::new(x[3], x[4], x[5])) * head
    };
    let mut worst: f64 = 0.0;
    for k in 300..out.len() - 300 {
        let a = (p(k + 1) - 2.0 * p(k) + p(k - 1)) / (h * h);
        let x = out[k].sample.x;
        let f = rpy_matrix(&Vector3::new(x[3], x[4], x[5])).transpose() * (a + Vector3::new(0.0, 0.0, model.gravity()));
        let d = delivered(model.gravity(), &[0.1, -0.2, 0.5], &out[k].sample);
        assert_eq!(d, out[k].delivered);
        worst = worst.max((Vector3::from(d.f) - f).norm());
    }
    assert!(worst < 2e-3, "f_d against finite differences: {worst} m/s^2");
}

/// (violations, fidelity) of `algorithm` at `gain` on `maneuver`, causal
/// (preview 0: the live path's algorithm).
fn cue(model: &Platform, algorithm: Algorithm, gain: f64, m: Maneuver, dt: f64) -> (usize, cueing::Fidelity) {
    cue_ahead(model, algorithm, gain, m, dt, 0.0)
}

/// [`cue`] with the preview `preview` (s).
fn cue_ahead(
    model: &Platform,
    algorithm: Algorithm,
    gain: f64,
    m: Maneuver,
    dt: f64,
    preview: f64,
) -> (usize, cueing::Fidelity) {
    let motion = m.samples(model.gravity(), dt);
    let cue = model.cueing().with_algorithm(algorithm).with_gain(gain).with_preview(preview);
    let out = cueing::run(model, &cue, &motion).unwrap();
    let d: Vec<_> = out.iter().map(|c| c.delivered).collect();
    (cueing::violations(model, &out), fidelity(&motion.samples, &d))
}

/// Zero violations: every sample of both algorithms (classical at its
/// fitted gain, sgp at gain 1, causal and with the preview) solves within
/// the stroke and every limit (what `sgp solve` of the output checks), on
/// every maneuver and both reference platforms with limits; the fitted gain
/// is the boundary (a gain 2 % above it breaks a limit, unless it is 1).
///
/// And the fidelity goal as far as it is reached (`docs/cueing.md` section
/// 10): the causal sgp algorithm's specific-force RMSE is below the fitted
/// classical's in the mean over the maneuvers with an x, y signal, by
/// MEAN_GAIN on each platform (measured with the slope term of the causal
/// prediction, `slope_time` 0.5 s: -21.0 % on tsai2000, -15.3 % on desk6 at
/// 50 Hz; -13.9 % and -11.8 % without), below it on every maneuver of both
/// (without the slope term desk6's multisine was +4 %), and by 40 % on
/// desk6's sustained acceleration (measured -53 %).
/// With the preview (PREVIEW s of the drive's future, the horizon): the
/// mean below by PREVIEW_MEAN_GAIN (measured: -53.1 % on tsai2000, -32.3 %
/// on desk6 at 50 Hz), below the classical on every maneuver, and the
/// correlation not lower on any: the goal (25 % below in the mean).
#[test]
fn zero_violations_on_every_maneuver_for_both_algorithms() {
    const MEAN_GAIN: f64 = 0.14;
    const PREVIEW: f64 = 4.0;
    const PREVIEW_MEAN_GAIN: [(&str, f64); 2] = [("tsai2000", 0.50), ("desk6", 0.30)];
    let dt = 0.02;
    for name in ["tsai2000", "desk6"] {
        let model = cue_platform(name, "");
        let (mut changes, mut ahead) = (Vec::new(), Vec::new());
        for m in Maneuver::ALL {
            let motion = m.samples(model.gravity(), dt);
            let classical = model.cueing().with_algorithm(Algorithm::Classical);
            let k = cueing::fit_gain(&model, &classical, &motion).unwrap();
            let (vc, fc) = cue(&model, Algorithm::Classical, k, m, dt);
            let (vs, fs) = cue(&model, Algorithm::Sgp, 1.0, m, dt);
            let (vp, fp) = cue_ahead(&model, Algorithm::Sgp, 1.0, m, dt, PREVIEW);
            assert_eq!((vc, vs, vp), (0, 0, 0), "{name} {}: violations (classical at {k}, sgp, preview)", m.name());
            if k < 1.0 {
                let (over, _) = cue(&model, Algorithm::Classical, k * 1.02, m, dt);
                assert!(over > 0, "{name} {}: gain {k} is not the largest", m.name());
            }
            assert!(fs.rmse_xy.is_finite() && fp.rmse_xy.is_finite());
            if fc.rmse_xy > 1e-9 {
                let change = fs.rmse_xy / fc.rmse_xy - 1.0;
                let change_p = fp.rmse_xy / fc.rmse_xy - 1.0;
                changes.push(change);
                ahead.push(change_p);
                assert!(change < 0.0, "{name} {}: sgp {fs:?} above classical {fc:?}", m.name());
                eprintln!(
                    "{name} {}: RMSE classical {:.3} (gain {k:.3}) sgp {:.3} ({:+.1} %) preview {:.3} ({:+.1} %), \
                     corr {:.3} / {:.3} / {:.3}",
                    m.name(),
                    fc.rmse_xy,
                    fs.rmse_xy,
                    100.0 * change,
                    fp.rmse_xy,
                    100.0 * change_p,
                    fc.correlation_xy,
                    fs.correlation_xy,
                    fp.correlation_xy
                );
                assert!(change_p < 0.0, "{name} {}: preview {fp:?} above classical {fc:?}", m.name());
                assert!(
                    fp.correlation_xy >= fc.correlation_xy,
                    "{name} {}: preview's correlation {fp:?} below the classical's {fc:?}",
                    m.name()
                );
            }
            if name == "desk6" && m == Maneuver::Acceleration {
                assert!(fs.rmse_xy < 0.6 * fc.rmse_xy, "{name} acceleration: sgp {fs:?} classical {fc:?}");
            }
        }
        let mean = changes.iter().sum::<f64>() / changes.len() as f64;
        let mean_p = ahead.iter().sum::<f64>() / ahead.len() as f64;
        eprintln!("{name}: mean RMSE change {:+.1} %, with the preview {:+.1} %", 100.0 * mean, 100.0 * mean_p);
        assert!(mean < -MEAN_GAIN, "{name}: mean RMSE change sgp vs classical {:.1} %", 100.0 * mean);
        let goal = PREVIEW_MEAN_GAIN.iter().find(|(n, _)| *n == name).unwrap().1;
        assert!(mean_p < -goal, "{name}: mean RMSE change with the preview {:.1} %", 100.0 * mean_p);
    }
}

/// At 1 kHz (the daemon's rate: the brake tail solved every 20th sample)
/// the sgp algorithm breaks nothing on desk6's multisine, causal and with
/// the preview, and its plans are not refused: the brake law of their tails
/// brakes with the time constant it has at 100 Hz (`cue_mpc::BRAKE_TIME`),
/// not a = -v / dt, which at 1 kHz put every acceleration at the reach's
/// bound at once and broke desk6's force limit in the first sample of the
/// tail (with the preview 451 samples `governed`, 172 `held` before). So the
/// cueing does not degrade with the rate: desk6's slalom and multisine
/// with the preview at 1 kHz within 10 % of their RMSE at 100 Hz (measured
/// -0.2 % and +6.7 %; +47 % and +73 % before).
#[test]
fn sgp_at_1_khz_breaks_nothing_and_cues_as_at_100_hz_on_desk6() {
    let model = cue_platform("desk6", "");
    let motion = Maneuver::Multisine.samples(model.gravity(), 0.001);
    let out = cueing::run(&model, &model.cueing().with_preview(0.0), &motion).unwrap();
    assert_eq!(cueing::violations(&model, &out), 0, "causal");
    assert!(out.iter().all(|c| !c.flags.has(CueFlags::BREACH)));
    for m in [Maneuver::Multisine, Maneuver::Slalom] {
        let rmse = |dt: f64| {
            let motion = m.samples(model.gravity(), dt);
            let out = cueing::run(&model, model.cueing(), &motion).unwrap();
            assert_eq!(cueing::violations(&model, &out), 0, "{} at {dt} s, with the preview", m.name());
            assert!(out.iter().all(|c| !c.flags.has(CueFlags::BREACH)));
            let fallbacks = out.iter().filter(|c| c.flags.has(CueFlags::HELD)).count();
            assert_eq!(fallbacks, 0, "{} at {dt} s: samples braked", m.name());
            let d: Vec<_> = out.iter().map(|c| c.delivered).collect();
            fidelity(&motion.samples, &d).rmse_xy
        };
        let (fast, slow) = (rmse(0.001), rmse(0.01));
        assert!(fast < 1.1 * slow, "{}: RMSE {fast} at 1 kHz against {slow} at 100 Hz", m.name());
    }
}

/// At 1 kHz, causal, desk6's braking and slalom plan every sample with the
/// full QP: none `governed`. Their QPs at 11 of 12 rows active are
/// ill-conditioned, and 2 and 4 samples were `governed` (the relaxed QP
/// planned) before the QP corrected its answers (`cue_qp`,
/// `DualQp::correct_primal`): the dual's answer exceeded a row by rounding;
/// corrected, every row held and one multiplier crossed zero, whose row
/// then left the active set.
#[test]
fn desk6_at_1_khz_plans_every_sample_with_the_full_qp() {
    let model = cue_platform("desk6", "");
    for m in [Maneuver::Braking, Maneuver::Slalom] {
        let motion = m.samples(model.gravity(), 0.001);
        let out = cueing::run(&model, &model.cueing().with_preview(0.0), &motion).unwrap();
        assert_eq!(cueing::violations(&model, &out), 0, "{}", m.name());
        let governed = out.iter().filter(|c| c.flags.has(CueFlags::GOVERNED)).count();
        assert_eq!(governed, 0, "{}: samples governed", m.name());
    }
}

/// Uniform numbers in [-1, 1) (xorshift64 from `seed`).
fn xorshift_uniform(seed: u64) -> impl FnMut() -> f64 {
    let mut rng = seed;
    move || {
        rng ^= rng << 13;
        rng ^= rng >> 7;
        rng ^= rng << 17;
        (rng >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    }
}

/// The sgp algorithm's envelope is within the limits of the model itself
/// (not only of the tightened one it was fitted on): random states inside
/// it, and its corners, solve with no limit broken; every sgp sample is
/// inside it.
#[test]
fn the_envelope_is_clear_and_the_motion_stays_inside() {
    let mut uniform = xorshift_uniform(0x9e37_79b9_7f4a_7c15u64);
    for name in ["tsai2000", "desk6"] {
        let model = cue_platform(name, "");
        let cws = CueWorkspace::new(&model, model.cueing(), 0.02).unwrap();
        let e = *cws.envelope().unwrap();
        let reach = *cws.reach().unwrap();
        let frame = sgp_core::cue_envelope::HeadFrame::new(neutral(name), model.cueing().head);
        let mut ws = sgp_core::Workspace::new(&model);
        for k in 0..3000 {
            let pick = |b: &[f64; 6], u: &mut dyn FnMut() -> f64| -> [f64; 6] {
                std::array::from_fn(
                    |j| if k < 64 { b[j] * if k >> j & 1 == 1 { 1.0 } else { -1.0 } } else { b[j] * u() },
                )
            };
            let (p, v, a) = (pick(&e.pose, &mut uniform), pick(&e.rate, &mut uniform), pick(&e.accel, &mut uniform));
            let s = frame.sample6(&p, &v, &a);
            sgp_core::substructure::solve(&model, &mut ws, &s).unwrap_or_else(|err| panic!("{name} {s:?}: {err}"));
            let check = sgp_core::limits::check(&model, &s.x, ws.solution());
            assert!(check.is_clear(), "{name}: {check:?} at {s:?}");
        }
        for m in [Maneuver::Braking, Maneuver::Slalom] {
            let out = cueing::run(&model, model.cueing(), &m.samples(model.gravity(), 0.02)).unwrap();
            for c in &out {
                assert!(!c.flags.has(CueFlags::BREACH), "{name} {}: {c:?}", m.name());
                let n = neutral(name);
                for j in 3..6 {
                    let ang = c.sample.x[j] - n[j];
                    assert!(
                        ang.abs() <= reach.pose[j] * (1.0 + 1e-9),
                        "{name} {}: angle {j} {ang} > {}",
                        m.name(),
                        reach.pose[j]
                    );
                    assert!(c.sample.xd[j].abs() <= reach.rate[j] * (1.0 + 1e-9), "{name} {}: rate {j}", m.name());
                }
            }
        }
    }
}

/// The brake law of the sgp algorithm's fallback (`cue_backup`): from
/// random states in the safe envelope's invariant set (and its corners),
/// braking every rate to rest stays in the set, and every sample on the way
/// solves on the model itself with no limit broken (what makes a refused
/// plan's fallback, and every tail that reaches the set, safe); at 100 Hz
/// and at 1 kHz, where the law's time constant is `cue_mpc::BRAKE_TIME` or
/// less (`cue_mpc::brake_time`), not the step.
#[test]
fn braking_from_the_safe_set_stays_in_it_and_clear() {
    let mut uniform = xorshift_uniform(0x2545_f491_4f6c_dd1du64);
    for name in ["tsai2000", "desk6"] {
        let model = cue_platform(name, "");
        for dt in [0.01, 0.001] {
            let cws = CueWorkspace::new(&model, model.cueing(), dt).unwrap();
            let backup = cws.backup().unwrap();
            let frame = sgp_core::cue_envelope::HeadFrame::new(neutral(name), model.cueing().head);
            let mut ws = sgp_core::Workspace::new(&model);
            let (mut tried, mut steps) = (0, 0);
            while tried < 300 {
                // A state: p, v uniform in the box, kept when in the set (v at
                // its bound toward the edge in a third of them).
                let s: [[f64; 4]; 4] = std::array::from_fn(|i| {
                    let b = &backup.safe[i];
                    let edge = tried % 3 == 0;
                    let v = if edge { b.v } else { b.v * uniform() };
                    let om = if edge { b.tilt_rate } else { b.tilt_rate * uniform() };
                    [b.p * uniform(), v, b.tilt * uniform(), om]
                });
                if !backup.in_safe(&s) {
                    continue;
                }
                tried += 1;
                let mut st = s;
                for _ in 0..2000 {
                    assert!(backup.in_safe(&st), "{name}: left the safe set at {st:?} from {s:?}");
                    let u = backup.brake(&st);
                    let sample = sgp_core::cue_backup::axes_sample(&frame, 0.0, &st, &u);
                    assert!(sgp_core::cue_backup::clear(&model, &mut ws, &sample), "{name}: {sample:?} from {s:?}");
                    st = backup.advance(&st, &u);
                    steps += 1;
                    // At rest (at 1 kHz the law decays a small rate with
                    // BRAKE_TIME instead of stopping it in one step).
                    if st.iter().all(|a| a[1].abs() < 1e-12 && a[3].abs() < 1e-12) {
                        break;
                    }
                }
                assert!(st.iter().all(|a| a[1].abs() < 1e-12 && a[3].abs() < 1e-12), "{name}: not at rest: {st:?}");
            }
            assert!(steps > 300, "{name}: {steps} braking steps");
        }
    }
}

/// The brake law's time constant (`cue_mpc::brake_time`) keeps the
/// invariant set invariant whatever the step and the bounds: random states
/// in the set (a third at the edge of the braking room) braked to rest stay
/// in it, where v_max / a_max is below `BRAKE_TIME` (1 ms: the time
/// constant capped there) and above it, at steps from 0.1 ms to 20 ms (up
/// to 2 v_max / a_max, where the one-step stop keeps it); and
/// at 100 Hz and slower the law is a = -v / dt clamped, as it always was.
#[test]
fn the_brake_law_keeps_the_invariant_set_at_every_step() {
    use sgp_core::cue_mpc::{advance_state, brake_input, brake_time, in_invariant_set, AxisBounds, BRAKE_TIME};
    let mut uniform = xorshift_uniform(0x1234_5678_9abc_def1u64);
    for (p, v, a) in [(1e-3, 0.05, 50.0), (2e-3, 0.05, 0.5), (0.2, 0.05, 5.0)] {
        let b = AxisBounds { p, v, a, tilt: p, tilt_rate: v, tilt_acc: a };
        for dt in [1e-4, 1e-3, 0.01, 0.02] {
            // The one-step stop (a = -v / dt) keeps the set for dt <= 2
            // v_max / a_max only (it always did: p' = p + v dt / 2).
            if dt > 2.0 * v / a {
                continue;
            }
            let tau = brake_time(v, a, dt);
            assert!(tau >= dt && tau <= BRAKE_TIME.max(dt) && tau <= v / a + dt / 2.0, "{tau} at {dt}");
            if dt >= BRAKE_TIME {
                assert_eq!(tau, dt);
            }
            let mut n = 0;
            while n < 200 {
                let vel = v * uniform();
                let pos = if n % 3 == 0 { p * vel.signum() - vel * v / a } else { p * uniform() };
                let mut st = [pos, vel, -pos, -vel];
                if !in_invariant_set(&st, &b) {
                    continue;
                }
                n += 1;
                for _ in 0..200_000 {
                    let u = brake_input(&st, &b, dt);
                    assert!(u[0].abs() <= a && u[1].abs() <= a);
                    st = advance_state(&st, &u, dt);
                    assert!(in_invariant_set(&st, &b), "{st:?} left the set (bounds {b:?}, dt {dt})");
                    if st[1].abs() < 1e-12 && st[3].abs() < 1e-12 {
                        break;
                    }
                }
                assert!(st[1].abs() < 1e-12, "not at rest: {st:?}");
            }
        }
    }
}

/// The MPC's `[cueing]` keys reach the sgp algorithm: `reach` scales the
/// reach (the translation and yaw bounds, which no tilt limit caps, 1.5
/// times the safe box's), and each weight and time changes the cued motion
/// (desk6's braking at 50 Hz; the defaults written out change nothing).
#[test]
fn the_mpc_keys_reach_the_algorithm() {
    let model = cue_platform("desk6", "reach = 1.5");
    let cws = CueWorkspace::new(&model, model.cueing(), 0.02).unwrap();
    let (e, r) = (cws.envelope().unwrap(), cws.reach().unwrap());
    for j in [0, 1, 2, 5] {
        assert!((r.pose[j] - 1.5 * e.pose[j]).abs() <= 1e-12 * e.pose[j], "pose {j}: {} {}", r.pose[j], e.pose[j]);
        assert!((r.accel[j] - 1.5 * e.accel[j]).abs() <= 1e-12 * e.accel[j], "accel {j}");
    }
    let run = |cueing: &str| -> Vec<[f64; 6]> {
        let model = cue_platform("desk6", cueing);
        let motion = Maneuver::Braking.samples(model.gravity(), 0.02);
        cueing::run(&model, model.cueing(), &motion).unwrap().iter().map(|c| c.sample.x).collect()
    };
    // The causal algorithm (preview 0), where every key acts.
    let base = run("preview = 0.0");
    let defaults = "reach = 2.0\nslow_time = 8.0\nreference_time = 1.0\nwashout_position = 0.5\n\
                    washout_velocity = 0.5\naccel_weight = 0.001\ntilt_accel_weight = 0.01\npreview = 0.0\n\
                    slope_time = 0.5\nslope_filter = 0.05";
    assert!(run(defaults) == base, "the defaults written out");
    for key in [
        "reach = 1.5",
        "slow_time = 4.0",
        "reference_time = 0.5",
        "washout_position = 5.0",
        "washout_velocity = 5.0",
        "accel_weight = 0.01",
        "tilt_accel_weight = 0.1",
        "slope_time = 0.0",
        "slope_time = 1.0",
        "slope_filter = 0.2",
    ] {
        assert!(run(&format!("preview = 0.0\n{key}")) != base, "{key} changed nothing");
    }
    // The default preview is the horizon (4 s), and another changes the motion.
    let ahead = run("");
    assert!(ahead == run("preview = 4.0"), "the default preview is not 4 s");
    assert!(ahead != base, "the default preview is causal");
    assert!(run("preview = 2.0") != ahead, "preview = 2.0 changed nothing");
}

#[test]
fn bad_cueing_values_name_key_and_line() {
    let cases = [
        ("algorithm = \"washout\"", "cueing.algorithm", "`sgp` or `classical`"),
        ("tilt_max = 2.0", "cueing.tilt_max", "(0, pi/2)"),
        ("gain = -1.0", "cueing.gain", ">= 0"),
        ("horizon_points = 100", "cueing.horizon_points", "2..=16"),
        ("margin = 1.0", "cueing.margin", "[0, 1)"),
        ("translation_omega = 0.0", "cueing.translation_omega", "> 0"),
        ("tilt_rate_max = nan", "cueing.tilt_rate_max", "not a finite number"),
        ("reach = 0.5", "cueing.reach", ">= 1"),
        ("slow_time = 0.0", "cueing.slow_time", "> 0"),
        ("reference_time = -1.0", "cueing.reference_time", "> 0"),
        ("washout_position = -0.1", "cueing.washout_position", ">= 0"),
        ("washout_velocity = -0.1", "cueing.washout_velocity", ">= 0"),
        ("accel_weight = 0.0", "cueing.accel_weight", "> 0"),
        ("tilt_accel_weight = 0.0", "cueing.tilt_accel_weight", "> 0"),
        ("preview = -1.0", "cueing.preview", ">= 0"),
        ("slope_time = -0.5", "cueing.slope_time", ">= 0"),
        ("slope_filter = 0.0", "cueing.slope_filter", "> 0"),
    ];
    for (line, key, rule) in cases {
        let text = platform_text("desk6", &format!("head = [0.0, 0.0, 0.1]\n{line}"));
        let want = text.lines().position(|l| l == line).unwrap() + 1;
        let e = parse_platform(&text, "p.toml").unwrap_err();
        match &e {
            PlatformError::Invalid { line, source, .. } => {
                assert_eq!(*line, want, "{e}");
                assert_eq!(source.key(), key, "{e}");
            }
            _ => panic!("{line}: {e}"),
        }
        assert!(e.to_string().contains(rule), "{e}");
    }
    // A neutral pose out of stroke.
    let text = platform_text("desk6", "neutral = [0.0, 0.0, 0.5, 0.0, 0.0, 0.0]");
    let e = parse_platform(&text, "p.toml").unwrap_err();
    assert!(
        matches!(&e, PlatformError::Invalid { source: InvalidPlatform::UnreachableNeutral { .. }, line, .. }
            if *line == text.lines().count()),
        "{e}"
    );
    // An unknown key and a wrong type name their line and column.
    for (line, what) in [("tilt_speed = 1.0", "unknown field `tilt_speed`"), ("gain = \"high\"", "invalid type")] {
        let text = platform_text("desk6", line);
        let e = parse_platform(&text, "p.toml").unwrap_err();
        assert!(matches!(&e, PlatformError::Syntax { line: l, .. } if *l == text.lines().count()), "{e}");
        assert!(e.to_string().contains(what), "{e}");
    }
    // Without [cueing] and [home] there is no neutral pose.
    let model = common::platform("desk6");
    assert_eq!(CueWorkspace::new(&model, model.cueing(), 0.01).unwrap_err(), CueError::NoNeutral);
    let model = cue_platform("desk6", "");
    assert_eq!(CueWorkspace::new(&model, model.cueing(), 0.0).unwrap_err(), CueError::BadStep { dt: 0.0 });
}

#[test]
fn bad_vehicle_input_names_line_and_column() {
    let head = "t,fx,fy,fz,wx,wy,wz\n";
    let rows = |ts: &[&str]| -> String {
        head.to_string() + &ts.iter().map(|t| format!("{t},0,0,9.81,0,0,0\n")).collect::<String>()
    };
    let e = read_vehicle(rows(&["0", "0.01", "0.02", "0.035"]).as_bytes(), "v.csv").unwrap_err();
    assert!(matches!(e, VehicleError::NonUniform { line: 5, .. }), "{e}");
    let e = read_vehicle(rows(&["0", "0.01", "0.005"]).as_bytes(), "v.csv").unwrap_err();
    assert!(matches!(e, VehicleError::NotIncreasing { line: 4, .. }), "{e}");
    let text = rows(&["0", "0.01", "0.02"]).replacen("0.01,0,0,9.81", "0.01,0,nan,9.81", 1);
    let e = read_vehicle(text.as_bytes(), "v.csv").unwrap_err();
    assert!(matches!(e, VehicleError::NonFinite { line: 3, column: "fy", .. }), "{e}");
    assert_eq!(e.to_string(), "v.csv:3: `fy` is not a finite number");
    let e = read_vehicle(rows(&["0"]).as_bytes(), "v.csv").unwrap_err();
    assert!(matches!(e, VehicleError::TooShort { .. }), "{e}");
    let e = read_vehicle("t,fx,fy,fz,wx,wy\n0,0,0,0,0,0\n".as_bytes(), "v.csv").unwrap_err();
    assert!(e.to_string().contains("no column `wz`"), "{e}");
    let good = read_vehicle(rows(&["0", "0.01", "0.02"]).as_bytes(), "v.csv").unwrap();
    assert_eq!(good.samples.len(), 3);
    assert!((good.dt - 0.01).abs() < 1e-15);
    // A NaN through the step: refused, state kept.
    let model = cue_platform("desk6", "");
    let mut cws = CueWorkspace::new(&model, model.cueing(), 0.01).unwrap();
    let m = Maneuver::Braking.samples(model.gravity(), 0.01);
    let mut twin = cws.clone();
    for v in &m.samples[..200] {
        cws.step(v).unwrap();
        twin.step(v).unwrap();
    }
    let mut nan = m.samples[200];
    nan.w[1] = f64::INFINITY;
    assert_eq!(cws.step(&nan).unwrap_err(), CueError::NonFinite { column: "wy" });
    assert_eq!(cws.step(&m.samples[200]).unwrap(), twin.step(&m.samples[200]).unwrap());
}

#[test]
fn a_step_allocates_nothing() {
    for algorithm in Algorithm::ALL {
        let model = cue_platform("tsai2000", "");
        let cue = model.cueing().with_algorithm(algorithm);
        let built = CueWorkspace::new(&model, &cue, 0.01).unwrap();
        let m = Maneuver::Braking.samples(model.gravity(), 0.01);
        // The workspace as built, and a clone of it (the daemon clones one
        // per client): neither allocates once made.
        // The preview of the drive: built once before the steps.
        let ahead = CueWorkspace::new(&model, &cue.with_preview(4.0), 0.01).unwrap();
        let preview = ahead.preview(&m).unwrap();
        for (which, mut cws) in [("clone", built.clone()), ("built", built), ("preview", ahead)] {
            let before = counts().ours;
            let mut active = 0;
            for (k, v) in m.samples.iter().enumerate() {
                if which == "preview" {
                    cws.step_ahead(v, &preview, k).unwrap();
                } else {
                    cws.step(v).unwrap();
                }
                active += cws.active_constraints();
            }
            cws.reset();
            assert_eq!(counts().ours - before, 0, "{} ({which})", algorithm.name());
            assert_eq!(
                active > 0,
                algorithm == Algorithm::Sgp,
                "{}: the QP's active set is exercised",
                algorithm.name()
            );
        }
    }
}

/// The preview is offline only: the live step (the daemon's `cue` kind,
/// [`CueWorkspace::step`]) of a workspace whose `[cueing] preview` is 4 s is
/// bit for bit `cueing::run` with preview 0 (which is the causal algorithm:
/// `scripts/cueing-report.sh` and the bench's `SGP_CUE_DUMP` unchanged by
/// the preview's introduction), and `run` with the preview differs from it;
/// the preview's own steps through [`CueWorkspace::step_ahead`] are `run`'s.
/// A NaN in the drive is refused before any step.
///
/// The default preview is the horizon: a `[cueing]` table without the key
/// is `preview = 4.0`, so `cueing::run` (and `sgp cue`) looks ahead unless
/// told 0.
#[test]
fn the_live_step_ignores_the_preview_and_zero_is_causal() {
    for name in ["tsai2000", "desk6"] {
        let causal = cue_platform(name, "preview = 0.0");
        let model = cue_platform(name, "");
        assert_eq!(model.cueing().preview, cueing::DEFAULT_HORIZON, "{name}: the default preview");
        assert_eq!(cueing::DEFAULT_HORIZON, 4.0);
        let motion = Maneuver::LaneChange.samples(model.gravity(), 0.02);
        let want = cueing::run(&causal, causal.cueing(), &motion).unwrap();
        assert_eq!(cueing::run(&causal, &causal.cueing().with_preview(0.0), &motion).unwrap(), want);
        let mut live = CueWorkspace::new(&model, model.cueing(), motion.dt).unwrap();
        let got: Vec<_> = motion.samples.iter().map(|v| live.step(v).unwrap()).collect();
        assert_eq!(got, want, "{name}: the live step with preview = 4");
        // A reset forgets the slope term's last reference and slope too.
        live.reset();
        let again: Vec<_> = motion.samples.iter().map(|v| live.step(v).unwrap()).collect();
        assert_eq!(again, want, "{name}: the live step after a reset");
        let ahead = cueing::run(&model, model.cueing(), &motion).unwrap();
        assert_ne!(ahead, want, "{name}: the preview changed nothing");
        let mut cws = CueWorkspace::new(&model, model.cueing(), motion.dt).unwrap();
        let preview = cws.preview(&motion).unwrap();
        let stepped: Vec<_> =
            motion.samples.iter().enumerate().map(|(k, v)| cws.step_ahead(v, &preview, k).unwrap()).collect();
        assert_eq!(stepped, ahead, "{name}: step_ahead is run's");
        let mut bad = motion.clone();
        bad.samples[300].f[1] = f64::NAN;
        assert_eq!(cueing::run(&model, model.cueing(), &bad).unwrap_err(), CueError::NonFinite { column: "fy" });
    }
}

/// The bits of a solution, field by field.
fn solution_bits(s: &sgp_core::Solution) -> Vec<u64> {
    let fields = [&s.tau[..], &s.lambda[..], &s.d[..], &s.d_dot[..], std::slice::from_ref(&s.condition)];
    fields.iter().flat_map(|f| f.iter().map(|v| v.to_bits())).collect()
}

/// `CueWorkspace::clear_solution` (what the daemon answers a `cue` sample
/// with, without solving it again) is `substructure::solve` of the cued
/// sample on the model to the bit, within every limit, on every step
/// without a breach: on both platforms, at 1 kHz and 100 Hz, at gain 1 and
/// at a gain that makes plans refused (desk6's multisine at 1 kHz and gain
/// 3: 3 samples fell back; its slalom at 1 kHz and gain 1, which this test
/// took them from before, none since the QP corrects its answers:
/// `desk6_at_1_khz_plans_every_sample_with_the_full_qp`), both where the plan was taken (the
/// solution the tail's check kept) and where the step fell back (flags
/// governed or held: the step's own solve of its sample). None for a
/// breach, before the first step after a reset, and for the classical
/// algorithm.
#[test]
fn the_clear_solution_is_the_solve_of_the_cued_sample() {
    for name in ["tsai2000", "desk6"] {
        let model = cue_platform(name, "");
        let mut ws = sgp_core::Workspace::new(&model);
        let (mut taken, mut fell_back) = (0, 0);
        for (m, dt, gain) in
            [(Maneuver::Slalom, 0.001, 1.0), (Maneuver::Braking, 0.01, 1.0), (Maneuver::Multisine, 0.001, 3.0)]
        {
            let motion = m.samples(model.gravity(), dt);
            let cue = model.cueing().with_gain(gain);
            let mut cws = CueWorkspace::new(&model, &cue, dt).unwrap();
            let mut last = None;
            for v in &motion.samples {
                let cued = cws.step(v).unwrap();
                let Some(sol) = cws.clear_solution(&cued) else {
                    assert!(cued.flags.has(CueFlags::BREACH), "{name} {}: no solution of a clear sample", m.name());
                    continue;
                };
                sgp_core::substructure::solve(&model, &mut ws, &cued.sample).unwrap();
                let solved = *ws.solution();
                assert_eq!(solution_bits(sol), solution_bits(&solved), "{name} {} at t = {}", m.name(), cued.sample.t);
                assert!(sgp_core::limits::check(&model, &cued.sample.x, sol).is_clear());
                if cued.flags.has(CueFlags::GOVERNED) || cued.flags.has(CueFlags::HELD) {
                    fell_back += 1;
                } else {
                    taken += 1;
                }
                last = Some(cued);
            }
            cws.reset();
            assert_eq!(cws.clear_solution(&last.unwrap()), None, "{name}: after a reset");
        }
        assert!(taken > 0 && fell_back > 0, "{name}: {taken} plans taken, {fell_back} fallbacks");
        let classical = model.cueing().with_algorithm(Algorithm::Classical);
        let mut cws = CueWorkspace::new(&model, &classical, 0.01).unwrap();
        let cued = cws.step(&Maneuver::Braking.samples(model.gravity(), 0.01).samples[0]).unwrap();
        assert_eq!(cws.clear_solution(&cued), None, "{name}: classical");
    }
}
