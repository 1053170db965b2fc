//! Every field of the request handler's response (`handler::handle`, through
//! `Response::answer`) against the solver's own answer, bit for bit, and
//! tau and lambda against the independent reference (`*_out.csv`) element
//! by element; SKIP_LAMBDA zeros lambda and nothing else; each failure
//! carries its status and detail fields as `docs/wire.md` defines them.

#[path = "../../core/tests/common/mod.rs"]
mod common;

use common::{home, platform, table, trajectory, worst_column, CASES};
use sgp_core::{substructure, Platform, PlatformSpec, Sample, Solution, SolveError, Status, Workspace};
use sgp_ipc::handler::{handle_into, Physics};
use sgp_ipc::wire::{flags, Kind, RequestHeader, ResponseHeader, SampleIn, SampleOut};

/// A one-sample request.
struct Request {
    header: RequestHeader,
    sample: SampleIn,
}

impl Request {
    fn new(seq: u64, tag: u64, s: &Sample, flags: u32) -> Self {
        let header = RequestHeader { seq, tag, flags, kind: Kind::Inverse.code(), ..RequestHeader::default() };
        Self { header, sample: SampleIn::inverse(s) }
    }
}

/// Its answer: the response header and the sample's answer.
type Response = (ResponseHeader, SampleOut);

fn handle(physics: &mut Physics, req: &Request) -> Response {
    let mut out = [SampleOut::default()];
    let head = handle_into(physics, 1, &req.header, std::slice::from_ref(&req.sample), &mut out);
    (head, out[0])
}

/// Every number of a response as (field name, bits), in wire order.
fn fields((h, r): &Response) -> Vec<(String, u64)> {
    let mut v = vec![
        ("seq".to_string(), h.seq),
        ("tag".to_string(), h.tag),
        ("kind".to_string(), h.kind as u64),
        ("header status".to_string(), h.status as u64),
        ("header detail_index".to_string(), h.detail_index as u64),
        ("count".to_string(), h.count as u64),
        ("service_ns".to_string(), h.service_ns),
        ("header reserved".to_string(), h.reserved),
        ("status".to_string(), r.status as u64),
        ("detail_index".to_string(), r.detail_index as u64),
        ("t".to_string(), r.t.to_bits()),
    ];
    for (name, arr) in [("tau", &r.a[..]), ("d", &r.b[..]), ("d_dot", &r.c[..]), ("lambda", &r.lambda[..])] {
        v.extend(arr.iter().enumerate().map(|(k, x)| (format!("{name}[{k}]"), x.to_bits())));
    }
    v.push(("condition".to_string(), r.condition.to_bits()));
    v.push(("detail_value".to_string(), r.detail_value.to_bits()));
    v.push(("extra".to_string(), r.extra.to_bits()));
    v.push(("iterations".to_string(), r.iterations as u64));
    v.push(("warnings".to_string(), r.warnings as u64));
    v
}

/// Asserts that two responses are the same bit for bit, naming the first
/// field that differs.
fn assert_same(got: &Response, want: &Response, what: &str) {
    for ((name, g), (_, w)) in fields(got).into_iter().zip(fields(want)) {
        assert_eq!(
            g,
            w,
            "{what}: field {name}: bits {g:#x} vs {w:#x} (as f64 {:e} vs {:e})",
            f64::from_bits(g),
            f64::from_bits(w)
        );
    }
}

/// The header every answered one-sample inverse request gets.
fn ok_header(req: &Request) -> ResponseHeader {
    ResponseHeader {
        seq: req.header.seq,
        tag: req.header.tag,
        kind: Kind::Inverse.code(),
        count: 1,
        ..Default::default()
    }
}

/// The response an ok solve must give, written field by field from the
/// solution (not through `SampleOut::inverse`).
fn expected_ok(req: &Request, sol: &Solution, skip_lambda: bool) -> Response {
    let out = SampleOut {
        status: 0,
        detail_index: 0,
        t: req.sample.t,
        a: sol.tau,
        b: sol.d,
        c: sol.d_dot,
        lambda: if skip_lambda { [0.0; 18] } else { sol.lambda },
        condition: sol.condition,
        detail_value: f64::NAN,
        extra: f64::NAN,
        iterations: 0,
        warnings: 0,
    };
    (ok_header(req), out)
}

