//! The daemon's live statistics end to end, with the real `sgpd` and `sgp`:
//! the `N/stats` samples count every request and client exactly, a killed
//! client is shown gone and then dropped, `sgp top --once`/`--json` report
//! the same counts, the interactive view runs in a terminal (tmux), and
//! `sgpd --metrics` serves them to a real Prometheus and survives bad
//! clients.

use std::collections::BTreeMap;
use std::io::{Read, Write};
use std::net::TcpStream;
use std::time::{Duration, Instant};

use sgp_client::client::{Client, ClientOptions};
use sgp_core::{Case, Status};
use sgp_ipc::stats_wire::{self, Snapshot, StatsSubscriber};
use sgp_ipc::wait::WaitMode;
use sgp_ipc::wire::{Kind, SampleIn, SampleOut};
use sgp_tests::{bin, poll_until, serial, stderr, Scope};

const TIMEOUT: Duration = Duration::from_secs(5);

/// A subscriber of `service`'s statistics, in this process's root.
struct Stats {
    sub: StatsSubscriber,
    _svc: stats_wire::StatsService,
    _node: sgp_ipc::service::IpcNode,
}

impl Stats {
    fn open(service: &str) -> Self {
        let node = sgp_ipc::service::node(&format!("live-stats-test.{}", std::process::id())).unwrap();
        // The housekeeping thread creates the service just after the ready line.
        let (svc, ok) = poll_until(TIMEOUT, || stats_wire::open_stats(&node, service).ok(), Option::is_some);
        assert!(ok, "no statistics service for {service}");
        let svc = svc.unwrap();
        let sub = svc.subscriber_builder().create().unwrap();
        Self { sub, _svc: svc, _node: node }
    }

    /// The next sample (newer than any taken before).
    fn next(&self) -> Snapshot {
        let until = Instant::now() + TIMEOUT;
        loop {
            if let Some(s) = self.sub.receive().unwrap() {
                return Snapshot { daemon: *s.user_header(), clients: s.payload().to_vec() };
            }
            assert!(Instant::now() < until, "no statistics sample within {TIMEOUT:?}");
            std::thread::sleep(Duration::from_millis(2));
        }
    }

    /// The first sample for which `done` holds (within 10 s).
    fn until(&self, what: &str, done: impl Fn(&Snapshot) -> bool) -> Snapshot {
        let until = Instant::now() + Duration::from_secs(10);
        loop {
            let s = self.next();
            if done(&s) {
                return s;
            }
            assert!(Instant::now() < until, "{what}: never; last sample {s:#?}");
        }
    }
}

fn samples(n: usize) -> Vec<SampleIn> {
    Case::new(1).unwrap().samples(n).iter().map(SampleIn::inverse).collect()
}

/// Sends `requests` windows of `window` samples, `bad` of them with a NaN;
/// returns (samples sent, of them non-finite).
fn send(c: &mut Client, kind: Kind, requests: usize, window: usize, bad: usize) -> (u64, u64) {
    let base = samples(window);
    let mut out = vec![SampleOut::default(); window];
    let mut nan = 0;
    for r in 0..requests {
        let mut w = base.clone();
        if r < bad {
            w[0].a[2] = f64::NAN;
            nan += 1;
        }
        let h = c.call_window(kind, 0, &w, TIMEOUT, &mut out).unwrap();
        assert_eq!(h.count as usize, window);
    }
    ((requests * window) as u64, nan)
}

/// The rows of this process's clients, by requests answered.
fn ours(s: &Snapshot) -> BTreeMap<u64, stats_wire::ClientStats> {
    let me = u64::from(std::process::id());
    s.clients.iter().filter(|c| c.pid == me && c.gone == 0).map(|c| (c.requests, *c)).collect()
}

