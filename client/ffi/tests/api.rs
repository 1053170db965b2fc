//! The C API in-process, through its entry points: its structs against
//! the wire's types and tables, the result and status codes, NULL
//! pointers and bad lengths as result codes, panics caught at every entry
//! point, malformed platforms naming the key, NaN samples with their
//! status, and the in-process answers bit for bit the daemon handler's.

mod common;

use std::ffi::CStr;
use std::ptr;

use common::{assert_same, c, case_inputs, last_error, offline, request, Model, Ws};
use sgp::*;
use sgp_core::platform_file::PRESETS;
use sgp_core::Status;
use sgp_ipc::wire::{flags, Kind, STRUCTS};

fn text(p: *const std::ffi::c_char) -> String {
    // SAFETY: the library returns static NUL-terminated strings.
    unsafe { CStr::from_ptr(p) }.to_str().unwrap().to_string()
}

#[test]
fn the_c_structs_are_the_wire_structs() {
    // The sample, answer and response-header structs are the wire's own
    // types (src/types.rs), so their fields and offsets are the wire's by
    // construction; the request's is the caller's part of the wire header,
    // held here to the wire's table.
    fn same<T>(_: T, _: T) {}
    same(sgp_sample_in::default(), sgp_ipc::wire::SampleIn::default());
    same(sgp_sample_out::default(), sgp_ipc::wire::SampleOut::default());
    same(sgp_response_header::default(), sgp_ipc::wire::ResponseHeader::default());
    let (name, _, fields, _) = STRUCTS[0];
    assert_eq!(name, "RequestHeader");
    let wire: Vec<&str> = fields.iter().map(|f| f.name).collect();
    assert_eq!(REQUEST_FIELDS, ["kind", "flags", "guess"]);
    assert!(REQUEST_FIELDS.iter().all(|f| wire.contains(f)), "{wire:?}");
    assert_eq!(std::mem::size_of::<sgp_request>(), 56);
    for (name, _, _, size) in &STRUCTS {
        let c_size = match *name {
            "SampleIn" => std::mem::size_of::<sgp_sample_in>(),
            "SampleOut" => std::mem::size_of::<sgp_sample_out>(),
            "ResponseHeader" => std::mem::size_of::<sgp_response_header>(),
            _ => *size,
        };
        assert_eq!(c_size, *size, "{name}");
    }
}

#[test]
fn codes_statuses_and_kinds_are_the_wire_ones() {
    for s in Status::ALL {
        assert_eq!(text(sgp_status_str(s.code())), s.name());
    }
    assert_eq!(text(sgp_status_str(99)), "unknown");
    for k in Kind::ALL {
        assert_eq!(text(sgp_kind_str(k.code())), k.name());
    }
    assert_eq!(text(sgp_kind_str(0)), "unknown");
    assert_eq!(text(sgp_kind_str(99)), "unknown");
    // The header's exit codes are the table's.
    let exits = [SGP_EXIT_OK, SGP_EXIT_INFEASIBLE, SGP_EXIT_BAD_INPUT, SGP_EXIT_BUDGET_EXCEEDED, SGP_EXIT_RUNTIME];
    assert_eq!(
        exits,
        [
            sgp_ipc::exit::OK,
            sgp_ipc::exit::INFEASIBLE,
            sgp_ipc::exit::BAD_INPUT,
            sgp_ipc::exit::BUDGET_EXCEEDED,
            sgp_ipc::exit::RUNTIME
        ]
    );
    assert_eq!(SGP_EXIT_WRONG_ANSWERS, sgp_ipc::exit::WRONG_ANSWERS);
    assert_eq!(sgp_ipc::exit::CODES.len(), 6, "a new exit code: add it to the header");
    let statuses = [
        sgp_status::SGP_STATUS_OK,
        sgp_status::SGP_STATUS_NON_FINITE_INPUT,
        sgp_status::SGP_STATUS_LIMB_TOO_SHORT,
        sgp_status::SGP_STATUS_OUT_OF_STROKE,
        sgp_status::SGP_STATUS_LIMB_VERTICAL,
        sgp_status::SGP_STATUS_SINGULAR_POSE,
        sgp_status::SGP_STATUS_PITCH_SINGULAR,
        sgp_status::SGP_STATUS_NON_FINITE_RESULT,
        sgp_status::SGP_STATUS_BAD_REQUEST,
        sgp_status::SGP_STATUS_NOT_CONVERGED,
        sgp_status::SGP_STATUS_SINGULAR_JACOBIAN,
        sgp_status::SGP_STATUS_ASSEMBLY_MODE,
        sgp_status::SGP_STATUS_SINGULAR_MASS,
        sgp_status::SGP_STATUS_NO_NEUTRAL,
        sgp_status::SGP_STATUS_NEUTRAL_INADMISSIBLE,
        sgp_status::SGP_STATUS_BAD_TIME_STEP,
    ];
    assert_eq!(statuses.len(), Status::ALL.len());
    for (c, s) in statuses.iter().zip(Status::ALL) {
        assert_eq!(*c as u32, s.code(), "{s}");
        assert!(format!("{c:?}").ends_with(&s.name().to_uppercase()), "{c:?} is not {s}");
    }
    // Every result code has its own text; unknown codes have one too.
    let mut seen = std::collections::HashSet::new();
    for (k, r) in sgp_result::all().iter().enumerate() {
        assert_eq!(*r as usize, k, "{r:?} is not in value order");
        assert!(seen.insert(text(sgp_result_str(*r as u32))), "{r:?} shares its text");
    }
    assert_eq!(text(sgp_result_str(1000)), "unknown result code");
    assert_eq!(text(sgp_version()), env!("CARGO_PKG_VERSION"));
    assert_eq!(sgp_abi_version(), SGP_ABI_VERSION);
}