#[test]
fn ok_responses_carry_the_solution_and_the_reference() {
    for (case, plat) in CASES {
        let model = platform(plat);
        let mut ws = Physics::new(model.clone(), 1);
        let mut solver_ws = Workspace::new(&model);
        let (header, want) = table(&format!("{case}_out.csv"));
        let mut got = Vec::new();
        for (k, s) in trajectory(case).iter().enumerate() {
            substructure::solve(&model, &mut solver_ws, s).unwrap();
            let sol = solver_ws.solution();
            // seq and tag distinct per sample and from each other, high bits set.
            let (seq, tag) = (k as u64 | 1 << 63, !(k as u64));
            let req = Request::new(seq, tag, s, 0);
            let r = handle(&mut ws, &req);
            assert_same(&r, &expected_ok(&req, sol, false), &format!("{case} t={}", s.t));
            let skip = Request::new(seq, tag, s, flags::SKIP_LAMBDA);
            let rs = handle(&mut ws, &skip);
            assert_same(&rs, &expected_ok(&skip, sol, true), &format!("{case} t={} SKIP_LAMBDA", s.t));
            // ... the same response as without the flag, lambda zeroed.
            let without = (r.0, SampleOut { lambda: [0.0; 18], ..r.1 });
            assert_same(&rs, &without, &format!("{case} t={} SKIP_LAMBDA vs none", s.t));
            let mut row = vec![r.1.t];
            row.extend_from_slice(&r.1.a);
            row.extend_from_slice(&r.1.lambda);
            got.push(row);
        }
        let (col, err) = worst_column(&header, &got, &want, 1e-300);
        assert!(err <= 5e-14, "{case}: response vs reference {err:e} in column {col}");
    }
}

/// The failures of every kind, with the detail fields `docs/wire.md` gives
/// them: (what, model, sample, status, detail_index, detail_value check).
fn failures() -> Vec<(String, Platform, Sample, Status, u32)> {
    let tsai = platform("tsai2000");
    let rest = Sample::at_rest(0.5, home("tsai2000"));
    let mut v = Vec::new();
    // non_finite_input: detail_index is the CSV column of the bad number.
    for col in 0..19 {
        for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            let mut row = rest.to_row();
            row[col] = bad;
            v.push((
                format!("column {col} = {bad}"),
                tsai.clone(),
                Sample::from_row(&row),
                Status::NonFiniteInput,
                col as u32,
            ));
        }
    }
    // Several bad numbers: the first column.
    let mut row = rest.to_row();
    row[4] = f64::NAN; // x[3]
    row[7] = f64::NAN; // xd[0]
    row[18] = f64::INFINITY; // xdd[5]
    v.push(("columns 4, 7, 18".into(), tsai.clone(), Sample::from_row(&row), Status::NonFiniteInput, 4));
    // limb_too_short: B_4 on A_4.
    let p = tsai.base_joint(3) - tsai.platform_joint(3);
    v.push((
        "limb 4 zero".into(),
        tsai.clone(),
        Sample::at_rest(1.0, [p.x, p.y, p.z, 0.0, 0.0, 0.0]),
        Status::LimbTooShort,
        4,
    ));
    // out_of_stroke.
    let mut spec: PlatformSpec = tsai.spec();
    spec.stroke = Some([1.2, 1.5]);
    let stroked = Platform::new(&spec).unwrap();
    let mut x = home("tsai2000");
    x[2] = 1.8;
    v.push(("stroke".into(), stroked, Sample::at_rest(2.0, x), Status::OutOfStroke, 1));
    // limb_vertical: B_3 above A_3.
    let p = tsai.base_joint(2) + nalgebra::Vector3::new(0.0, 0.0, 1.2) - tsai.platform_joint(2);
    v.push((
        "limb 3 vertical".into(),
        tsai.clone(),
        Sample::at_rest(3.0, [p.x, p.y, p.z, 0.0, 0.0, 0.0]),
        Status::LimbVertical,
        3,
    ));
    // ... and tilted by 0.9e-3 rad (inside the threshold): detail_value is that tilt.
    let q = p + nalgebra::Vector3::new(1.2 * 0.9e-3, 0.0, 0.0);
    v.push((
        "limb 3 tilted".into(),
        tsai.clone(),
        Sample::at_rest(3.5, [q.x, q.y, q.z, 0.0, 0.0, 0.0]),
        Status::LimbVertical,
        3,
    ));
    // singular_pose, exactly and nearly.
    for z in [0.4, 0.4 + 1e-7] {
        let mut x = home("tsai2000");
        x[2] = z;
        v.push((format!("singular z={z}"), tsai.clone(), Sample::at_rest(4.0, x), Status::SingularPose, 0));
    }
    // pitch_singular.
    let mut x = home("desk6");
    x[4] = -std::f64::consts::FRAC_PI_2 + 0.5e-3;
    v.push(("pitch".into(), platform("desk6"), Sample::at_rest(5.0, x), Status::PitchSingular, 0));
    // non_finite_result.
    let mut s = rest;
    s.xd[0] = 1e200;
    v.push(("overflow".into(), tsai, s, Status::NonFiniteResult, 0));
    v
}