/// Three clients in this process (known requests, kinds, statuses) and two
/// `sgp load` processes: the published totals and the rows are exact.
fn loaded(scope: &Scope, extra_daemon_args: &[&str]) -> (sgp_tests::Daemon, Vec<Client>, Expected) {
    let mut args = vec!["--stats-period", "0.05", "--wait", "hybrid"];
    args.extend_from_slice(extra_daemon_args);
    let daemon = scope.daemon(&args);
    let service = scope.service.clone();
    let loads: Vec<_> = (0..2)
        .map(|_| {
            scope.spawn(
                &bin("sgp"),
                &["load", "--service", &service, "--case", "1", "--requests", "300", "--window", "4"],
                true,
            )
        })
        .collect();
    let options = |wait: WaitMode| ClientOptions { wait: wait.into(), ..Default::default() };
    let mut a = Client::connect(&service, options(WaitMode::Spin)).unwrap();
    let mut b = Client::connect(&service, options(WaitMode::Hybrid)).unwrap();
    let mut c = Client::connect(&service, options(WaitMode::Event)).unwrap();
    let (sa, _) = send(&mut a, Kind::Inverse, 120, 1, 0);
    let (sb, _) = send(&mut b, Kind::Inverse, 30, 8, 0);
    let (sc, nan) = send(&mut c, Kind::Inverse, 50, 2, 7);
    for l in loads {
        let o = l.finish(Duration::from_secs(60));
        assert!(o.status.success(), "sgp load: {}", stderr(&o));
    }
    let e = Expected {
        requests: 120 + 30 + 50 + 600,
        samples: sa + sb + sc + 2 * 300 * 4,
        non_finite: nan,
        rows: [(120, sa, 0, false), (30, sb, 0, true), (50, sc, nan, true)],
    };
    (daemon, vec![a, b, c], e)
}

#[derive(Debug, Clone, Copy)]
struct Expected {
    requests: u64,
    samples: u64,
    non_finite: u64,
    /// (requests, samples, non-finite samples, blocks) per in-process client.
    rows: [(u64, u64, u64, bool); 3],
}