#[test]
fn null_pointers_and_bad_lengths_are_result_codes() {
    let model = Model::tsai();
    let ws = Ws::new(&model);
    let s = [sgp_sample_in::default(); SGP_WINDOW + 1];
    let mut out = [sgp_sample_out::default(); SGP_WINDOW + 1];
    let req = request(Kind::Inverse, 0);
    let null = sgp_result::SGP_NULL_ARGUMENT;
    // SAFETY (every call below): the pointers are NULL or valid, lengths are in bounds.
    unsafe {
        let solve = |ws: *mut sgp_workspace,
                     req: *const sgp_request,
                     s: *const sgp_sample_in,
                     n: usize,
                     o: *mut sgp_sample_out,
                     len: usize| { sgp_workspace_solve(ws, req, s, n, o, len, ptr::null_mut()) };
        assert_eq!(solve(ptr::null_mut(), &req, s.as_ptr(), 1, out.as_mut_ptr(), 1), null);
        assert!(last_error().contains("`ws` is NULL"), "{}", last_error());
        assert_eq!(solve(ws.0, ptr::null(), s.as_ptr(), 1, out.as_mut_ptr(), 1), null);
        assert!(last_error().contains("`request`"), "{}", last_error());
        assert_eq!(solve(ws.0, &req, ptr::null(), 1, out.as_mut_ptr(), 1), null);
        assert_eq!(solve(ws.0, &req, s.as_ptr(), 1, ptr::null_mut(), 1), null);
        assert!(last_error().contains("`out`"), "{}", last_error());
        let bad = sgp_result::SGP_BAD_LENGTH;
        assert_eq!(solve(ws.0, &req, s.as_ptr(), 0, out.as_mut_ptr(), 1), bad);
        assert!(last_error().contains("1 to 64 samples, not 0"), "{}", last_error());
        assert_eq!(solve(ws.0, &req, s.as_ptr(), SGP_WINDOW + 1, out.as_mut_ptr(), SGP_WINDOW + 1), bad);
        assert_eq!(solve(ws.0, &req, s.as_ptr(), 4, out.as_mut_ptr(), 3), bad);
        assert!(last_error().contains("holds 3 answers"), "{}", last_error());
        assert_eq!(solve(ws.0, &req, s.as_ptr(), SGP_WINDOW, out.as_mut_ptr(), SGP_WINDOW), sgp_result::SGP_OK);
        assert_eq!(last_error(), "", "a successful call clears the last error");
        let arg = sgp_result::SGP_BAD_ARGUMENT;
        assert_eq!(solve(ws.0, &request(Kind::Inverse, 1 << 9), s.as_ptr(), 1, out.as_mut_ptr(), 1), arg);
        let both = request(Kind::Fk, flags::FK_COLD | flags::FK_GUESS);
        assert_eq!(solve(ws.0, &both, s.as_ptr(), 1, out.as_mut_ptr(), 1), arg);
        let unknown = sgp_request { kind: 9, ..req };
        assert_eq!(solve(ws.0, &unknown, s.as_ptr(), 1, out.as_mut_ptr(), 1), arg);
        assert!(last_error().contains("unknown request kind 9"), "{}", last_error());

        let mut m = ptr::null_mut();
        assert_eq!(sgp_model_load(ptr::null(), &mut m), null);
        assert!(m.is_null());
        assert_eq!(sgp_model_load(c("tsai2000").as_ptr(), ptr::null_mut()), null);
        assert_eq!(sgp_model_from_toml(ptr::null(), ptr::null(), &mut m), null);
        assert_eq!(sgp_model_from_file(ptr::null(), &mut m), null);
        assert_eq!(sgp_model_hash(model.0, ptr::null_mut()), null);
        assert_eq!(sgp_model_hash(ptr::null(), [0u8; 32].as_mut_ptr()), null);
        assert_eq!(sgp_model_name(ptr::null(), ptr::null_mut(), 0, ptr::null_mut()), null);
        let mut w = ptr::null_mut();
        assert_eq!(sgp_workspace_new(ptr::null(), &mut w), null);
        let mut buf = [sgp_sample_in::default(); 1];
        assert_eq!(sgp_case_requests(ptr::null(), 1, 1, 0.001, buf.as_mut_ptr(), 1), null);
        assert_eq!(sgp_case_requests(model.0, 1, 1, 0.001, ptr::null_mut(), 1), null);
        assert_eq!(sgp_case_requests(model.0, 8, 1, 0.001, buf.as_mut_ptr(), 1), arg);
        assert_eq!(sgp_case_requests(model.0, 1, 5, 0.001, buf.as_mut_ptr(), 1), arg);
        let v = sgp_vehicle_sample::default();
        let mut cue = sgp_cue_answer::default();
        assert_eq!(sgp_cue_sample(ptr::null(), buf.as_mut_ptr()), null);
        assert_eq!(sgp_cue_sample(&v, ptr::null_mut()), null);
        assert_eq!(sgp_cue_answer_of(ptr::null(), &mut cue), null);
        assert_eq!(sgp_cue_answer_of(out.as_ptr(), ptr::null_mut()), null);
        assert_eq!(sgp_client_cue(ptr::null_mut(), &v, false, 1000, &mut cue), null);
        assert_eq!(sgp_client_cue(ptr::null_mut(), ptr::null(), false, 1000, &mut cue), null);
        let mut cl = ptr::null_mut();
        assert_eq!(sgp_client_connect(ptr::null(), ptr::null(), ptr::null_mut()), null);
        assert_eq!(
            sgp_client_call(ptr::null_mut(), &req, s.as_ptr(), 1, 1000, out.as_mut_ptr(), 1, ptr::null_mut()),
            null
        );
        assert_eq!(sgp_client_options_default(ptr::null_mut()), null);
        let mut o = std::mem::zeroed::<sgp_client_options>();
        assert_eq!(sgp_client_options_default(&mut o), sgp_result::SGP_OK);
        o.wait = 7;
        assert_eq!(sgp_client_connect(c("x").as_ptr(), &o, &mut cl), arg);
        assert!(cl.is_null());
        // Freeing NULL is nothing.
        assert_eq!(sgp_client_free(ptr::null_mut()), sgp_result::SGP_OK);
        sgp_model_free(ptr::null_mut());
        sgp_workspace_free(ptr::null_mut());
    }
}

