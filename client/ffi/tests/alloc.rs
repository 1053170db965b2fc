//! No allocation after set-up, through the C entry points, with the
//! project's counting allocator: the in-process solve of every kind in
//! windows, and the daemon calls (call, submit + wait, submit + poll) of
//! every kind against a real sgpd, where iceoryx2's own allocations are
//! counted apart (`sgp_core::alloc_count::foreign`) and only sgp's must be 0;
//! and a retime run (`sgp_retime_run`, `sgp_retime_samples`, `sgp_retime_check`)
//! allocates nothing once the workspace's sample vector has its size
//! (docs/c-api.md "Retime": its only growth), nor does a failed run.

mod common;

use std::ptr;

use common::{c, case_inputs, last_error, request, Model, Ws};
use sgp::*;
use sgp_core::alloc_count::{counts, CountingAllocator};
use sgp_ipc::wire::Kind;
use sgp_tests::Scope;

#[global_allocator]
static ALLOCATOR: CountingAllocator = CountingAllocator;

#[test]
fn an_in_process_solve_allocates_nothing() {
    let model = Model::tsai();
    let ws = Ws::new(&model);
    for kind in Kind::ALL {
        for window in [1, 8, 64] {
            let samples = case_inputs(3, kind, 0.002, 256);
            let mut out = vec![sgp_sample_out::default(); window];
            let req = request(kind, 0);
            // Warm-up (nothing is lazily made, but the first call is not counted).
            assert_eq!(ws.solve_into(&req, &samples[..window], &mut out), sgp_result::SGP_OK);
            let before = counts();
            let mut ok = 0;
            for chunk in samples.chunks_exact(window) {
                ok += (ws.solve_into(&req, chunk, &mut out) == sgp_result::SGP_OK) as usize;
            }
            let a = counts() - before;
            assert_eq!(ok, samples.len() / window);
            assert_eq!((a.ours, a.theirs), (0, 0), "{kind:?} x {window}: sgp_workspace_solve allocated");
        }
    }
    // The counter counts: set-up allocates.
    let before = counts();
    drop(Ws::new(&model));
    assert!((counts() - before).ours > 0, "the counting allocator is not installed");
}

#[test]
fn a_retime_run_allocates_nothing_once_its_samples_fit() {
    let model = Model::tsai();
    let (mut rt, mut path) = (ptr::null_mut(), ptr::null_mut());
    let limits =
        sgp_retime_limits { force_min: -40.0, force_max: 40.0, speed_max: 1.0, use_force: true, use_speed: true };
    let weak = sgp_retime_limits { force_min: -5.0, force_max: 5.0, ..limits };
    let mut out = vec![sgp_retimed_sample::default(); 2000];
    let checked: Vec<sgp_motion_sample> = sgp_core::Case::new(4).unwrap().samples(201);
    let mut check = std::mem::MaybeUninit::<sgp_timing_check>::uninit();
    let (mut count, mut report) = (0, std::mem::MaybeUninit::<sgp_retime_report>::uninit());
    // SAFETY (every call below): live handles, valid pointers, buffers of the capacities given.
    unsafe {
        assert_eq!(sgp_retime_new(model.0, 500, &mut rt), sgp_result::SGP_OK, "{}", last_error());
        assert_eq!(sgp_path_from_case(1, &mut path), sgp_result::SGP_OK);
        let run = |limits: &sgp_retime_limits, out: &mut [sgp_retimed_sample], count: &mut usize, report| {
            sgp_retime_run(rt, path, limits, 1e-3, out.as_mut_ptr(), out.len(), count, report)
        };
        // The first run grows the workspace's vector.
        assert_eq!(run(&limits, &mut out, &mut count, report.as_mut_ptr()), sgp_result::SGP_OK, "{}", last_error());
        assert_eq!(
            sgp_retime_check(rt, checked.as_ptr(), checked.len(), &limits, check.as_mut_ptr()),
            sgp_result::SGP_OK
        );
        let before = counts();
        assert_eq!(run(&limits, &mut out, &mut count, report.as_mut_ptr()), sgp_result::SGP_OK);
        assert_eq!(run(&limits, &mut out[..10], &mut count, report.as_mut_ptr()), sgp_result::SGP_BUFFER_TOO_SMALL);
        assert_eq!(sgp_retime_samples(rt, out.as_mut_ptr(), out.len(), &mut count), sgp_result::SGP_OK);
        assert_eq!(
            sgp_retime_check(rt, checked.as_ptr(), checked.len(), &limits, check.as_mut_ptr()),
            sgp_result::SGP_OK
        );
        assert_eq!(run(&weak, &mut out, &mut count, report.as_mut_ptr()), sgp_result::SGP_RETIME_INFEASIBLE);
        let a = counts() - before;
        assert_eq!((a.ours, a.theirs), (0, 0), "a retime run allocated");
        assert!(count == 0 && last_error().contains("no timing keeps"), "{}", last_error());
        sgp_path_free(path);
        sgp_retime_free(rt);
    }
}