#[test]
fn failures_carry_their_status_and_detail() {
    for (what, model, s, status, index) in failures() {
        let mut ws = Physics::new(model.clone(), 1);
        let e = substructure::solve(&model, &mut Workspace::new(&model), &s).expect_err(&what);
        assert_eq!(e.status(), status, "{what}: {e}");
        // detail_value: the number the status is about, NaN where none.
        let value = match e {
            SolveError::NonFiniteInput { .. } | SolveError::NonFiniteResult => f64::NAN,
            SolveError::LimbTooShort { length, .. } | SolveError::OutOfStroke { length, .. } => length,
            SolveError::LimbVertical { tilt, .. } => tilt,
            SolveError::SingularPose { condition } => condition,
            SolveError::PitchSingular { pitch } => pitch,
        };
        for flag in [0, flags::SKIP_LAMBDA] {
            let req = Request::new(0xdead_beef_0000_0001, 0x0123_4567_89ab_cdef, &s, flag);
            let out = SampleOut {
                status: status.code(),
                detail_index: index,
                t: req.sample.t,
                condition: if status == Status::SingularPose { value } else { f64::NAN },
                detail_value: value,
                ..SampleOut::default()
            };
            assert_same(&handle(&mut ws, &req), &(ok_header(&req), out), &format!("{what} (flags {flag})"));
        }
        // The values themselves, independently where they have a closed form.
        match status {
            Status::PitchSingular => assert_eq!(value, s.x[4], "{what}"),
            Status::LimbVertical => {
                let l = common::limb_vectors(&model, &s.x)[2];
                let tilt = l.xy().norm().atan2(l.z.abs());
                assert!((value - tilt).abs() <= 1e-15, "{what}: tilt {value} vs {tilt}");
            }
            Status::LimbTooShort => assert!(value.abs() <= 1e-15, "{what}: {value}"),
            Status::OutOfStroke => {
                let d = common::limb_vectors(&model, &s.x)[0].norm();
                assert!((value - d).abs() <= 1e-15 * d, "{what}: length {value} vs {d}");
            }
            _ => {}
        }
    }
}

#[test]
fn bad_requests_solve_nothing_and_name_the_unknown_bits() {
    let model = platform("tsai2000");
    let mut ws = Physics::new(model, 1);
    let s = Sample::at_rest(0.75, home("tsai2000"));
    let both = flags::FK_GUESS | flags::FK_COLD;
    for (f, kind, index) in [
        (1 << 7, Kind::Inverse.code(), 1 << 7),
        (flags::SKIP_LAMBDA | 1 << 31, Kind::Inverse.code(), 1 << 31),
        (0, 0, 0),
        (flags::SKIP_LAMBDA, 9, 0),
        (both, Kind::Fk.code(), both),
    ] {
        let mut req = Request::new(11, 12, &s, f);
        req.header.kind = kind;
        let head = ResponseHeader {
            seq: 11,
            tag: 12,
            kind,
            status: Status::BadRequest.code(),
            detail_index: index,
            count: 1,
            ..Default::default()
        };
        let out = SampleOut { status: Status::BadRequest.code(), detail_index: index, t: 0.75, ..SampleOut::default() };
        assert_same(&handle(&mut ws, &req), &(head, out), &format!("flags {f:#x} kind {kind}"));
    }
}

