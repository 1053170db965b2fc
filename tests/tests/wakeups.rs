//! No wake-up that nobody waits for, and none lost (the state page,
//! `sgp_ipc::state`): a client skips its request-ready notify while the
//! daemon polls, and the daemon notifies only clients blocked on their
//! listener; a client or daemon that blocks is still woken every time.
//! Counted on both sides: the client's notifies, the daemon's wake-ups and
//! blocking waits (its `--stats-json` summary).

use std::time::{Duration, Instant};

use sgp_client::client::{Client, ClientOptions};
use sgp_core::Case;
use sgp_ipc::wait::{WaitMode, WaitPolicy};
use sgp_tests::Scope;

/// The daemon's summary after it stopped.
fn stats(path: &std::path::Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// A round trip this long waited for a wait slice (20 ms): a lost wake-up.
const SLOW: Duration = Duration::from_millis(15);

/// Runs `n` requests of `client` (after 20 unmeasured ones); returns the
/// client's notifies over the measured ones, the slowest round trip and
/// how many took [`SLOW`] or longer.
fn run(c: &mut Client, n: usize, gap: Duration) -> (u64, Duration, u64) {
    let samples = Case::new(2).unwrap().samples(n + 20);
    let t = Duration::from_secs(2);
    for s in &samples[..20] {
        c.solve(s, t).unwrap();
    }
    let before = c.notifies();
    let (mut slowest, mut slow) = (Duration::ZERO, 0);
    for s in &samples[20..] {
        let start = Instant::now();
        c.solve(s, t).unwrap();
        let took = start.elapsed();
        slowest = slowest.max(took);
        slow += (took >= SLOW) as u64;
        let until = Instant::now() + gap;
        while Instant::now() < until {
            std::hint::spin_loop();
        }
    }
    (c.notifies() - before, slowest, slow)
}

#[test]
fn a_polling_daemon_and_a_polling_client_wake_nobody() {
    let scope = Scope::in_process("wake-polling").serial(60);
    let json = sgp_tests::scratch_dir("wakeups", "polling").join("stats.json");
    // Both hybrid with a spin window far longer than the run: they poll
    // throughout, yet each has a listener it could block on.
    let daemon = scope.daemon(&["--wait", "hybrid", "--spin-us", "10000000", "--stats-json", json.to_str().unwrap()]);
    let wait = WaitPolicy::new(WaitMode::Hybrid, Duration::from_secs(10));
    let mut c = Client::connect(&scope.service, ClientOptions { wait, ..Default::default() }).unwrap();
    assert_eq!(c.has_state_page(), (true, true));
    let (notifies, _, _) = run(&mut c, 2000, Duration::ZERO);
    drop(c);
    daemon.stop();
    let s = stats(&json);
    assert_eq!(notifies, 0, "the client notified a polling daemon");
    assert_eq!(s["notifies"].as_u64(), Some(0), "the daemon woke a polling client: {s}");
    assert_eq!(s["blocking_waits"].as_u64(), Some(0), "{s}");
    assert_eq!(s["requests"].as_u64(), Some(2020), "{s}");
}

#[test]
fn a_blocking_daemon_and_client_are_woken_every_time() {
    let scope = Scope::in_process("wake-event").serial(60);
    let json = sgp_tests::scratch_dir("wakeups", "event").join("stats.json");
    let daemon = scope.daemon(&["--wait", "event", "--stats-json", json.to_str().unwrap()]);
    let mut c =
        Client::connect(&scope.service, ClientOptions { wait: WaitMode::Event.into(), ..Default::default() }).unwrap();
    assert_eq!(c.has_state_page(), (true, true));
    let n = 300;
    let (notifies, slowest, slow) = run(&mut c, n, Duration::ZERO);
    let late = c.slice_expired_on_response();
    drop(c);
    daemon.stop();
    let s = stats(&json);
    assert_eq!(notifies, n as u64, "every request to a blocking daemon is notified");
    // Responses woke the blocked client, except those that arrived before
    // it raised its flag (it looks once more after raising it): at most
    // one wake-up per request.
    let woken = s["notifies"].as_u64().unwrap();
    assert!(woken > 0 && woken <= n as u64 + 20, "{woken} wake-ups for {n} requests: {s}");
    assert!(s["blocking_waits"].as_u64().unwrap() > 0, "{s}");
    // A lost wake-up would cost a whole wait slice (20 ms) on either side;
    // each side counts the work it found right after a slice ran out
    // unwoken. (A slow round trip alone may be a descheduled process.)
    eprintln!("slowest round trip {slowest:?}, {slow} of {SLOW:?} or more");
    assert_eq!(late, 0, "{late} responses waited for the client's wait slice");
    assert_eq!(s["slice_expired_on_work"].as_u64(), Some(0), "requests waited for the daemon's wait slice: {s}");
}

/// The daemon spins 100 us after each request and the client waits 0-290 us
/// between requests: requests arrive as it stops spinning, many exactly
/// at the hand-over. None may wait for a wait slice: the daemon looks once
/// more after lowering its flag, the client notifies when it sees it low.
/// The daemon counts the polls that found requests right after a wait
/// that its slice ended, no wake-up received (`slice_expired_on_work`):
/// a lost wake-up, told apart from a round trip that was slow because a
/// process was descheduled on a busy machine (printed, not asserted).
/// (The race itself is too narrow to hit often across processes: the
/// handshake is tested at full speed in `sgp_ipc::state`'s unit tests.)
#[test]
fn requests_at_the_daemons_hand_over_are_not_lost() {
    let scope = Scope::in_process("wake-handover").serial(120);
    let json = sgp_tests::scratch_dir("wakeups", "handover").join("stats.json");
    let daemon = scope.daemon(&["--wait", "hybrid", "--spin-us", "100", "--stats-json", json.to_str().unwrap()]);
    let mut c =
        Client::connect(&scope.service, ClientOptions { wait: WaitMode::Spin.into(), ..Default::default() }).unwrap();
    let (mut skipped, mut sent, mut slow) = (0, 0, 0);
    for round in 0..30u64 {
        let gap = Duration::from_micros(round * 10);
        let (notifies, _, slow_ones) = run(&mut c, 100, gap);
        skipped += 100 - notifies;
        sent += 100;
        slow += slow_ones;
    }
    drop(c);
    daemon.stop();
    let s = stats(&json);
    let blocked = s["blocking_waits"].as_u64().unwrap();
    let lost = s["slice_expired_on_work"].as_u64().unwrap();
    eprintln!(
        "{sent} requests: {skipped} notifies skipped, the daemon blocked {blocked} times, \
         {slow} round trips of {SLOW:?} or more, {lost} found after a whole wait slice"
    );
    assert!(skipped > 0 && skipped < sent, "the test must reach both sides of the hand-over ({skipped} of {sent})");
    assert!(blocked > 100, "the daemon must block often ({blocked})");
    assert_eq!(lost, 0, "{lost} times requests waited for a wait slice: {s}");
}

/// A foreign client that sends without the request-ready notify a blocked
/// daemon needs (no state page, no listener): each request waits for the
/// end of the daemon's wait slice and is answered then, nothing lost, and
/// the daemon counts each one it found right after a slice that ran out
/// unwoken (`slice_expired_on_work`): the counter the tests above hold at
/// 0 for clients that follow the protocol does count.
#[test]
fn requests_sent_without_a_notify_wait_for_the_slice_and_are_counted() {
    use sgp_ipc::wire::{Kind, RequestHeader, SampleIn};
    let scope = Scope::in_process("wake-unnotified").serial(60);
    let json = sgp_tests::scratch_dir("wakeups", "unnotified").join("stats.json");
    let daemon = scope.daemon(&["--wait", "event", "--stats-json", json.to_str().unwrap()]);
    let node = sgp_ipc::service::node("sgp-test-unnotified").unwrap();
    let rr = sgp_ipc::service::open_request_response(&node, &scope.service).unwrap();
    let port = rr.client_builder().create().unwrap();
    let sample = SampleIn::inverse(&Case::new(1).unwrap().samples(3)[1]);
    let n = 10;
    let mut slowest = Duration::ZERO;
    for seq in 1..=n {
        let mut loan = port.loan_slice_uninit(1).unwrap();
        loan.payload_mut()[0].write(sample);
        *loan.user_header_mut() = RequestHeader { seq, tag: 5, kind: Kind::Inverse.code(), ..Default::default() };
        let started = Instant::now();
        // SAFETY: the one element was written above. No notify follows.
        let pending = unsafe { loan.assume_init() }.send().unwrap();
        let answer = loop {
            if let Some(r) = pending.receive().unwrap() {
                break *r.user_header();
            }
            assert!(started.elapsed() < Duration::from_secs(5), "request {seq} was not answered");
            std::hint::spin_loop();
        };
        slowest = slowest.max(started.elapsed());
        assert_eq!((answer.seq, answer.tag, answer.status), (seq, 5, 0));
    }
    drop(port);
    daemon.stop();
    let s = stats(&json);
    let counted = s["slice_expired_on_work"].as_u64().unwrap();
    eprintln!("{n} requests without a notify: slowest answer {slowest:?}, {counted} found after a whole wait slice");
    // Each request after the first comes just after the daemon began a new
    // wait (it had just answered); one may still meet a poll.
    assert!((n / 2..=n).contains(&counted), "{counted} of {n} requests counted as found after a wait slice: {s}");
    assert_eq!(s["requests"].as_u64(), Some(n), "{s}");
}