#[test]
fn a_daemon_call_allocates_nothing_of_sgp() {
    let scope = Scope::in_process("ffi-alloc").serial(120);
    let _daemon = scope.daemon(&["--wait", "spin"]);
    let mut cl = ptr::null_mut();
    // SAFETY: zeroed is a valid sgp_client_options; then filled by the library.
    let mut o = unsafe { std::mem::zeroed::<sgp_client_options>() };
    // SAFETY: valid pointers.
    unsafe {
        assert_eq!(sgp_client_options_default(&mut o), sgp_result::SGP_OK);
        o.wait = sgp_wait_mode::SGP_WAIT_SPIN as u32;
        let s = c(&scope.service);
        assert_eq!(sgp_client_connect(s.as_ptr(), &o, &mut cl), sgp_result::SGP_OK, "{}", last_error());
    }
    let timeout = 2_000_000_000;
    for kind in Kind::ALL {
        for window in [1, 8] {
            let samples = case_inputs(3, kind, 0.002, 400);
            let mut out = vec![sgp_sample_out::default(); window];
            let mut h = sgp_response_header::default();
            let req = request(kind, 0);
            let mut run = |chunks: &mut dyn Iterator<Item = &[sgp_sample_in]>| {
                let mut ok = 0;
                for chunk in chunks {
                    // SAFETY: a live client on this thread, valid slices.
                    unsafe {
                        let r = sgp_client_call(
                            cl,
                            &req,
                            chunk.as_ptr(),
                            window,
                            timeout,
                            out.as_mut_ptr(),
                            window,
                            &mut h,
                        );
                        ok += (r == sgp_result::SGP_OK) as usize;
                        let mut seq = 0;
                        let r = sgp_client_submit(cl, &req, chunk.as_ptr(), window, &mut seq);
                        assert_eq!(r, sgp_result::SGP_OK);
                        let r = sgp_client_wait(cl, seq, timeout, out.as_mut_ptr(), window, &mut h);
                        ok += (r == sgp_result::SGP_OK) as usize;
                        let r = sgp_client_submit(cl, &req, chunk.as_ptr(), window, &mut seq);
                        assert_eq!(r, sgp_result::SGP_OK);
                        while sgp_client_poll(cl, out.as_mut_ptr(), window, &mut h) == sgp_result::SGP_NOT_READY {}
                        ok += (h.seq == seq) as usize;
                    }
                }
                ok
            };
            // Warm-up: the first requests set up connections inside iceoryx2.
            run(&mut samples.chunks_exact(window).take(20));
            let before = counts();
            let ok = run(&mut samples.chunks_exact(window));
            let a = counts() - before;
            let requests = 3 * (samples.len() / window);
            assert_eq!(ok, requests, "{}", last_error());
            eprintln!("{kind:?} x {window}: sgp {} allocations, iceoryx2 {} in {requests} requests", a.ours, a.theirs);
            assert_eq!(a.ours, 0, "{kind:?} x {window}: sgp allocated {} times in {requests} requests", a.ours);
            assert!(a.theirs > 0, "iceoryx2's allocations were not counted");
        }
    }
    // SAFETY: made by the library, freed on its thread.
    assert_eq!(unsafe { sgp_client_free(cl) }, sgp_result::SGP_OK);
}