/// Forward kinematics and forward dynamics through the handler, in windows
/// of every size, are the offline answers bit for bit: FK warm-started from
/// the client's previous answer across windows (the first window cold),
/// exactly as `sgp fk` runs a file; two clients keep their own warm starts.
#[test]
fn forward_kinds_in_windows_are_the_offline_answers() {
    use sgp_core::forward_dynamics::{forward_dynamics, FdWorkspace};
    use sgp_core::forward_kinematics::{forward_kinematics, FkWorkspace, Guess, LimbInput};
    for (case, plat) in [("case1", "tsai2000"), ("p1", "desk6")] {
        let model = platform(plat);
        let samples = trajectory(case);
        let mut ws = Workspace::new(&model);
        let (mut inputs, mut taus) = (Vec::new(), Vec::new());
        for s in &samples {
            substructure::solve(&model, &mut ws, s).unwrap();
            let l = &ws.limbs;
            inputs.push(SampleIn::fk(s.t, &LimbInput { d: l.d, d_dot: l.q_dot.z, d_ddot: l.q_ddot.z }));
            // Forces 5 % off the inverse solution: a real acceleration change.
            taus.push(SampleIn::forward(s, &ws.solution().tau.map(|v| 1.05 * v)));
        }
        // Offline: one workspace, every sample in order.
        let mut fk = FkWorkspace::new(&model);
        let mut fd = FdWorkspace::new(&model);
        let offline_fk: Vec<SampleOut> = inputs
            .iter()
            .enumerate()
            .map(|(k, s)| {
                let guess = if k == 0 { Guess::Default } else { Guess::Previous };
                let r = forward_kinematics(&model, &mut fk, &s.limb_input(), guess);
                SampleOut::fk(s.t, r.as_ref().map(|_| fk.solution()))
            })
            .collect();
        let offline_fd: Vec<SampleOut> = taus
            .iter()
            .map(|s| {
                let (state, tau) = s.state_and_tau();
                let r = forward_dynamics(&model, &mut fd, &state, &tau);
                SampleOut::forward(s.t, r.as_ref().map(|_| fd.solution()), false)
            })
            .collect();
        assert!(offline_fk.iter().all(|o| o.status == 0) && offline_fd.iter().all(|o| o.status == 0));
        for window in [1, 3, 8, sgp_ipc::wire::WINDOW] {
            let mut physics = Physics::new(model.clone(), 4);
            let (mut got_fk, mut got_fd, mut other) = (Vec::new(), Vec::new(), Vec::new());
            for (j, chunk) in inputs.chunks(window).enumerate() {
                let start = if j == 0 { flags::FK_COLD } else { 0 };
                let h = RequestHeader { kind: Kind::Fk.code(), flags: start, ..Default::default() };
                let mut out = vec![SampleOut::default(); chunk.len()];
                handle_into(&mut physics, 1, &h, chunk, &mut out);
                got_fk.extend(out);
                // A second client in between, on its own warm start.
                let mut o = [SampleOut::default()];
                handle_into(&mut physics, 2, &h, &inputs[inputs.len() - 1 - j..][..1], &mut o);
                other.push(o[0]);
            }
            for chunk in taus.chunks(window) {
                let h = RequestHeader { kind: Kind::Forward.code(), ..Default::default() };
                let mut out = vec![SampleOut::default(); chunk.len()];
                handle_into(&mut physics, 1, &h, chunk, &mut out);
                got_fd.extend(out);
            }
            for (k, (g, w)) in got_fk.iter().zip(&offline_fk).enumerate() {
                assert_eq!(format!("{g:?}"), format!("{w:?}"), "{case} fk window {window} sample {k}");
            }
            for (k, (g, w)) in got_fd.iter().zip(&offline_fd).enumerate() {
                assert_eq!(format!("{g:?}"), format!("{w:?}"), "{case} forward window {window} sample {k}");
            }
            assert!(other.iter().all(|o| o.status == 0), "{case}: the second client");
        }
    }
}