#[test]
fn the_published_statistics_count_every_request_and_client_exactly() {
    let scope = Scope::in_process("live-stats").serial(180);
    let stats = Stats::open_after(&scope);
    let (daemon, clients, e) = loaded(&scope, &[]);
    let s = stats.until("all requests counted", |s| s.daemon.requests == e.requests);
    let d = &s.daemon;
    assert_eq!(d.samples, e.samples);
    assert_eq!(d.requests_by_kind[stats_wire::kind_slot(Kind::Inverse.code())], e.requests);
    assert_eq!(d.samples_by_kind[stats_wire::kind_slot(Kind::Inverse.code())], e.samples);
    assert_eq!(d.samples_by_status[Status::NonFiniteInput.code() as usize], e.non_finite);
    assert_eq!(d.samples_by_status[Status::Ok.code() as usize], e.samples - e.non_finite);
    assert_eq!(d.service_total.count + d.dropped_records, e.requests);
    assert_eq!(d.buckets_total.iter().sum::<u64>(), d.service_total.count);
    assert!(d.service_total.p50 > 0 && d.service_total.p50 <= d.service_total.p99, "{d:?}");
    assert_eq!(d.allocations_sgp, 0, "sgp's own allocations on the request thread");
    assert_eq!(d.period_ns, 50_000_000);
    // Every client here is a Rust client of the state page: each round trip
    // is counted (a client records it just after the daemon has counted the
    // answer: by the next period). A round trip holds its service time, so
    // its distribution lies above the service times' (the percentiles to
    // the round trips' 6.25 % buckets).
    let rt = stats.until("all round trips counted", |s| s.daemon.round_trip_total.count == e.requests).daemon;
    let (r, sv) = (&rt.round_trip_total, &rt.service_total);
    assert!(r.p50 <= r.p90 && r.p90 <= r.p99 && r.p99 <= r.p999 && r.p999 <= r.max, "{r:?}");
    assert!(r.p50 as f64 >= 0.9375 * sv.p50 as f64, "round trip p50 {r:?} below the service time's {sv:?}");
    assert!(r.sum > sv.sum, "round trips {r:?}, service {sv:?}");
    assert!(r.max as f64 >= 0.99 * sv.max as f64, "round trips {r:?}, service {sv:?}");
    // Exact bounds: windows of 64 forward-kinematics samples started cold,
    // back to back from a spinning client (the daemon still polls when the
    // next comes): the service time is most of a round trip. The round
    // trips' sum is at least the service times' (each holds its own) and
    // at most what this client measured around its calls.
    let spin = ClientOptions { wait: WaitMode::Spin.into(), ..Default::default() };
    let (mut fk, mut outer_ns) = (Client::connect(&scope.service, spin).unwrap(), 0u64);
    let model = sgp_core::Platform::preset("tsai2000").unwrap();
    let mut ws = sgp_core::Workspace::new(&model);
    let window: Vec<SampleIn> = Case::new(1)
        .unwrap()
        .samples(64)
        .iter()
        .map(|x| {
            sgp_core::substructure::solve(&model, &mut ws, x).unwrap();
            let l = &ws.limbs;
            SampleIn::fk(x.t, &sgp_core::forward_kinematics::LimbInput { d: l.d, d_dot: l.q_dot.z, d_ddot: l.q_ddot.z })
        })
        .collect();
    let mut out = vec![SampleOut::default(); window.len()];
    let fk_requests = 40;
    for _ in 0..fk_requests {
        let t0 = Instant::now();
        fk.call_window(Kind::Fk, sgp_ipc::wire::flags::FK_COLD, &window, TIMEOUT, &mut out).unwrap();
        outer_ns += t0.elapsed().as_nanos() as u64;
    }
    let after = stats
        .until("the cold fk round trips counted", |s| s.daemon.round_trip_total.count == e.requests + fk_requests)
        .daemon;
    let rt_sum = after.round_trip_total.sum - rt.round_trip_total.sum;
    let service_sum = after.service_total.sum - rt.service_total.sum;
    assert!(
        service_sum <= rt_sum && rt_sum <= outer_ns,
        "service {service_sum} ns <= round trips {rt_sum} ns <= measured around the calls {outer_ns} ns"
    );
    drop(fk);
    let rows = ours(&s);
    for (requests, samples, nan, blocks) in e.rows {
        let r = rows.get(&requests).unwrap_or_else(|| panic!("no row with {requests} requests: {rows:#?}"));
        assert_eq!((r.samples, r.samples_by_status[1], r.samples_by_status[0]), (samples, nan, samples - nan));
        assert_eq!(r.samples_by_kind[0], samples);
        assert_eq!(r.blocks == 1, blocks, "{r:?}");
        assert!(r.last_request_age_ns < 10_000_000_000);
        assert_ne!(stats_wire::whole(r.node_id), 0);
    }
    // The finished `sgp load` processes: shown gone once at most, then dropped.
    let s = stats.next();
    let s2 = stats.next();
    let me = u64::from(std::process::id());
    assert!(s2.clients.iter().all(|c| c.pid == me), "{:#?} then {:#?}", s.clients, s2.clients);
    assert_eq!(s2.daemon.clients as usize, s2.clients.len());
    drop(clients);
    let s = stats.until("the in-process clients dropped", |s| s.clients.is_empty());
    assert!(s.daemon.seq > s2.daemon.seq);
    // An idle daemon keeps publishing, with an empty last period.
    let idle = stats.next();
    assert_eq!((idle.daemon.service_period.count, idle.daemon.requests), (0, e.requests + fk_requests));
    daemon.stop();
}

impl Stats {
    fn open_after(scope: &Scope) -> StatsLater {
        StatsLater { service: scope.service.clone(), stats: std::cell::OnceCell::new() }
    }
}

/// A subscriber opened on first use (once the daemon runs).
struct StatsLater {
    service: String,
    stats: std::cell::OnceCell<Stats>,
}

impl std::ops::Deref for StatsLater {
    type Target = Stats;
    fn deref(&self) -> &Stats {
        self.stats.get_or_init(|| Stats::open(&self.service))
    }
}

#[test]
fn a_killed_client_is_shown_gone_within_two_periods_then_dropped() {
    let scope = Scope::in_process("live-stats-gone").serial(120);
    let daemon = scope.daemon(&["--stats-period", "0.1", "--max-clients", "4"]);
    let stats = Stats::open(&scope.service);
    let load = scope.spawn(
        &bin("sgp"),
        &["load", "--service", &scope.service, "--case", "1", "--duration", "60", "--rate", "500"],
        true,
    );
    let pid = u64::from(load.pid());
    stats.until("the load's row", |s| s.clients.iter().any(|c| c.pid == pid && c.requests > 10));
    load.signal(libc::SIGKILL);
    let _ = load.finish(Duration::from_secs(10));
    let killed = Instant::now();
    let gone = stats.until("the row gone", |s| s.clients.iter().any(|c| c.pid == pid && c.gone == 1));
    let took = killed.elapsed();
    assert!(took <= Duration::from_millis(200) + Duration::from_millis(150), "gone after {took:?} (period 100 ms)");
    let next = stats.next();
    assert!(next.clients.iter().all(|c| c.pid != pid), "dropped in the sample after: {:#?}", next.clients);
    assert!(next.daemon.seq > gone.daemon.seq);
    assert!(next.daemon.max_clients == 4 && next.daemon.clients == 0);
    daemon.stop();
}

