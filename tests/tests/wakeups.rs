//! No wake-up that nobody waits for, and none lost (the state page,
//! `sgp_ipc::state`): a client skips its request-ready notify while the
//! daemon polls, and the daemon notifies only clients blocked on their
//! listener; a client or daemon that blocks is still woken every time.
//! Counted on both sides: the client's notifies, the daemon's wake-ups and
//! blocking waits (its `--stats-json` summary). And the daemon's count of
//! requests found right after a wait slice ran out unwoken, each way: a
//! foreign client's requests sent without their notify are counted; a wait
//! ended early (the daemon stopped and continued) is not, nor a notify
//! that came late (while the daemon was stopped past its slice).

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

/// What `receive` gives for request `seq`, polled without a pause; fails
/// the test when nothing came within 5 s.
fn spin_for_answer<T>(seq: u64, mut receive: impl FnMut() -> Option<T>) -> T {
    let started = Instant::now();
    loop {
        if let Some(answer) = receive() {
            return answer;
        }
        assert!(started.elapsed() < Duration::from_secs(5), "request {seq} was not answered");
        std::hint::spin_loop();
    }
}

/// `n` requests to a daemon that blocks at once (`--wait event`) from a
/// foreign client that sends without the request-ready notify it needs (no
/// state page, no listener), each sent when the answer to the one before
/// is back, then `after_send` (given the daemon's pid); returns when each
/// was sent and answered, and the daemon's summary after it stopped.
/// Nothing may be lost.
fn unnotified_requests(test: &str, n: u64, after_send: impl Fn(u32)) -> (Vec<(Instant, Instant)>, serde_json::Value) {
    use sgp_ipc::wire::{Kind, RequestHeader, SampleIn};
    let scope = Scope::in_process(test).serial(60);
    let json = sgp_tests::scratch_dir("wakeups", test).join("stats.json");
    let daemon = scope.daemon(&["--wait", "event", "--stats-json", json.to_str().unwrap()]);
    let node = sgp_ipc::service::node("sgp-test-unnotified").unwrap();
    let rr = sgp_ipc::service::open_request_response(&node, &scope.service).unwrap();
    let port = rr.client_builder().create().unwrap();
    let sample = SampleIn::inverse(&Case::new(1).unwrap().samples(3)[1]);
    let times = (1..=n)
        .map(|seq| {
            let mut loan = port.loan_slice_uninit(1).unwrap();
            loan.payload_mut()[0].write(sample);
            *loan.user_header_mut() = RequestHeader { seq, tag: 5, kind: Kind::Inverse.code(), ..Default::default() };
            let started = Instant::now();
            // SAFETY: the one element was written above. No notify follows.
            let pending = unsafe { loan.assume_init() }.send().unwrap();
            after_send(daemon.pid());
            let answer = spin_for_answer(seq, || pending.receive().unwrap().map(|r| *r.user_header()));
            assert_eq!((answer.seq, answer.tag, answer.status), (seq, 5, 0));
            (started, Instant::now())
        })
        .collect();
    drop(port);
    daemon.stop();
    (times, stats(&json))
}

/// Requests sent without their notify to a daemon blocked on its listener
/// wait for the end of its wait slice and are answered then, and the
/// daemon counts each one it found right after a slice that ran out
/// unwoken (`slice_expired_on_work`): the counter the tests above hold at
/// 0 for clients that follow the protocol does count.
#[test]
fn requests_sent_without_a_notify_wait_for_the_slice_and_are_counted() {
    let n = 10;
    let (times, s) = unnotified_requests("wake-unnotified", n, |_| {});
    let counted = s["slice_expired_on_work"].as_u64().unwrap();
    let took: Vec<Duration> = times.iter().map(|(sent, answered)| *answered - *sent).collect();
    eprintln!("{n} requests without a notify: answered in {took:?}, {counted} found after a whole wait slice");
    // Each request after the first comes just after the daemon began a new
    // wait (it had just answered), so nearly all are counted (10 of 10 on
    // an idle host and with three busy loops on its two cores); one that
    // meets a poll, or a wait that ends early, is not.
    assert!((1..=n).contains(&counted), "{counted} of {n} requests counted as found after a wait slice: {s}");
    assert_eq!(s["requests"].as_u64(), Some(n), "{s}");
}