/// Inverse dynamics in windows (solved by sample lane past a few samples)
/// is the single solve bit for bit, every status included.
#[test]
fn inverse_windows_are_the_single_answers() {
    let mut bad_total = 0;
    for (case, plat) in CASES {
        let model = platform(plat);
        let mut samples: Vec<SampleIn> = trajectory(case).iter().map(SampleIn::inverse).collect();
        // Bad samples among the good: NaN, a pitch of 90 deg, far away.
        for (k, s) in samples.iter_mut().enumerate().filter(|(k, _)| k % 13 == 5) {
            match k % 3 {
                0 => s.a[1] = f64::NAN,
                1 => s.a[4] = std::f64::consts::FRAC_PI_2,
                _ => s.a[2] = 1e6,
            }
        }
        let mut single = Physics::new(model.clone(), 1);
        let h = RequestHeader { kind: Kind::Inverse.code(), ..Default::default() };
        let want: Vec<SampleOut> = samples
            .iter()
            .map(|s| {
                let mut o = [SampleOut::default()];
                handle_into(&mut single, 1, &h, std::slice::from_ref(s), &mut o);
                o[0]
            })
            .collect();
        let bad = (0..samples.len()).filter(|k| k % 13 == 5).count();
        assert!(want.iter().filter(|o| o.status != 0).count() >= bad, "{case}: the bad samples");
        bad_total += bad;
        for window in [2, 5, 8, 13, sgp_ipc::wire::WINDOW] {
            let mut physics = Physics::new(model.clone(), 1);
            for (j, chunk) in samples.chunks(window).enumerate() {
                let mut out = vec![SampleOut::default(); chunk.len()];
                handle_into(&mut physics, 1, &h, chunk, &mut out);
                for (k, (g, w)) in out.iter().zip(&want[j * window..]).enumerate() {
                    assert_eq!(format!("{g:?}"), format!("{w:?}"), "{case} window {window} sample {}", j * window + k);
                }
            }
        }
    }
    assert!(bad_total > 50, "{bad_total} bad samples in all");
}

/// The tsai2000 / desk6 test platforms with a stroke and `[limits]`, and
/// the same with every limit tight enough to be broken on the cases.
fn limited_platforms() -> Vec<(&'static str, Platform)> {
    let tight = "[limits]\nforce = [-12.0, 14.0]\nspeed_max = 0.9\nuniversal_joint_max = 1.2\n\
                 spherical_joint_max = 1.25\nlimb_distance_min = 0.31\n";
    let text = std::fs::read_to_string(common::data_dir().join("tsai2000.toml")).unwrap();
    let tsai_tight = sgp_core::platform_file::parse_platform(&format!("{text}\n{tight}"), "tight.toml").unwrap();
    vec![("case1", tsai_tight), ("case6", platform("tsai2000_limits")), ("p2", platform("desk6_limits"))]
}

