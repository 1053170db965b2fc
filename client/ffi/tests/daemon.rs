//! The daemon path of the C API, through its entry points, against a real
//! `sgpd`: every kind in windows, call and submit/wait/poll, answers bit
//! for bit the offline handler's; the platform check at connect; no daemon,
//! a stopped daemon (timeout) and a SIGKILLed one (daemon gone), each a
//! distinct result code within its timeout; the in-flight limits; a client
//! used on another thread.

mod common;

use std::ptr;
use std::time::{Duration, Instant};

use common::{assert_same, c, case_inputs, last_error, offline, request, Model};
use sgp::*;
use sgp_ipc::wire::Kind;
use sgp_tests::Scope;

/// A connected client, freed on drop.
#[derive(Debug)]
struct Client(*mut sgp_client);

impl Client {
    fn connect(service: &str, options: &sgp_client_options) -> Result<Self, (sgp_result, String)> {
        let mut cl = ptr::null_mut();
        let s = c(service);
        // SAFETY: valid string, options and out-pointer.
        match unsafe { sgp_client_connect(s.as_ptr(), options, &mut cl) } {
            sgp_result::SGP_OK => Ok(Client(cl)),
            r => {
                assert!(cl.is_null());
                Err((r, last_error()))
            }
        }
    }

    fn call(
        &self,
        req: &sgp_request,
        samples: &[sgp_sample_in],
        timeout: Duration,
    ) -> Result<Vec<sgp_sample_out>, sgp_result> {
        let mut out = vec![sgp_sample_out::default(); samples.len()];
        let mut h = sgp_response_header::default();
        // SAFETY: a live client on this thread, valid slices.
        let r = unsafe {
            sgp_client_call(
                self.0,
                req,
                samples.as_ptr(),
                samples.len(),
                timeout.as_nanos() as u64,
                out.as_mut_ptr(),
                out.len(),
                &mut h,
            )
        };
        match r {
            sgp_result::SGP_OK => {
                assert_eq!((h.count as usize, h.kind), (samples.len(), req.kind));
                Ok(out)
            }
            r => Err(r),
        }
    }

    fn submit(&self, req: &sgp_request, samples: &[sgp_sample_in]) -> Result<u64, sgp_result> {
        let mut seq = 0;
        // SAFETY: a live client on this thread, valid slices.
        match unsafe { sgp_client_submit(self.0, req, samples.as_ptr(), samples.len(), &mut seq) } {
            sgp_result::SGP_OK => Ok(seq),
            r => Err(r),
        }
    }

    fn wait(&self, seq: u64, out: &mut [sgp_sample_out]) -> sgp_result {
        // SAFETY: a live client on this thread, valid slice.
        unsafe { sgp_client_wait(self.0, seq, 2_000_000_000, out.as_mut_ptr(), out.len(), ptr::null_mut()) }
    }

    fn poll(&self, out: &mut [sgp_sample_out], h: &mut sgp_response_header) -> sgp_result {
        // SAFETY: a live client on this thread, valid slice and header.
        unsafe { sgp_client_poll(self.0, out.as_mut_ptr(), out.len(), h) }
    }
}

impl Drop for Client {
    fn drop(&mut self) {
        // SAFETY: made by the library, freed once, on its thread.
        assert_eq!(unsafe { sgp_client_free(self.0) }, sgp_result::SGP_OK);
    }
}

fn options(model: Option<&Model>) -> sgp_client_options {
    // SAFETY: zeroed is a valid sgp_client_options (integers, bool false, bytes).
    let mut o = unsafe { std::mem::zeroed::<sgp_client_options>() };
    // SAFETY: writable.
    assert_eq!(unsafe { sgp_client_options_default(&mut o) }, sgp_result::SGP_OK);
    if let Some(m) = model {
        o.require_platform = true;
        // SAFETY: a live model, 32 writable bytes.
        assert_eq!(unsafe { sgp_model_hash(m.0, o.platform_hash.as_mut_ptr()) }, sgp_result::SGP_OK);
    }
    o
}