/// A blocking wait that ends early without a wake-up is not a slice that
/// ran out: the daemon is stopped and continued (SIGSTOP, SIGCONT) right
/// after each request without a notify, which ends its wait at once
/// (Linux returns EINTR from a blocking wait so resumed), so it finds the
/// request early; none of those may be counted in `slice_expired_on_work`.
#[test]
fn a_wait_ended_early_without_a_wake_up_is_not_counted_as_a_slice() {
    use sgp_ipc::wait::WAIT_SLICE;
    // More requests than the other test: the first few may come while the
    // daemon is still busy (its waits then run whole, on a loaded host).
    let n = 30;
    let (times, s) = unnotified_requests("wake-early", n, |pid| {
        // SAFETY: kill has no memory preconditions; the pid is our child's.
        unsafe {
            libc::kill(pid as i32, libc::SIGSTOP);
            libc::kill(pid as i32, libc::SIGCONT);
        }
    });
    let counted = s["slice_expired_on_work"].as_u64().unwrap();
    // The wait before request k is found began after request k - 1 was
    // found, so after it was sent: request k can count only where its
    // answer came a whole slice or more after k - 1 was sent (whatever the
    // load); the first request may meet a wait of any age.
    let spans: Vec<Duration> = times.windows(2).map(|w| w[1].1 - w[0].0).collect();
    let whole = spans.iter().filter(|&&d| d >= WAIT_SLICE).count() as u64;
    eprintln!(
        "{n} requests, the daemon stopped and continued after each: from the send before to the answer {spans:?}, \
         {counted} counted"
    );
    assert!(whole <= n / 2, "the stop and continue did not end the daemon's waits early: {spans:?}");
    assert!(
        counted <= 1 + whole,
        "{counted} early finds counted as after a whole wait slice (at most {}): {s}",
        1 + whole
    );
    assert_eq!(s["requests"].as_u64(), Some(n), "{s}");
}

/// A notify that comes while the daemon cannot run, stopped (SIGSTOP) in
/// its wait past the wait slice, is a wake-up that came late, not one
/// lost: the daemon finds it pending when it runs again (SIGCONT), and the
/// request it announced is not counted in `slice_expired_on_work`.
#[test]
fn a_notify_that_comes_while_the_daemon_is_stopped_past_its_slice_is_not_counted() {
    use sgp_ipc::wait::WAIT_SLICE;
    use sgp_ipc::wire::{Kind, RequestHeader, SampleIn};
    let scope = Scope::in_process("wake-late").serial(60);
    let json = sgp_tests::scratch_dir("wakeups", "wake-late").join("stats.json");
    let daemon = scope.daemon(&["--wait", "event", "--stats-json", json.to_str().unwrap()]);
    let pid = daemon.pid() as i32;
    let node = sgp_ipc::service::node("sgp-test-late").unwrap();
    let rr = sgp_ipc::service::open_request_response(&node, &scope.service).unwrap();
    let port = rr.client_builder().create().unwrap();
    let events = sgp_ipc::service::open_events(&node, &sgp_ipc::service::request_ready_name(&scope.service)).unwrap();
    let notifier = events.notifier_builder().create().unwrap();
    let sample = SampleIn::inverse(&Case::new(1).unwrap().samples(3)[1]);
    let n = 5;
    for seq in 1..=n {
        // SAFETY: kill has no memory preconditions; the pid is our child's.
        unsafe { libc::kill(pid, libc::SIGSTOP) };
        // The scenario itself, not a readiness wait: the daemon's slice
        // runs out while it cannot run.
        std::thread::sleep(2 * WAIT_SLICE);
        let mut loan = port.loan_slice_uninit(1).unwrap();
        loan.payload_mut()[0].write(sample);
        *loan.user_header_mut() = RequestHeader { seq, tag: 6, kind: Kind::Inverse.code(), ..Default::default() };
        // SAFETY: the one element was written above.
        let pending = unsafe { loan.assume_init() }.send().unwrap();
        notifier.notify().unwrap();
        // SAFETY: as above.
        unsafe { libc::kill(pid, libc::SIGCONT) };
        let answer = spin_for_answer(seq, || pending.receive().unwrap().map(|r| *r.user_header()));
        assert_eq!((answer.seq, answer.status), (seq, 0));
    }
    drop((port, notifier));
    daemon.stop();
    let s = stats(&json);
    assert_eq!(s["requests"].as_u64(), Some(n), "{s}");
    assert_eq!(s["slice_expired_on_work"].as_u64(), Some(0), "late notifies counted as lost: {s}");
}