#[test]
fn a_panic_at_any_entry_point_is_a_result_code() {
    let model = Model::tsai();
    let ws = Ws::new(&model);
    let s = [sgp_sample_in::default(); 1];
    let mut out = [sgp_sample_out::default(); 1];
    let req = request(Kind::Inverse, 0);
    let panics = || {
        let e = last_error();
        assert!(e.starts_with("panic inside libsgp: sgp_debug_inject_panic"), "{e}");
    };
    sgp_debug_inject_panic(true);
    let mut m = ptr::null_mut();
    let mut w = ptr::null_mut();
    let mut cl = ptr::null_mut();
    let mut o = sgp_client_options {
        wait: 0,
        spin_us: 0,
        connect_timeout_ns: 0,
        tag: 0,
        require_platform: false,
        platform_hash: [0; 32],
    };
    let mut seq = 0;
    let mut h = sgp_response_header::default();
    let (mut path, mut rt, mut count) = (ptr::null_mut(), ptr::null_mut(), 0);
    let mut limits = sgp_retime_limits::default();
    let mut check = std::mem::MaybeUninit::<sgp_timing_check>::uninit();
    let p = sgp_result::SGP_PANIC;
    let name = c("tsai2000");
    // SAFETY (every call below): valid pointers and lengths.
    let codes = unsafe {
        [
            sgp_model_preset(name.as_ptr(), &mut m),
            sgp_model_load(name.as_ptr(), &mut m),
            sgp_model_from_file(name.as_ptr(), &mut m),
            sgp_model_from_toml(name.as_ptr(), ptr::null(), &mut m),
            sgp_model_name(model.0, ptr::null_mut(), 0, ptr::null_mut()),
            sgp_model_hash(model.0, [0u8; 32].as_mut_ptr()),
            sgp_workspace_new(model.0, &mut w),
            sgp_workspace_solve(ws.0, &req, s.as_ptr(), 1, out.as_mut_ptr(), 1, ptr::null_mut()),
            sgp_case_requests(model.0, 1, 1, 0.001, [sgp_sample_in::default(); 1].as_mut_ptr(), 1),
            sgp_client_options_default(&mut o),
            sgp_client_connect(name.as_ptr(), ptr::null(), &mut cl),
            sgp_client_call(ptr::null_mut(), &req, s.as_ptr(), 1, 1, out.as_mut_ptr(), 1, &mut h),
            sgp_client_submit(ptr::null_mut(), &req, s.as_ptr(), 1, &mut seq),
            sgp_client_wait(ptr::null_mut(), 1, 1, out.as_mut_ptr(), 1, &mut h),
            sgp_client_poll(ptr::null_mut(), out.as_mut_ptr(), 1, &mut h),
            sgp_client_reconnect(ptr::null_mut()),
            sgp_client_platform_hash(ptr::null_mut(), [0u8; 32].as_mut_ptr()),
            sgp_client_server_changes(ptr::null_mut(), &mut seq),
            sgp_client_free(ptr::dangling_mut::<sgp_client>()),
            sgp_path_from_case(1, &mut path),
            sgp_path_from_samples([sgp_motion_sample::default(); 2].as_ptr(), 2, &mut path, ptr::null_mut()),
            sgp_path_from_waypoints([sgp_waypoint::default(); 2].as_ptr(), 2, &mut path, ptr::null_mut()),
            sgp_path_range(ptr::null(), &mut 0.0, &mut 0.0),
            sgp_retime_new(model.0, 10, &mut rt),
            sgp_retime_limits_of(model.0, &mut limits),
            sgp_retime_run(
                ptr::null_mut(),
                ptr::null(),
                &limits,
                1e-3,
                ptr::null_mut(),
                0,
                &mut count,
                ptr::null_mut(),
            ),
            sgp_retime_samples(ptr::null(), ptr::null_mut(), 0, &mut count),
            sgp_retime_check(ptr::null_mut(), ptr::null(), 0, &limits, check.as_mut_ptr()),
        ]
    };
    for (k, code) in codes.iter().enumerate() {
        assert_eq!(*code, p, "entry point {k} did not catch the panic");
    }
    panics();
    sgp_debug_inject_panic(false);
    assert!(m.is_null() && w.is_null() && cl.is_null() && path.is_null() && rt.is_null());
    // The workspace still works after a panic caught before its body.
    assert_eq!(ws.solve_into(&req, &s, &mut out), sgp_result::SGP_OK, "{}", last_error());
}