const TIMEOUT: Duration = Duration::from_secs(2);

#[test]
fn every_kind_through_the_daemon_is_the_offline_answer_bit_for_bit() {
    let scope = Scope::in_process("ffi-answers").serial(120);
    let _daemon = scope.daemon(&[]);
    let model = Model::tsai();
    let o = options(Some(&model));
    for kind in Kind::ALL {
        for window in [1, 8, 64] {
            // A client of its own: the daemon's forward-kinematics warm start starts cold.
            let client = Client::connect(&scope.service, &o).expect("connect");
            let inputs = case_inputs(2, kind, 0.003, 128);
            let want = offline(kind, 0, &inputs, window);
            let mut got = Vec::new();
            for chunk in inputs.chunks(window) {
                got.extend(
                    client
                        .call(&request(kind, 0), chunk, TIMEOUT)
                        .unwrap_or_else(|r| panic!("{r:?}: {}", last_error())),
                );
            }
            assert_same(&got, &want, &format!("{kind:?} x {window}, call"));
            // Pipelined: submit up to 8, then wait in order, or poll.
            let client = Client::connect(&scope.service, &o).expect("connect");
            let mut got = vec![sgp_sample_out::default(); inputs.len()];
            for (group, outs) in inputs.chunks(window * 4).zip(got.chunks_mut(window * 4)) {
                let seqs: Vec<u64> =
                    group.chunks(window).map(|w| client.submit(&request(kind, 0), w).unwrap()).collect();
                for (seq, out) in seqs.iter().zip(outs.chunks_mut(window)) {
                    assert_eq!(client.wait(*seq, out), sgp_result::SGP_OK, "{}", last_error());
                }
            }
            assert_same(&got, &want, &format!("{kind:?} x {window}, submit/wait"));
        }
    }
    // Poll: the answers of any request answered, by seq.
    let client = Client::connect(&scope.service, &o).expect("connect");
    let samples = case_inputs(5, Kind::Inverse, 0.01, 8);
    let want = offline(Kind::Inverse, 0, &case_inputs(5, Kind::Inverse, 0.01, 8), 1);
    let seqs: Vec<u64> =
        samples.iter().map(|s| client.submit(&request(Kind::Inverse, 0), std::slice::from_ref(s)).unwrap()).collect();
    assert_eq!(client.submit(&request(Kind::Inverse, 0), &samples[..1]), Err(sgp_result::SGP_TOO_MANY_IN_FLIGHT));
    let mut answered = vec![None; samples.len()];
    let deadline = Instant::now() + TIMEOUT;
    while answered.iter().any(Option::is_none) {
        assert!(Instant::now() < deadline, "answers missing: {answered:?}");
        let mut out = [sgp_sample_out::default(); 1];
        let mut h = sgp_response_header::default();
        match client.poll(&mut out, &mut h) {
            sgp_result::SGP_OK => {
                let k = seqs.iter().position(|s| *s == h.seq).expect("a seq sent");
                assert!(answered[k].replace(out[0]).is_none(), "seq {} twice", h.seq);
            }
            sgp_result::SGP_NOT_READY => std::hint::spin_loop(),
            r => panic!("{r:?}: {}", last_error()),
        }
    }
    let got: Vec<sgp_sample_out> = answered.into_iter().flatten().collect();
    assert_same(&got, &want, "poll");
    let mut out = [sgp_sample_out::default(); 1];
    let mut h = sgp_response_header::default();
    assert_eq!(client.poll(&mut out, &mut h), sgp_result::SGP_NOT_READY);
    assert_eq!(client.wait(12345, &mut out), sgp_result::SGP_NOTHING_IN_FLIGHT);
    // A window and a buffer too short for it: refused before sending.
    let seq = client.submit(&request(Kind::Inverse, 0), &samples[..4]).unwrap();
    assert_eq!(client.wait(seq, &mut out), sgp_result::SGP_BAD_LENGTH);
    assert!(last_error().contains(&format!("request {seq} has 4 samples")), "{}", last_error());
    let mut four = [sgp_sample_out::default(); 4];
    assert_eq!(client.wait(seq, &mut four), sgp_result::SGP_OK, "{}", last_error());
    // The daemon's platform, as its service says.
    let mut hash = [0u8; 32];
    // SAFETY: a live client, 32 writable bytes.
    assert_eq!(unsafe { sgp_client_platform_hash(client.0, hash.as_mut_ptr()) }, sgp_result::SGP_OK);
    assert_eq!(hash, o.platform_hash);
}

