//! Every field of the request handler's response (`handler::handle`, through
//! `Response::answer`) against the solver's own answer, bit for bit, and
//! tau and lambda against the independent reference (`*_out.csv`) element
//! by element; SKIP_LAMBDA zeros lambda and nothing else; each failure
//! carries its status and detail fields as `docs/wire.md` defines them.

#[path = "../../core/tests/common/mod.rs"]
mod common;

use common::{home, platform, table, trajectory, worst_column, CASES};
use sgp_core::{substructure, Platform, PlatformSpec, Sample, Solution, SolveError, Status, Workspace};
use sgp_ipc::handler::handle;
use sgp_ipc::wire::{flags, Request, Response};

/// Every number of a response as (field name, bits), in wire order.
fn fields(r: &Response) -> Vec<(String, u64)> {
    let mut v = vec![
        ("seq".to_string(), r.seq),
        ("tag".to_string(), r.tag),
        ("status".to_string(), r.status as u64),
        ("detail_index".to_string(), r.detail_index as u64),
        ("t".to_string(), r.t.to_bits()),
    ];
    for (name, arr) in [("tau", &r.tau[..]), ("lambda", &r.lambda[..]), ("d", &r.d[..]), ("d_dot", &r.d_dot[..])] {
        v.extend(arr.iter().enumerate().map(|(k, x)| (format!("{name}[{k}]"), x.to_bits())));
    }
    v.push(("condition".to_string(), r.condition.to_bits()));
    v.push(("detail_value".to_string(), r.detail_value.to_bits()));
    v.push(("service_ns".to_string(), r.service_ns));
    v.push(("reserved".to_string(), r.reserved));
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

/// The response an ok solve must give, written field by field from the
/// solution (not through `Response::answer`).
fn expected_ok(req: &Request, sol: &Solution, skip_lambda: bool) -> Response {
    Response {
        seq: req.seq,
        tag: req.tag,
        status: 0,
        detail_index: 0,
        t: req.t,
        tau: sol.tau,
        lambda: if skip_lambda { [0.0; 18] } else { sol.lambda },
        d: sol.d,
        d_dot: sol.d_dot,
        condition: sol.condition,
        detail_value: f64::NAN,
        service_ns: 0,
        reserved: 0,
    }
}

#[test]
fn ok_responses_carry_the_solution_and_the_reference() {
    for (case, plat) in CASES {
        let model = platform(plat);
        let mut ws = Workspace::new(&model);
        let mut solver_ws = Workspace::new(&model);
        let (header, want) = table(&format!("{case}_out.csv"));
        let mut got = Vec::new();
        for (k, s) in trajectory(case).iter().enumerate() {
            substructure::solve(&model, &mut solver_ws, s).unwrap();
            let sol = solver_ws.solution();
            // seq and tag distinct per sample and from each other, high bits set.
            let (seq, tag) = (k as u64 | 1 << 63, !(k as u64));
            let req = Request::new(seq, tag, s, 0);
            let r = handle(&model, &mut ws, &req);
            assert_same(&r, &expected_ok(&req, sol, false), &format!("{case} t={}", s.t));
            let skip = Request::new(seq, tag, s, flags::SKIP_LAMBDA);
            let rs = handle(&model, &mut ws, &skip);
            assert_same(&rs, &expected_ok(&skip, sol, true), &format!("{case} t={} SKIP_LAMBDA", s.t));
            // ... the same response as without the flag, lambda zeroed.
            assert_same(&rs, &Response { lambda: [0.0; 18], ..r }, &format!("{case} t={} SKIP_LAMBDA vs none", s.t));
            let mut row = vec![r.t];
            row.extend_from_slice(&r.tau);
            row.extend_from_slice(&r.lambda);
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
        let mut ws = Workspace::new(&model);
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
            let want = Response {
                seq: req.seq,
                tag: req.tag,
                status: status.code(),
                detail_index: index,
                t: req.t,
                condition: if status == Status::SingularPose { value } else { f64::NAN },
                detail_value: value,
                ..Response::default()
            };
            assert_same(&handle(&model, &mut ws, &req), &want, &format!("{what} (flags {flag})"));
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
    let mut ws = Workspace::new(&model);
    let s = Sample::at_rest(0.75, home("tsai2000"));
    for (f, reserved, index) in
        [(1 << 7, 0, 1 << 7), (flags::SKIP_LAMBDA | 1 << 31, 0, 1 << 31), (0, 1, 0), (flags::SKIP_LAMBDA, 5, 0)]
    {
        let req = Request { flags: f, reserved, ..Request::new(11, 12, &s, 0) };
        let want = Response {
            seq: 11,
            tag: 12,
            status: Status::BadRequest.code(),
            detail_index: index,
            t: 0.75,
            ..Response::default()
        };
        assert_same(&handle(&model, &mut ws, &req), &want, &format!("flags {f:#x} reserved {reserved}"));
    }
}