/// A broken limit is a warning beside an `ok` answer: the numbers are the
/// platform-without-limits answer bit for bit, `warnings` holds every kind
/// broken, `detail_index` and `detail_value` the first breach; in single
/// requests and in windows alike.
#[test]
fn limits_are_warnings_beside_ok_answers() {
    let h = RequestHeader { kind: Kind::Inverse.code(), ..Default::default() };
    let mut kinds = 0u32;
    for (case, model) in limited_platforms() {
        let mut spec: PlatformSpec = model.spec();
        spec.limits = None;
        let plain = Platform::new(&spec).unwrap();
        let samples: Vec<SampleIn> = trajectory(case).iter().map(SampleIn::inverse).collect();
        let mut ws = Workspace::new(&model);
        for window in [1, sgp_ipc::wire::WINDOW] {
            let (mut limited, mut unlimited) = (Physics::new(model.clone(), 1), Physics::new(plain.clone(), 1));
            for chunk in samples.chunks(window) {
                let (mut got, mut base) =
                    (vec![SampleOut::default(); chunk.len()], vec![SampleOut::default(); chunk.len()]);
                handle_into(&mut limited, 1, &h, chunk, &mut got);
                handle_into(&mut unlimited, 1, &h, chunk, &mut base);
                for ((g, b), s) in got.iter().zip(&base).zip(chunk) {
                    assert_eq!(b.warnings, 0);
                    let check = match substructure::solve(&model, &mut ws, &s.sample()) {
                        Ok(()) => sgp_core::limits::check(&model, &s.a, ws.solution()),
                        Err(_) => Default::default(),
                    };
                    assert_eq!(g.warnings, check.flags, "{case} t = {}", s.t);
                    kinds |= g.warnings;
                    let mut expected = *b;
                    if let Some(first) = check.first {
                        expected.warnings = check.flags;
                        expected.detail_index = first.limb as u32;
                        expected.detail_value = first.value;
                        assert_eq!(g.limit_check(), check);
                    }
                    assert_eq!(format!("{g:?}"), format!("{expected:?}"), "{case} window {window} t = {}", s.t);
                }
            }
        }
    }
    let all = sgp_core::limits::LimitKind::ALL.iter().fold(0, |a, k| a | k.bit());
    assert_eq!(kinds, all, "every kind of limit is broken somewhere: {kinds:#b}");
}

/// A response slot that held another answer before (as a reused
/// shared-memory slot does: the handler writes into it in place) gets the
/// same answer bit for bit as a fresh one: every field of every answer is
/// written. Ok answers with and without SKIP_LAMBDA and with limit warnings,
/// every failure, in single requests and in windows.
#[test]
fn answers_overwrite_every_field_of_a_used_slot() {
    let used = SampleOut {
        status: 0xdead_beef,
        detail_index: 0xdead_beef,
        t: -7.5,
        a: [1.5e300; 6],
        b: [-2.5e-300; 6],
        c: [f64::from_bits(0x7ff4_dead_beef_0001); 6],
        lambda: [-0.0; 18],
        condition: 3.25,
        detail_value: -4.75,
        extra: 5.5,
        iterations: 0xdead_beef,
        warnings: 0xdead_beef,
    };
    let h = RequestHeader { kind: Kind::Inverse.code(), ..Default::default() };
    let mut sets: Vec<(String, Platform, Vec<SampleIn>)> =
        failures().into_iter().map(|(what, model, s, _, _)| (what, model, vec![SampleIn::inverse(&s)])).collect();
    for (case, model) in limited_platforms() {
        sets.push((case.to_string(), model, trajectory(case).iter().map(SampleIn::inverse).collect()));
    }
    sets.push(("case1".into(), platform("tsai2000"), trajectory("case1").iter().map(SampleIn::inverse).collect()));
    let mut checked = 0;
    for (what, model, samples) in sets {
        let (mut fresh_ws, mut used_ws) = (Physics::new(model.clone(), 1), Physics::new(model, 1));
        for flag in [0, flags::SKIP_LAMBDA] {
            let h = RequestHeader { flags: flag, ..h };
            for window in [1, sgp_ipc::wire::WINDOW] {
                for chunk in samples.chunks(window) {
                    let (mut fresh, mut reused) = (vec![SampleOut::default(); chunk.len()], vec![used; chunk.len()]);
                    let fresh_head = handle_into(&mut fresh_ws, 1, &h, chunk, &mut fresh);
                    let used_head = handle_into(&mut used_ws, 1, &h, chunk, &mut reused);
                    for (k, (f, u)) in fresh.iter().zip(&reused).enumerate() {
                        let at = format!("{what} flags {flag} window {window} sample {k}");
                        assert_same(&(used_head, *u), &(fresh_head, *f), &at);
                        checked += 1;
                    }
                }
            }
        }
    }
    assert!(checked > 1000, "{checked} answers");
}