#[test]
fn the_platform_is_checked_at_connect() {
    let scope = Scope::in_process("ffi-platform").serial(60);
    let _daemon = scope.daemon(&[]);
    let mut other = options(None);
    other.require_platform = true;
    other.platform_hash = [7; 32];
    let (r, e) = Client::connect(&scope.service, &other).unwrap_err();
    assert_eq!(r, sgp_result::SGP_PLATFORM_MISMATCH, "{e}");
    assert!(e.contains("tsai2000") && e.contains(&scope.service), "{e}");
    let echo = Scope::in_process("ffi-platform-echo");
    let _echo = echo.daemon(&["--echo"]);
    let model = Model::tsai();
    let (r, e) = Client::connect(&echo.service, &options(Some(&model))).unwrap_err();
    assert_eq!(r, sgp_result::SGP_PLATFORM_UNKNOWN, "{e}");
    let any = Client::connect(&echo.service, &options(None)).expect("any platform");
    let mut hash = [0u8; 32];
    // SAFETY: a live client, 32 writable bytes.
    assert_eq!(unsafe { sgp_client_platform_hash(any.0, hash.as_mut_ptr()) }, sgp_result::SGP_PLATFORM_UNKNOWN);
}

#[test]
fn no_daemon_a_stopped_one_and_a_killed_one_are_told_apart_within_the_timeout() {
    let scope = Scope::in_process("ffi-dead").serial(90);
    let mut o = options(None);
    o.connect_timeout_ns = 200_000_000;
    let started = Instant::now();
    let (r, e) = Client::connect(&scope.service, &o).unwrap_err();
    let waited = started.elapsed();
    assert_eq!(r, sgp_result::SGP_NO_DAEMON, "{e}");
    assert!(waited >= Duration::from_millis(200) && waited < Duration::from_secs(2), "{waited:?}");
    assert!(e.contains(&scope.service), "{e}");

    let daemon = scope.daemon(&[]);
    let client = Client::connect(&scope.service, &o).expect("connect");
    let samples = case_inputs(1, Kind::Inverse, 0.01, 1);
    let req = request(Kind::Inverse, 0);
    client.call(&req, &samples, TIMEOUT).expect("answer");
    let timeout = Duration::from_millis(300);
    // Stopped: alive, but no answer: a timeout.
    daemon.proc.signal(libc::SIGSTOP);
    let started = Instant::now();
    assert_eq!(client.call(&req, &samples, timeout), Err(sgp_result::SGP_TIMEOUT));
    let waited = started.elapsed();
    assert!(waited >= timeout && waited < timeout + Duration::from_millis(200), "timeout after {waited:?}");
    assert!(last_error().contains("the daemon is alive"), "{}", last_error());
    daemon.proc.signal(libc::SIGCONT);
    client.call(&req, &samples, TIMEOUT).expect("answer after SIGCONT");
    // Killed: the daemon is gone, told within the timeout.
    daemon.kill();
    let started = Instant::now();
    assert_eq!(client.call(&req, &samples, timeout), Err(sgp_result::SGP_DAEMON_GONE));
    let waited = started.elapsed();
    assert!(waited < timeout + Duration::from_millis(200), "daemon gone after {waited:?}");
    assert!(last_error().contains("gone"), "{}", last_error());
    // Back: reconnect.
    let _again = scope.daemon(&[]);
    // SAFETY: a live client on this thread.
    assert_eq!(unsafe { sgp_client_reconnect(client.0) }, sgp_result::SGP_OK, "{}", last_error());
    let want = offline(Kind::Inverse, 0, &case_inputs(1, Kind::Inverse, 0.01, 1), 1);
    assert_same(&client.call(&req, &samples, TIMEOUT).expect("answer"), &want, "after reconnect");
}