// ---- sgp top --------------------------------------------------------------

fn top(scope: &Scope, args: &[&str]) -> std::process::Output {
    let mut all = vec!["top", "--service", &scope.service];
    all.extend_from_slice(args);
    scope.sgp(&all)
}

#[test]
fn top_once_and_json_report_the_counts_the_clients_sent() {
    let scope = Scope::in_process("top-once").serial(180);
    let stats = Stats::open_after(&scope);
    let (daemon, clients, e) = loaded(&scope, &[]);
    stats.until("all requests counted", |s| s.daemon.requests == e.requests);
    let o = top(&scope, &["--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let j: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let d = &j["daemons"][0];
    assert_eq!(d["service"], scope.service.as_str());
    assert_eq!(d["state"], "live");
    assert_eq!(d["serves"].as_str().map(|s| s.starts_with("tsai2000 (2a4bcacadc49")), Some(true), "{d}");
    assert_eq!(d["requests"].as_u64(), Some(e.requests));
    assert_eq!(d["samples"].as_u64(), Some(e.samples));
    assert_eq!(d["samples_by_status"]["non_finite_input"].as_u64(), Some(e.non_finite));
    assert_eq!(d["requests_by_kind"]["inverse"].as_u64(), Some(e.requests));
    assert_eq!(d["allocations"]["sgp"].as_u64(), Some(0));
    let me = u64::from(std::process::id());
    let rows: Vec<&serde_json::Value> =
        d["clients"].as_array().unwrap().iter().filter(|c| c["pid"].as_u64() == Some(me)).collect();
    for (requests, samples, nan, blocks) in e.rows {
        let r = rows.iter().find(|r| r["requests"].as_u64() == Some(requests)).unwrap_or_else(|| panic!("{rows:#?}"));
        assert_eq!(r["samples"].as_u64(), Some(samples));
        assert_eq!(r["samples_by_status"]["non_finite_input"].as_u64(), Some(nan));
        assert_eq!(r["blocks"].as_bool(), Some(blocks));
    }
    // The text frame: the daemon line and one row per client, by load.
    let o = top(&scope, &["--once", "--size", "220x30"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = String::from_utf8_lossy(&o.stdout).into_owned();
    assert!(text.contains(&format!("{}  tsai2000", scope.service)), "{text}");
    assert!(text.contains(&format!("requests {}  samples {}", e.requests, e.samples)), "{text}");
    for (requests, samples, ..) in e.rows {
        assert!(
            text.lines().any(|l| l.contains(&format!(" {requests} ")) && l.contains(&format!(" {samples} "))),
            "{text}"
        );
    }
    // A stopped daemon is told from an idle one.
    drop(clients);
    let pid = daemon.pid();
    daemon.proc.signal(libc::SIGSTOP);
    let (o, stopped) = poll_until(
        Duration::from_secs(5),
        || top(&scope, &["--json", "--timeout-ms", "1000"]),
        |o| String::from_utf8_lossy(&o.stdout).contains("\"state\":\"stopped\""),
    );
    // SAFETY: resumes the process this test stopped.
    unsafe { libc::kill(pid as i32, libc::SIGCONT) };
    assert!(
        stopped,
        "a daemon that stopped publishing is not reported stopped: {}",
        String::from_utf8_lossy(&o.stdout)
    );
    let o = top(&scope, &["--json"]);
    assert!(String::from_utf8_lossy(&o.stdout).contains("\"state\":\"live\""), "idle is live");
    daemon.stop();
    // No daemon at all: a clear error, exit 4.
    let o = scope.sgp(&["top", "--service", "sgp-test/nobody/here", "--once", "--timeout-ms", "300"]);
    assert_eq!(o.status.code(), Some(4));
    assert!(stderr(&o).contains("no statistics from an sgpd on `sgp-test/nobody/here`"), "{}", stderr(&o));
}

// ---- the interactive view, in tmux -----------------------------------------

fn tmux(socket: &str, args: &[&str]) -> String {
    let o = std::process::Command::new("tmux").arg("-L").arg(socket).args(args).output().expect("run tmux");
    String::from_utf8_lossy(&o.stdout).into_owned()
}

#[test]
fn top_draws_sorts_and_quits_in_a_terminal() {
    let _serial = serial("top-tmux", 120);
    if std::process::Command::new("tmux").arg("-V").output().is_err() {
        panic!("tmux is not installed (scripts/test.sh installs it)");
    }
    let scope = Scope::in_process("top-tmux");
    let daemon = scope.daemon(&["--stats-period", "0.1"]);
    let mut c = Client::connect(&scope.service, ClientOptions::default()).unwrap();
    send(&mut c, Kind::Inverse, 25, 1, 0);
    let socket = format!("sgp-top-test-{}", std::process::id());
    let sgp = bin("sgp");
    let cmd = format!(
        "env {}={} {} top --service {}; echo top-exit=$?; echo modes=$(stty -a | tr ' ' '\\n' | grep -x -e icanon -e -icanon -e echo -e -echo | tr '\\n' ' ')end; sleep 30",
        sgp_tests::ROOT_ENV,
        scope.root().display(),
        sgp.display(),
        scope.service
    );
    tmux(&socket, &["new-session", "-d", "-x", "200", "-y", "30", "-s", "top", &cmd]);
    let screen = || tmux(&socket, &["capture-pane", "-p", "-t", "top"]);
    let (s, drew) = poll_until(Duration::from_secs(10), screen, |s| s.contains("requests 25") && s.contains("[l]load"));
    assert!(drew, "the view did not draw: {s}");
    tmux(&socket, &["send-keys", "-t", "top", "p"]);
    let (s, sorted) = poll_until(Duration::from_secs(5), screen, |s| s.contains("[p]pid"));
    assert!(sorted, "no sort on p: {s}");
    tmux(&socket, &["send-keys", "-t", "top", "h"]);
    let (s, hist) = poll_until(Duration::from_secs(5), screen, |s| s.contains("service time, last period"));
    assert!(hist, "no histogram on h: {s}");
    // Idle is live; a daemon that stops publishing (SIGSTOP: it neither
    // answers nor publishes) is shown stopped after three periods (0.3 s),
    // and live again once it goes on.
    let daemon_line = |s: &str| s.lines().find(|l| l.contains(&scope.service)).unwrap_or_default().to_string();
    assert!(daemon_line(&s).contains(" live "), "an idle daemon is not shown live: {s}");
    let signal = |sig| {
        // SAFETY: kill(2) on our own child's pid.
        assert_eq!(unsafe { libc::kill(daemon.pid() as libc::pid_t, sig) }, 0, "kill({sig})");
    };
    signal(libc::SIGSTOP);
    let stopped_at = std::time::Instant::now();
    let (s, stopped) = poll_until(Duration::from_secs(10), screen, |s| daemon_line(s).contains(" stopped "));
    let took = stopped_at.elapsed();
    signal(libc::SIGCONT);
    assert!(stopped, "a SIGSTOPped daemon is not shown stopped: {s}");
    assert!(
        took >= Duration::from_millis(200),
        "shown stopped {took:?} after the stop: before three periods since its last sample"
    );
    let (s, live) = poll_until(Duration::from_secs(10), screen, |s| daemon_line(s).contains(" live "));
    assert!(live, "a continued daemon is not shown live again: {s}");
    tmux(&socket, &["send-keys", "-t", "top", "q"]);
    let (s, quit) = poll_until(Duration::from_secs(5), screen, |s| s.contains("top-exit=0") && s.contains("end"));
    tmux(&socket, &["kill-server"]);
    assert!(quit, "no exit on q: {s}");
    // The terminal is restored: out of the alternate screen (the view is
    // no longer on the screen), cooked mode again (stty: icanon, echo).
    assert!(!s.contains("[p]pid"), "the view is still on the screen: {s}");
    let modes = s.lines().find(|l| l.starts_with("modes=")).unwrap_or_default().trim();
    assert_eq!(modes, "modes=icanon echo end", "the terminal's modes after the view: {s}");
    drop(c);
    daemon.stop();
}

// ---- sgpd --metrics ---------------------------------------------------------

fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0").unwrap().local_addr().unwrap().port()
}

/// The value of the sample `series` (name and labels, exactly) in `text`.
fn value(text: &str, series: &str) -> Option<f64> {
    text.lines().find_map(|l| l.strip_prefix(series)?.strip_prefix(' ')?.parse().ok())
}

#[test]
fn metrics_serve_the_exact_counts_and_survive_bad_clients() {
    let scope = Scope::in_process("metrics").serial(180);
    let port = free_port();
    let addr = format!("127.0.0.1:{port}");
    let stats = Stats::open_after(&scope);
    let (daemon, clients, e) = loaded(&scope, &["--metrics", &addr]);
    stats.until("all requests counted", |s| s.daemon.requests == e.requests);
    let text = http_get(port, "/metrics").unwrap();
    assert_eq!(value(&text, "sgpd_requests_total{kind=\"inverse\"}"), Some(e.requests as f64), "{text}");
    assert_eq!(value(&text, "sgpd_samples_total{status=\"non_finite_input\"}"), Some(e.non_finite as f64));
    assert_eq!(value(&text, "sgpd_samples_total{status=\"ok\"}"), Some((e.samples - e.non_finite) as f64));
    assert_eq!(value(&text, "sgpd_request_thread_allocations_total{by=\"sgp\"}"), Some(0.0));
    assert!(text.contains("sgpd_build_info{version=\""), "{text}");
    assert!(text.contains("platform=\"tsai2000\",platform_hash=\"2a4bcacadc49"), "{text}");
    let me = std::process::id();
    for (requests, ..) in e.rows {
        assert!(
            text.lines().any(|l| l.starts_with("sgpd_client_requests_total{")
                && l.contains(&format!("pid=\"{me}\""))
                && l.ends_with(&format!(" {requests}"))),
            "{text}"
        );
    }
    // promtool's lint, when installed (scripts/test.sh installs it).
    if let Ok(mut p) = std::process::Command::new("promtool")
        .args(["check", "metrics"])
        .stdin(std::process::Stdio::piped())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
    {
        p.stdin.take().unwrap().write_all(text.as_bytes()).unwrap();
        let o = p.wait_with_output().unwrap();
        assert!(o.status.success(), "promtool check metrics: {}{}", String::from_utf8_lossy(&o.stdout), stderr(&o));
    } else {
        panic!("promtool is not installed (scripts/test.sh installs the prometheus package)");
    }

    // Bad clients: a scrape that never finishes its request, a thousand
    // connections at once, garbage. The daemon answers its clients
    // throughout, and the endpoint answers again once they are gone.
    let mut c = Client::connect(&scope.service, ClientOptions::default()).unwrap();
    let slow = TcpStream::connect(("127.0.0.1", port)).unwrap();
    (&slow).write_all(b"GET /metr").unwrap();
    let mut flood = Vec::new();
    for _ in 0..1000 {
        if let Ok(s) = TcpStream::connect(("127.0.0.1", port)) {
            flood.push(s);
        }
    }
    for s in flood.iter_mut().take(100) {
        let _ = s.write_all(b"\x00\xff\x13garbage\r\n\r\n");
    }
    let (sent, _) = send(&mut c, Kind::Inverse, 200, 1, 0);
    assert_eq!(sent, 200, "the daemon answered every request during the flood");
    drop(flood);
    let (r, ok) = poll_until(Duration::from_secs(10), || http_get(port, "/metrics"), Result::is_ok);
    assert!(ok, "the endpoint does not answer after the flood: {r:?}");
    let mut g = TcpStream::connect(("127.0.0.1", port)).unwrap();
    g.set_read_timeout(Some(TIMEOUT)).unwrap();
    g.write_all(b"\x16\x03\x01 not http at all\r\n\r\n").unwrap();
    let mut answer = String::new();
    let _ = g.read_to_string(&mut answer);
    assert!(answer.starts_with("HTTP/1.1 400"), "{answer}");
    drop(slow);

    // The address in use: a second daemon refuses to start, clearly, exit 4.
    let other = Scope::in_process("metrics-taken");
    let o = other.command(&bin("sgpd")).args(["--service", &other.service, "--metrics", &addr]).output().unwrap();
    assert_eq!(o.status.code(), Some(i32::from(sgp_ipc::exit::RUNTIME)), "{}", stderr(&o));
    assert!(stderr(&o).contains(&format!("--metrics {addr}: cannot listen")), "{}", stderr(&o));
    drop(clients);
    daemon.stop();
}

/// A platform with `[limits]` (tsai2000_limits.toml: case 6 breaks its
/// force and speed limits): the broken limits are counted per limit in the
/// published statistics and on the metrics endpoint, and per client, as
/// the offline limit checks count them, through single samples and windows.
#[test]
fn broken_limits_are_counted_per_limit_and_per_client() {
    let scope = Scope::in_process("live-limits").serial(180);
    let plat = sgp_tests::data("tsai2000_limits.toml");
    let model = sgp_core::platform_file::load_platform_file(&plat).unwrap();
    let samples = Case::new(6).unwrap().samples(201);
    let mut ws = sgp_core::Workspace::new(&model);
    let (mut by_limit, mut warned) = (BTreeMap::<&str, u64>::new(), 0u64);
    for s in &samples {
        if sgp_core::substructure::solve(&model, &mut ws, s).is_ok() {
            let flags = sgp_core::limits::check(&model, &s.x, ws.solution()).flags;
            warned += u64::from(flags != 0);
            for l in sgp_core::limits::LimitKind::in_flags(flags) {
                *by_limit.entry(l.name()).or_default() += 1;
            }
        }
    }
    assert!(by_limit.len() >= 2 && warned > 0, "case 6 breaks {by_limit:?}: the test misses its case");
    let port = free_port();
    let addr = format!("127.0.0.1:{port}");
    let stats = Stats::open_after(&scope);
    let daemon = scope.daemon(&["--platform", plat.to_str().unwrap(), "--stats-period", "0.05", "--metrics", &addr]);
    let mut c = Client::connect(&scope.service, ClientOptions::default()).unwrap();
    let inputs: Vec<SampleIn> = samples.iter().map(SampleIn::inverse).collect();
    let mut requests = 0;
    for (k, chunk) in inputs.chunks(7).enumerate() {
        // Every other chunk one sample at a time, the rest as windows.
        let windows: Vec<&[SampleIn]> = if k % 2 == 0 { chunk.chunks(1).collect() } else { vec![chunk] };
        for w in windows {
            let mut out = vec![SampleOut::default(); w.len()];
            c.call_window(Kind::Inverse, 0, w, TIMEOUT, &mut out).unwrap();
            requests += 1;
        }
    }
    let s = stats.until("all requests counted", |s| s.daemon.requests == requests);
    for slot in 0..stats_wire::LIMIT_SLOTS {
        if let Some(name) = stats_wire::limit_slot_name(slot) {
            let want = by_limit.get(name).copied().unwrap_or(0);
            assert_eq!(s.daemon.warnings_by_limit[slot], want, "{name}: {:?}", s.daemon.warnings_by_limit);
        }
    }
    let me = u64::from(std::process::id());
    let row = s.clients.iter().find(|r| r.pid == me && r.gone == 0).expect("this client's row");
    assert_eq!((row.requests, row.warnings), (requests, warned));
    let text = http_get(port, "/metrics").unwrap();
    for (name, n) in &by_limit {
        assert_eq!(value(&text, &format!("sgpd_limit_warnings_total{{limit=\"{name}\"}}")), Some(*n as f64), "{text}");
    }
    assert!(
        text.lines().any(|l| l.starts_with("sgpd_client_limit_warnings_total{")
            && l.contains(&format!("pid=\"{me}\""))
            && l.ends_with(&format!(" {warned}"))),
        "{text}"
    );
    drop(c);
    daemon.stop();
}

/// An HTTP GET of `path` on `port` (body of a 200).
fn http_get(port: u16, path: &str) -> Result<String, String> {
    let mut s = TcpStream::connect(("127.0.0.1", port)).map_err(|e| e.to_string())?;
    s.set_read_timeout(Some(TIMEOUT)).map_err(|e| e.to_string())?;
    write!(s, "GET {path} HTTP/1.0\r\nHost: 127.0.0.1\r\n\r\n").map_err(|e| e.to_string())?;
    let mut text = String::new();
    s.read_to_string(&mut text).map_err(|e| e.to_string())?;
    match text.split_once("\r\n\r\n") {
        Some((head, body)) if head.starts_with("HTTP/1.1 200") || head.starts_with("HTTP/1.0 200") => {
            Ok(body.to_string())
        }
        _ => Err(text),
    }
}

fn url_encode(q: &str) -> String {
    q.bytes()
        .map(|b| match b {
            b'A'..=b'Z' | b'a'..=b'z' | b'0'..=b'9' | b'_' | b'-' | b'.' => (b as char).to_string(),
            _ => format!("%{b:02X}"),
        })
        .collect()
}

/// The value of PromQL `query` from Prometheus' HTTP API (None: no result).
fn prom_query(port: u16, query: &str) -> Option<f64> {
    let body = http_get(port, &format!("/api/v1/query?query={}", url_encode(query))).ok()?;
    let j: serde_json::Value = serde_json::from_str(&body).ok()?;
    j["data"]["result"][0]["value"][1].as_str()?.parse().ok()
}

#[test]
fn a_real_prometheus_scrapes_the_counts_the_clients_sent() {
    let scope = Scope::in_process("prometheus").serial(240);
    let (metrics_port, web_port) = (free_port(), free_port());
    let addr = format!("127.0.0.1:{metrics_port}");
    let stats = Stats::open_after(&scope);
    let (daemon, clients, e) = loaded(&scope, &["--metrics", &addr]);
    stats.until("all requests counted", |s| s.daemon.requests == e.requests);
    let dir = std::env::temp_dir().join(format!("sgp-prometheus-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let config = dir.join("prometheus.yml");
    std::fs::write(
        &config,
        format!(
            "global:\n  scrape_interval: 1s\n  evaluation_interval: 1s\nscrape_configs:\n  - job_name: sgpd\n    static_configs:\n      - targets: ['{addr}']\n"
        ),
    )
    .unwrap();
    let mut prom = scope.spawn(
        std::path::Path::new("prometheus"),
        &[
            &format!("--config.file={}", config.display()),
            &format!("--storage.tsdb.path={}", dir.join("data").display()),
            &format!("--web.listen-address=127.0.0.1:{web_port}"),
        ],
        true,
    );
    prom.wait_stderr("Server is ready to receive web requests.", Duration::from_secs(60));
    let want = [
        ("sgpd_requests_total{kind=\"inverse\"}", e.requests),
        ("sgpd_samples_total{status=\"non_finite_input\"}", e.non_finite),
        ("sgpd_samples_total{status=\"ok\"}", e.samples - e.non_finite),
        ("sum(sgpd_kind_samples_total)", e.samples),
        ("sgpd_request_thread_allocations_total{by=\"sgp\"}", 0),
        ("sgpd_service_time_seconds_count", e.requests),
    ];
    for (query, n) in want {
        let (got, ok) = poll_until(Duration::from_secs(20), || prom_query(web_port, query), |v| *v == Some(n as f64));
        assert!(ok, "Prometheus: {query} = {got:?}, the clients sent {n}");
    }
    let me = std::process::id();
    for (requests, ..) in e.rows {
        let q = format!("count(sgpd_client_requests_total{{pid=\"{me}\"}} == {requests})");
        let (got, ok) = poll_until(Duration::from_secs(10), || prom_query(web_port, &q), |v| *v == Some(1.0));
        assert!(ok, "Prometheus: {q} = {got:?}");
    }
    let up = prom_query(web_port, "up{job=\"sgpd\"}");
    assert_eq!(up, Some(1.0));
    prom.signal(libc::SIGTERM);
    let _ = prom.finish(Duration::from_secs(20));
    let _ = std::fs::remove_dir_all(&dir);
    drop(clients);
    daemon.stop();
}