#[test]
fn a_bad_platform_names_the_file_the_line_and_the_key() {
    let good = PRESETS[0].1;
    let mut m = ptr::null_mut();
    let cases = [
        (good.replacen("gravity = 9.8\n", "gravity = \"9.8\"\n", 1), sgp_result::SGP_PLATFORM_SYNTAX, "`gravity`"),
        (good.replacen("piston_mass = ", "piston_mass = -", 1), sgp_result::SGP_PLATFORM_INVALID, "limb.piston_mass"),
        (format!("{good}\nspeed = 3\n"), sgp_result::SGP_PLATFORM_SYNTAX, "speed"),
        ("format = 7\n".to_string() + good, sgp_result::SGP_PLATFORM_FORMAT, "format"),
    ];
    for (text, code, key) in &cases {
        assert_ne!(text, good);
        let t = c(text);
        // SAFETY: valid strings and out-pointer.
        let r = unsafe { sgp_model_from_toml(t.as_ptr(), c("bad.toml").as_ptr(), &mut m) };
        let e = last_error();
        assert_eq!(r, *code, "{e}");
        assert!(m.is_null());
        assert!(e.starts_with("bad.toml:") && e.contains(key), "{e} does not name {key}");
    }
    // A file: its path, and for a bad one the line and key; a missing one.
    let dir = std::env::temp_dir().join(format!("sgp-ffi-api-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("bad.toml");
    std::fs::write(&path, &cases[1].0).unwrap();
    let p = c(path.to_str().unwrap());
    // SAFETY: valid strings and out-pointer.
    assert_eq!(unsafe { sgp_model_from_file(p.as_ptr(), &mut m) }, sgp_result::SGP_PLATFORM_INVALID);
    let e = last_error();
    assert!(e.contains("bad.toml:") && e.contains("limb.piston_mass"), "{e}");
    let missing = c(dir.join("none.toml").to_str().unwrap());
    // SAFETY: as above.
    assert_eq!(unsafe { sgp_model_from_file(missing.as_ptr(), &mut m) }, sgp_result::SGP_PLATFORM_READ);
    assert!(last_error().contains("none.toml: cannot read"), "{}", last_error());
    // SAFETY: as above.
    assert_eq!(unsafe { sgp_model_load(c("tsai3000").as_ptr(), &mut m) }, sgp_result::SGP_UNKNOWN_PLATFORM);
    assert!(last_error().contains("tsai3000"), "{}", last_error());
    let _ = std::fs::remove_dir_all(&dir);
    // A long message is cut, NUL-terminated, and its full length returned.
    let mut small = [1 as std::ffi::c_char; 8];
    // SAFETY: 8 writable bytes.
    let n = unsafe { sgp_last_error(small.as_mut_ptr(), small.len()) };
    assert!(n > 8);
    assert_eq!(small[7], 0);
    // SAFETY: NUL-terminated above.
    assert_eq!(unsafe { CStr::from_ptr(small.as_ptr()) }.to_bytes().len(), 7);
}

#[test]
fn the_model_names_itself_and_hashes_as_the_daemon() {
    let model = Model::tsai();
    let mut name = [0 as std::ffi::c_char; 64];
    let mut n = 0;
    // SAFETY: valid pointers and lengths.
    assert_eq!(unsafe { sgp_model_name(model.0, name.as_mut_ptr(), name.len(), &mut n) }, sgp_result::SGP_OK);
    let core = sgp_core::platform_file::preset("tsai2000").unwrap();
    // SAFETY: NUL-terminated by the call.
    assert_eq!(unsafe { CStr::from_ptr(name.as_ptr()) }.to_str().unwrap(), core.name());
    assert_eq!(n, core.name().len());
    let mut hash = [0u8; 32];
    // SAFETY: 32 writable bytes.
    assert_eq!(unsafe { sgp_model_hash(model.0, hash.as_mut_ptr()) }, sgp_result::SGP_OK);
    assert_eq!(&hash, core.content_hash().as_bytes());
}

#[test]
fn in_process_answers_are_the_daemon_handlers_bit_for_bit() {
    let model = Model::tsai();
    // The cue kind needs a platform with a neutral pose: its own test below.
    for kind in [Kind::Inverse, Kind::Forward, Kind::Fk] {
        for window in [1, 3, 8, 64] {
            for case in [1, 4, 7] {
                let ws = Ws::new(&model);
                let inputs = case_inputs(case, kind, 0.004, 192);
                // The samples of sgp_case_requests are the Rust API's.
                let mut from_c = vec![sgp_sample_in::default(); inputs.len()];
                // SAFETY: a live model, `from_c.len()` writable samples.
                let r = unsafe {
                    sgp_case_requests(model.0, case as u32, kind.code(), 0.004, from_c.as_mut_ptr(), from_c.len())
                };
                assert_eq!(r, sgp_result::SGP_OK, "{}", last_error());
                assert_eq!(from_c, inputs);
                let want = offline(kind, 0, &inputs, window);
                let mut got = Vec::new();
                for chunk in from_c.chunks(window) {
                    got.extend(ws.solve(&request(kind, 0), chunk));
                }
                assert_same(&got, &want, &format!("{kind:?} case {case} window {window}"));
                assert!(got.iter().all(|o| o.status == 0), "{kind:?} case {case}");
            }
        }
    }
}

#[test]
fn forward_kinematics_starts_from_the_previous_answer_a_guess_or_cold() {
    let model = Model::tsai();
    let ws = Ws::new(&model);
    // Away from the home pose (a cold start takes Newton steps).
    let inputs = case_inputs(3, Kind::Fk, 0.3, 3);
    let one = &inputs[2..3];
    let warm = ws.solve(&request(Kind::Fk, 0), one);
    // The previous answer: the same lengths again converge at once.
    let again = ws.solve(&request(Kind::Fk, 0), one);
    let cold = ws.solve(&request(Kind::Fk, flags::FK_COLD), one);
    assert!(again[0].iterations < cold[0].iterations, "{} vs {}", again[0].iterations, cold[0].iterations);
    assert_eq!(cold[0].iterations, warm[0].iterations, "the first answer started cold");
    let mut guess = request(Kind::Fk, flags::FK_GUESS);
    guess.guess = again[0].a;
    let guessed = ws.solve(&guess, one);
    assert_eq!(guessed[0].status, 0);
    assert!(guessed[0].iterations < cold[0].iterations, "{} vs {}", guessed[0].iterations, cold[0].iterations);
    // A NaN guess is the guess's status, named by its column.
    guess.guess[2] = f64::NAN;
    let bad = ws.solve(&guess, one);
    assert_eq!(bad[0].status, Status::NonFiniteInput.code());
    assert_eq!(bad[0].detail_index, sgp_ipc::wire::column::GUESS + 2);
}

#[test]
fn nan_samples_get_their_status_in_every_kind() {
    let model = Model::tsai();
    let ws = Ws::new(&model);
    // The cue kind (which reads no `b`): `cue_in_process_...` below.
    for kind in [Kind::Inverse, Kind::Forward, Kind::Fk] {
        let mut inputs = case_inputs(1, kind, 0.01, 4);
        inputs[1].b[3] = f64::NAN;
        inputs[2].t = f64::INFINITY;
        let out = ws.solve(&request(kind, 0), &inputs);
        let statuses: Vec<u32> = out.iter().map(|o| o.status).collect();
        let nan = Status::NonFiniteInput.code();
        assert_eq!(statuses, [0, nan, nan, 0], "{kind:?}");
        assert_eq!(out[1].detail_index, sgp_ipc::wire::column::B + 3, "{kind:?}");
        assert_eq!(out[2].detail_index, sgp_ipc::wire::column::T, "{kind:?}");
        assert!(out[1].a.iter().all(|v| *v == 0.0));
    }
}

/// Motion cueing in-process (`sgp_workspace_solve` with `SGP_KIND_CUE`,
/// `sgp_cue_sample`, `sgp_cue_answer_of`): the daemon's handler's answers
/// bit for bit, in windows; a NaN refused with `cued` 0 and the state kept;
/// the built-in tsai2000 (no neutral pose) answers `no_neutral`.
#[test]
fn cue_in_process_is_the_handlers_and_a_nan_keeps_the_state() {
    let path = format!("{}/../../tests/data/tsai2000_cue.toml", env!("CARGO_MANIFEST_DIR"));
    let mut m = ptr::null_mut();
    // SAFETY: a valid string and out-pointer.
    assert_eq!(unsafe { sgp_model_from_file(c(&path).as_ptr(), &mut m) }, sgp_result::SGP_OK, "{}", last_error());
    let cue_model = Model(m);
    let ws = Ws::new(&cue_model);
    let g = 9.8;
    let drive = sgp_core::maneuver::Maneuver::LaneChange.samples(g, 1.0 / SGP_CUE_RATE as f64).samples;
    let inputs: Vec<sgp_ipc::wire::SampleIn> = drive[900..1200].iter().map(sgp_ipc::wire::SampleIn::cue).collect();
    let mut from_c = vec![sgp_sample_in::default(); inputs.len()];
    for (k, v) in drive[900..1200].iter().enumerate() {
        let cv: sgp_vehicle_sample = *v;
        // SAFETY: valid pointers.
        assert_eq!(unsafe { sgp_cue_sample(&cv, &mut from_c[k]) }, sgp_result::SGP_OK);
    }
    assert_eq!(from_c, inputs);
    // sgp_core's cueing of the same stream, each platform sample solved.
    let core = sgp_core::platform_file::load_platform(&path).unwrap();
    let mut cws = sgp_core::cueing::CueWorkspace::new(&core, core.cueing(), 1.0 / SGP_CUE_RATE as f64).unwrap();
    let mut sws = sgp_core::Workspace::new(&core);
    let want: Vec<sgp_ipc::wire::SampleOut> = inputs
        .iter()
        .map(|s| {
            let cued = cws.step(&s.vehicle()).unwrap();
            let solved = sgp_core::substructure::solve(&core, &mut sws, &cued.sample);
            let sol = solved.as_ref().map(|_| sws.solution());
            let check = sol.ok().map(|x| sgp_core::limits::check(&core, &cued.sample.x, x));
            sgp_ipc::wire::SampleOut::cue(&cued, sol, check.as_ref())
        })
        .collect();
    let mut got = ws.solve(&request(Kind::Cue, flags::CUE_RESET), &from_c[..20]);
    for chunk in from_c[20..].chunks(7) {
        got.extend(ws.solve(&request(Kind::Cue, 0), chunk));
    }
    assert_same(&got, &want, "cue in-process, windows of 7");
    let answer = |o: &sgp_sample_out| {
        let mut a = sgp_cue_answer::default();
        // SAFETY: valid pointers.
        assert_eq!(unsafe { sgp_cue_answer_of(o, &mut a) }, sgp_result::SGP_OK);
        a
    };
    let last = answer(got.last().unwrap());
    assert_eq!((last.cued, last.status), (1, 0));
    assert_eq!(
        (last.x, last.tau, last.f_d),
        (
            got[299].a,
            <[f64; 6]>::try_from(&got[299].lambda[..6]).unwrap(),
            <[f64; 3]>::try_from(&got[299].lambda[12..15]).unwrap()
        )
    );
    // A NaN: refused, the state kept (the same chain again with it in the middle).
    let mut nan = from_c[150];
    nan.a[4] = f64::NAN;
    let stream = |samples: &[sgp_sample_in], reset: bool| -> Vec<sgp_sample_out> {
        let mut out = Vec::new();
        for (k, chunk) in samples.chunks(50).enumerate() {
            out.extend(ws.solve(&request(Kind::Cue, if reset && k == 0 { flags::CUE_RESET } else { 0 }), chunk));
        }
        out
    };
    let head = stream(&from_c[..150], true);
    let refused = answer(&ws.solve(&request(Kind::Cue, 0), &[nan])[0]);
    assert_eq!((refused.cued, refused.status, refused.detail_index), (0, Status::NonFiniteInput.code(), 5));
    assert!(refused.kappa.is_nan());
    let tail = stream(&from_c[150..], false);
    assert_same(&[head, tail].concat(), &want, "cue with a NaN in the middle");
    // No neutral pose.
    let plain = Ws::new(&Model::tsai());
    let none = answer(&plain.solve(&request(Kind::Cue, 0), &from_c[..1])[0]);
    assert_eq!((none.cued, none.status), (0, Status::NoNeutral.code()));
}