/// A daemon killed and restarted between two calls, none in flight: the
/// next call reaches the new daemon (no error, no reconnect), and
/// `sgp_client_server_changes` counts that its answer came from another
/// daemon; a NULL out-pointer is refused.
#[test]
fn a_daemon_restarted_between_two_calls_is_counted() {
    let scope = Scope::in_process("ffi-restart-between").serial(60);
    let daemon = scope.daemon(&[]);
    let client = Client::connect(&scope.service, &options(None)).expect("connect");
    let samples = case_inputs(1, Kind::Inverse, 0.01, 1);
    let req = request(Kind::Inverse, 0);
    let want = offline(Kind::Inverse, 0, &samples, 1);
    let changes = || {
        let mut n = u64::MAX;
        // SAFETY: a live client on this thread, a writable u64.
        assert_eq!(unsafe { sgp_client_server_changes(client.0, &mut n) }, sgp_result::SGP_OK, "{}", last_error());
        n
    };
    assert_same(&client.call(&req, &samples, TIMEOUT).expect("answer"), &want, "before");
    assert_eq!(changes(), 0);
    daemon.kill();
    let _again = scope.daemon(&[]);
    assert_same(&client.call(&req, &samples, TIMEOUT).expect("answer"), &want, "after the restart");
    assert_eq!(changes(), 1);
    assert_same(&client.call(&req, &samples, TIMEOUT).expect("answer"), &want, "again");
    assert_eq!(changes(), 1);
    // SAFETY: a live client; NULL is refused, not written.
    assert_eq!(unsafe { sgp_client_server_changes(client.0, ptr::null_mut()) }, sgp_result::SGP_NULL_ARGUMENT);
}

/// A raw client pointer sent to another thread (the test of the thread check).
struct Sent(*mut sgp_client);
// SAFETY: only to show that the library refuses to use it there.
unsafe impl Send for Sent {}

#[test]
fn a_client_is_refused_on_another_thread() {
    let scope = Scope::in_process("ffi-thread").serial(60);
    let _daemon = scope.daemon(&[]);
    let client = Client::connect(&scope.service, &options(None)).expect("connect");
    let sent = Sent(client.0);
    let (call, free, e) = std::thread::spawn(move || {
        let sent = sent;
        let samples = [sgp_sample_in::default()];
        let mut out = [sgp_sample_out::default()];
        // SAFETY: a live client; the library must refuse it on this thread.
        let call = unsafe {
            sgp_client_call(
                sent.0,
                &request(Kind::Inverse, 0),
                samples.as_ptr(),
                1,
                1000,
                out.as_mut_ptr(),
                1,
                ptr::null_mut(),
            )
        };
        let e = last_error();
        // SAFETY: as above: refused, not freed.
        let free = unsafe { sgp_client_free(sent.0) };
        (call, free, e)
    })
    .join()
    .unwrap();
    assert_eq!((call, free), (sgp_result::SGP_WRONG_THREAD, sgp_result::SGP_WRONG_THREAD));
    assert!(e.contains("another thread"), "{e}");
    // Still usable on its own thread.
    let samples = case_inputs(1, Kind::Inverse, 0.01, 1);
    client.call(&request(Kind::Inverse, 0), &samples, TIMEOUT).expect("answer");
}