/// More clients than forward-kinematics slots (one): a client that takes
/// over the other's slot starts as after `FK_COLD`, not from the other
/// client's last answer, and so does the first client when it takes the
/// slot back.
#[test]
fn a_client_taking_over_a_forward_kinematics_slot_starts_cold() {
    use sgp_core::forward_kinematics::{forward_kinematics, FkWorkspace, Guess, LimbInput};
    let model = platform("tsai2000");
    let mut ws = Workspace::new(&model);
    let inputs: Vec<SampleIn> = trajectory("case1")
        .iter()
        .map(|s| {
            substructure::solve(&model, &mut ws, s).unwrap();
            let l = &ws.limbs;
            SampleIn::fk(s.t, &LimbInput { d: l.d, d_dot: l.q_dot.z, d_ddot: l.q_ddot.z })
        })
        .collect();
    let mut fk = FkWorkspace::new(&model);
    // Offline: sample `k` from `start` (None: cold), as the wire answers it.
    let mut offline = |start: Option<usize>, k: usize| -> String {
        fk.reset();
        if let Some(j) = start {
            forward_kinematics(&model, &mut fk, &inputs[j].limb_input(), Guess::Default).unwrap();
        }
        let r = forward_kinematics(&model, &mut fk, &inputs[k].limb_input(), Guess::Previous);
        format!("{:?}", SampleOut::fk(inputs[k].t, r.as_ref().map(|_| fk.solution())))
    };
    let mut physics = Physics::new(model.clone(), 1);
    let mut ask = |client: u128, k: usize| -> String {
        let h = RequestHeader { kind: Kind::Fk.code(), ..Default::default() };
        let mut out = [SampleOut::default()];
        handle_into(&mut physics, client, &h, &inputs[k..=k], &mut out);
        format!("{:?}", out[0])
    };
    assert_eq!(ask(1, 40), offline(None, 40), "client 1's first sample");
    assert_eq!(ask(1, 41), offline(Some(40), 41), "client 1, warm");
    // The case this test is for: a warm start from the other client's pose
    // gives other bits than a cold start.
    assert_ne!(offline(Some(41), 150), offline(None, 150));
    assert_eq!(ask(2, 150), offline(None, 150), "client 2 in client 1's slot");
    assert_ne!(offline(Some(150), 42), offline(None, 42));
    assert_eq!(ask(1, 42), offline(None, 42), "client 1 back in its slot, taken over");
    assert_eq!(ask(1, 43), offline(Some(42), 43), "client 1, warm again");
}

/// `SKIP_LAMBDA` on forward dynamics: lambda zeros, every other field the
/// answer without it, in windows and one by one.
#[test]
fn skip_lambda_zeros_the_forward_answers_lambda_and_nothing_else() {
    use sgp_core::forward_dynamics::{forward_dynamics, FdWorkspace};
    for (case, plat) in [("case1", "tsai2000"), ("p1", "desk6")] {
        let model = platform(plat);
        let mut ws = Workspace::new(&model);
        let inputs: Vec<SampleIn> = trajectory(case)
            .iter()
            .map(|s| {
                substructure::solve(&model, &mut ws, s).unwrap();
                SampleIn::forward(s, &ws.solution().tau.map(|v| 0.95 * v))
            })
            .collect();
        let mut fd = FdWorkspace::new(&model);
        let mut physics = Physics::new(model.clone(), 1);
        for window in [1, 5] {
            for chunk in inputs.chunks(window) {
                let h = RequestHeader { kind: Kind::Forward.code(), flags: flags::SKIP_LAMBDA, ..Default::default() };
                let mut out = vec![SampleOut::default(); chunk.len()];
                handle_into(&mut physics, 1, &h, chunk, &mut out);
                for (s, got) in chunk.iter().zip(&out) {
                    let (state, tau) = s.state_and_tau();
                    let r = forward_dynamics(&model, &mut fd, &state, &tau);
                    let with = SampleOut::forward(s.t, r.as_ref().map(|_| fd.solution()), false);
                    assert!(with.lambda.iter().any(|v| *v != 0.0), "{case} t = {}: lambda is not all zero", s.t);
                    let want = SampleOut { lambda: [0.0; 18], ..with };
                    assert_eq!(format!("{got:?}"), format!("{want:?}"), "{case} window {window} t = {}", s.t);
                }
            }
        }
    }
}
