//! `sgp bench` end to end with the real binaries (sgp, sgpd, the echo
//! server and worker processes): counts, files and exit codes, not speed.
//! Every run uses its own service name, in its own process group, under a
//! watchdog that kills the whole group after 60 s.

use std::path::PathBuf;
use std::process::Output;
use std::time::Duration;

mod common;
use common::{require_sgpd, sgp_within, stderr, stdout};

use sgp_ipc::latency::read_hgrm;

fn service(name: &str) -> String {
    format!("sgp-test/bench-cli/{}/{name}", std::process::id())
}

fn dir(name: &str) -> PathBuf {
    sgp_tests::scratch_dir("bench-cli", name)
}

/// Runs `sgp ARGS` under the watchdog, `sgpd` beside it.
fn sgp(args: &[&str]) -> Output {
    require_sgpd();
    sgp_within(args)
}

/// Runs `sgp bench --spawn-daemon --service S ARGS`, S a service of its own named `name`.
fn bench_spawned(name: &str, args: &[&str]) -> Output {
    let service = service(name);
    let mut all = vec!["bench", "--spawn-daemon", "--service", &service];
    all.extend_from_slice(args);
    sgp(&all)
}

/// Panics unless `stdout` holds every one of `wants`.
fn assert_contains(stdout: &str, wants: &[&str]) {
    for want in wants {
        assert!(stdout.contains(want), "stdout lacks `{want}`:\n{stdout}");
    }
}

fn text(o: &Output) -> (String, String) {
    (stdout(o), stderr(o))
}

/// stdout and stderr of a run that exited with `code` (else a panic showing both).
#[track_caller]
fn exited(o: &Output, code: i32) -> (String, String) {
    let (stdout, stderr) = text(o);
    assert_eq!(o.status.code(), Some(code), "{stdout}\n{stderr}");
    (stdout, stderr)
}

#[test]
fn spawned_daemon_run_counts_and_files() {
    let d = dir("files");
    let plot = d.join("plot.svg");
    let hgrm = d.join("hgrm");
    let out = bench_spawned(
        "files",
        &[
            "--requests",
            "2000",
            "--warmup",
            "100",
            "--hgrm-out",
            hgrm.to_str().unwrap(),
            "--plot",
            plot.to_str().unwrap(),
        ],
    );
    let (stdout, _) = exited(&out, 0);
    assert_contains(&stdout, &[
        "1 client, closed loop",
        "responses (daemon): 2000 samples sent in 2000 requests, 2000 ok, 0 failed status, 0 lost (no answer within the timeout), 0 mis-routed",
        "client heap allocations per request (daemon, measured loop): sgp 0 (0.000)",
        "daemon (sgpd: its own count over its whole run, warm-ups included, 2100 requests: sgp 0 (0.00 per request)",
        "hgrm files: 3 in",
    ]);
    let row = stdout.lines().find(|l| l.starts_with("daemon round trip")).expect("a round-trip row");
    assert!(row.trim_end().ends_with(" 2000"), "{row}");
    for name in ["daemon-rtt.hgrm", "daemon-service.hgrm", "daemon-ipc.hgrm"] {
        let h = read_hgrm(&std::fs::read_to_string(hgrm.join(name)).unwrap()).unwrap();
        assert_eq!(h.total_count, 2000, "{name}");
        assert_eq!(h.rows.last().unwrap().quantile, 1.0, "{name}");
    }
    let svg = std::fs::read_to_string(&plot).unwrap();
    assert!(svg.starts_with("<svg"));
    for label in ["percentile distribution", "latency over time", "daemon round trip", "99.9%"] {
        assert!(svg.contains(label), "svg lacks {label}");
    }
    assert!(std::fs::read_to_string(hgrm.join("sgpd.log")).unwrap().contains("2100 requests"));
    // The daemon's JSON summary (sgpd --stats-json), which the report's allocation line comes from.
    let stats: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(hgrm.join("sgpd-stats.json")).unwrap()).unwrap();
    assert_eq!((stats["requests"].as_u64(), stats["by_status"]["ok"].as_u64()), (Some(2100), Some(2100)), "{stats}");
    assert_eq!(stats["allocations"]["ours"].as_u64(), Some(0), "{stats}");
    assert!(stats["service_time"]["p50"].as_u64().is_some() && stats["uptime_s"].as_f64().is_some(), "{stats}");
}

/// The number before ` samples/s` on the `throughput:` line.
fn samples_per_second(stdout: &str, target: &str) -> f64 {
    let line = stdout.lines().find(|l| l.starts_with("throughput: ")).expect("a throughput line");
    let at = line.find(&format!(" samples/s ({target}: ")).unwrap_or_else(|| panic!("no {target} in {line}"));
    let start = line[..at].rfind(' ').unwrap() + 1;
    line[start..at].parse().unwrap_or_else(|_| panic!("{line}"))
}

/// Every kind, in windows: every sample answered ok (the forward and fk
/// inputs come from the inverse solve of the same trajectory, so a failure
/// status would be a wrong answer), the counts in samples and requests, the
/// daemon's own count of both, and the offline baseline beside the
/// throughput. Two clients for fk: the worker processes get the kind and
/// window too, and each keeps its own warm start.
#[test]
fn every_kind_in_windows() {
    for (kind, window, clients) in [("inverse", 8, 1), ("forward", 64, 1), ("fk", 7, 2)] {
        let d = dir(&format!("kind-{kind}"));
        let out = bench_spawned(
            &format!("kind-{kind}"),
            &[
                "--kind",
                kind,
                "--window",
                &window.to_string(),
                "--clients",
                &clients.to_string(),
                "--requests",
                "300",
                "--warmup",
                "10",
                "--hgrm-out",
                d.to_str().unwrap(),
            ],
        );
        let (stdout, stderr) = text(&out);
        assert_eq!(out.status.code(), Some(0), "{kind}: {stdout}\n{stderr}");
        let (requests, samples) = (300 * clients, 300 * clients * window);
        for want in [
            format!("{kind} requests of {window} samples (platform tsai2000)"),
            format!("responses (daemon): {samples} samples sent in {requests} requests, {samples} ok, 0 failed status, 0 lost"),
            format!("the same windows of {window}"),
            "client heap allocations per request (daemon, measured loop): sgp 0 (0.000)".to_string(),
        ] {
            assert!(stdout.contains(&want), "{kind}: stdout lacks `{want}`:\n{stdout}");
        }
        assert!(samples_per_second(&stdout, "daemon") > 0.0);
        let stats: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(d.join("sgpd-stats.json")).unwrap()).unwrap();
        let all = requests + 10 * clients;
        assert_eq!(
            (stats["requests"].as_u64(), stats["samples"].as_u64(), stats["by_status"]["ok"].as_u64()),
            (Some(all as u64), Some((all * window) as u64), Some((all * window) as u64)),
            "{kind}: {stats}"
        );
    }
}

#[test]
fn several_paced_clients_against_daemon_and_raw() {
    let d = dir("raw");
    let out = bench_spawned(
        "raw",
        &[
            "--raw",
            "--clients",
            "2",
            "--rate",
            "2000",
            "--requests",
            "400",
            "--blocks",
            "4",
            "--warmup",
            "50",
            "--uncorrected",
            "--hgrm-out",
            d.to_str().unwrap(),
        ],
    );
    let (stdout, _) = exited(&out, 0);
    assert_contains(&stdout, &[
        "2 clients, 2000 Hz",
        "in 4 blocks",
        "latency from the intended send time",
        "daemon round trip, merged",
        "raw round trip, uncorrected",
        "  client 2",
        "ratio daemon/raw: p50 ",
        "responses (daemon): 800 samples sent in 800 requests, 800 ok, 0 failed status, 0 lost (no answer within the timeout), 0 mis-routed",
        "responses (raw): 800 samples sent in 800 requests, 800 ok, 0 failed status, 0 lost (no answer within the timeout), 0 mis-routed",
        "deadline misses (answer later than 500 us after due): daemon ",
        "throughput: ",
        " samples/s (daemon: ",
        "offline: ",
    ]);
    let ratio = stdout.lines().find(|l| l.starts_with("ratio daemon/raw:")).unwrap();
    let numbers: Vec<f64> = ratio.split_whitespace().filter_map(|w| w.parse().ok()).collect();
    assert_eq!(numbers.len(), 7, "{ratio}");
    assert!(numbers.iter().all(|r| *r > 0.0 && r.is_finite()), "{ratio}");
    for name in ["daemon-rtt-client1.hgrm", "daemon-rtt-client2.hgrm", "raw-rtt.hgrm", "raw-rtt-uncorrected.hgrm"] {
        let h = read_hgrm(&std::fs::read_to_string(d.join(name)).unwrap()).unwrap();
        let want = if name.contains("client") { 400 } else { 800 };
        assert_eq!(h.total_count, want, "{name}");
    }
}

/// The figures of the `scraped/unscraped round trip:` line: ratios p50,
/// p99, scrapes, failed, bytes per scrape.
fn scrape_figures(stdout: &str) -> (f64, f64, u64, u64, u64) {
    let line = stdout.lines().find(|l| l.starts_with("scraped/unscraped round trip: ")).expect("a scrape line");
    let after = |key: &str| {
        let at = line.find(key).unwrap_or_else(|| panic!("no `{key}` in {line}")) + key.len();
        line[at..].split([' ', ';', ',', '(']).find(|w| !w.is_empty()).unwrap().to_string()
    };
    let bytes = line[..line.find(" B per scrape").expect(line)].rsplit(' ').next().unwrap().parse().unwrap_or(0);
    // `...blocks): N (F failed), ...`
    let counts: Vec<&str> = line[line.find("blocks): ").expect(line) + 9..].split_whitespace().take(2).collect();
    (
        after("p50 ").parse().unwrap(),
        after("p99 ").parse().unwrap(),
        counts[0].parse().unwrap(),
        counts[1].trim_start_matches('(').parse().unwrap(),
        bytes,
    )
}

/// `--scrape`: the scraped daemon is a third target with its own rows and
/// files, the scraper ran during its blocks (at least one scrape each, none
/// failed, a Prometheus body each time), and the daemon allocated nothing
/// of its own with its endpoint scraped.
#[test]
fn the_daemon_scraped_and_unscraped_in_one_run() {
    let d = dir("scrape");
    let out = bench_spawned(
        "scrape",
        &["--scrape", "50ms", "--requests", "2000", "--blocks", "2", "--hgrm-out", d.to_str().unwrap()],
    );
    let (stdout, _) = exited(&out, 0);
    assert_contains(&stdout, &[
        "scraped (the same daemon, GET http://127.0.0.1:",
        "/metrics every 50 ms)",
        "in 2 blocks",
        "responses (daemon): 2000 samples sent in 2000 requests, 2000 ok, 0 failed status",
        "responses (scraped): 2000 samples sent in 2000 requests, 2000 ok, 0 failed status",
        "client heap allocations per request (scraped, measured loop): sgp 0 (0.000)",
        // 2 targets x (2000 + 2 blocks x 1000 warm-ups).
        "daemon (sgpd: its own count over its whole run, warm-ups included, 8000 requests: sgp 0 (0.00 per request)",
    ]);
    for target in ["daemon", "scraped"] {
        let row = stdout.lines().find(|l| l.starts_with(&format!("{target} round trip"))).expect("a row");
        assert!(row.trim_end().ends_with(" 2000"), "{row}");
        assert!(stdout.lines().any(|l| l.starts_with(&format!("{target} service time"))), "{stdout}");
        let h = read_hgrm(&std::fs::read_to_string(d.join(format!("{target}-rtt.hgrm"))).unwrap()).unwrap();
        assert_eq!(h.total_count, 2000, "{target}");
    }
    let (p50, p99, scrapes, failed, bytes) = scrape_figures(&stdout);
    assert!(p50 > 0.0 && p50.is_finite() && p99 > 0.0 && p99.is_finite(), "{stdout}");
    assert!(scrapes >= 2, "fewer scrapes than scraped blocks: {stdout}");
    assert_eq!(failed, 0, "{stdout}");
    // The body names at least every family of docs/metrics.md's table.
    assert!(bytes > 2000, "{stdout}");
}

/// Several clients: each worker process measures the scraped target too.
#[test]
fn scraping_with_several_clients() {
    let out = bench_spawned(
        "scrape-clients",
        &["--scrape", "20ms", "--clients", "2", "--requests", "300", "--blocks", "3", "--warmup", "50"],
    );
    let (stdout, _) = exited(&out, 0);
    assert!(stdout.contains("responses (scraped): 600 samples sent in 600 requests, 600 ok"), "{stdout}");
    assert!(stdout.contains("scraped round trip, merged"), "{stdout}");
    let (_, _, scrapes, failed, _) = scrape_figures(&stdout);
    assert!(scrapes >= 3 && failed == 0, "{stdout}");
}

/// `--scrape` needs an endpoint: a spawned daemon's, or --metrics-addr
/// (which needs --scrape); a spawned daemon that cannot bind it is a run
/// error with sgpd's own message.
#[test]
fn scraping_needs_an_address_that_answers() {
    let out = sgp(&["bench", "--scrape", "100ms", "--requests", "10"]);
    let (_, stderr) = exited(&out, 2);
    assert!(stderr.contains("--scrape needs") && stderr.contains("--metrics-addr ADDR"), "{stderr}");
    let out = sgp(&["bench", "--metrics-addr", "127.0.0.1:9", "--requests", "10"]);
    assert_eq!(out.status.code(), Some(2), "{}", text(&out).1);
    // A port already taken: sgpd cannot bind it, and the run says so.
    let taken = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let addr = taken.local_addr().unwrap().to_string();
    let out = bench_spawned("scrape-taken", &["--scrape", "100ms", "--metrics-addr", &addr, "--requests", "10"]);
    let (_, stderr) = exited(&out, 4);
    assert!(
        stderr.contains("cannot start sgpd") && stderr.contains(&format!("--metrics {addr}: cannot listen")),
        "{stderr}"
    );
}

#[test]
fn budgets_exit_3_when_exceeded_and_0_when_held() {
    let common = ["bench", "--spawn-daemon", "--requests", "300", "--warmup", "20"];
    let s = service("budget-broken");
    let out = sgp(&[&common[..], &["--service", &s, "--budget", "p50=1ns,max=100s"]].concat());
    let (stdout, stderr) = exited(&out, 3);
    assert!(stderr.contains("latency budget exceeded: p50 = "), "{stderr}");
    assert!(stderr.contains("> 1 ns"), "{stderr}");
    assert!(!stderr.contains("max ="), "only the broken entry is named: {stderr}");
    assert!(stdout.contains("budget (daemon round trip): p50 = "), "{stdout}");

    let s = service("budget-held");
    let out = sgp(&[&common[..], &["--service", &s, "--budget", "p99=100s,max=100s"]].concat());
    let (stdout, _) = exited(&out, 0);
    assert!(stdout.contains("p99 = ") && stdout.contains("<= 100 s"), "{stdout}");
}

/// `--kind cue`: windows of 64 vehicle samples (the delivered motion of
/// case 1) through a spawned daemon at the requests' rate, wrapping around
/// the inputs (the wrapping request resets the stream: no `bad_time_step`),
/// every sample ok, nothing allocated by sgp; then the cueing step's cost
/// of both algorithms offline.
#[test]
fn the_cue_kind_runs_through_the_daemon_and_reports_both_algorithms() {
    let platform = format!("{}/../../tests/data/tsai2000_cue.toml", env!("CARGO_MANIFEST_DIR"));
    let out = bench_spawned(
        "kind-cue",
        &["--kind", "cue", "--platform", &platform, "--window", "64", "--requests", "40", "--warmup", "2"],
    );
    let (stdout, _) = exited(&out, 0);
    assert_contains(
        &stdout,
        &[
            "cue requests of 64 samples",
            "responses (daemon): 2560 samples sent in 40 requests, 2560 ok, 0 failed status, 0 lost",
            "client heap allocations per request (daemon, measured loop): sgp 0 (0.000)",
            "sgp 0 (0.00 per request)",
            "cue step, sgp (offline, one sample per call, ",
            "cue step, classical (offline, one sample per call, ",
            "steps, each step's least of ",
            "steps, every step of every round): p50 ",
        ],
    );
    // Each step's least over the rounds is at most its time in any round,
    // so no percentile of the least line exceeds the every-step line's.
    for alg in ["sgp", "classical"] {
        let figures = |what: &str| -> Vec<f64> {
            let line = stdout
                .lines()
                .find(|l| l.starts_with(&format!("cue step, {alg} ")) && l.contains(what))
                .unwrap_or_else(|| panic!("no `{what}` line for {alg}:\n{stdout}"));
            let tail = &line[line.find("): ").expect("figures") + 3..];
            tail.split_whitespace().filter_map(|w| w.parse().ok()).collect()
        };
        let (least, all) = (figures("least of"), figures("every step of every round"));
        assert_eq!(least.len(), 4, "{least:?}");
        assert!(least.iter().zip(&all).all(|(l, a)| l <= a), "{alg}: least {least:?} against all {all:?}");
    }
}

#[test]
fn bad_input_exits_2_and_a_missing_daemon_4() {
    for args in [
        &["bench", "--budget", "p99=20"][..],
        &["bench", "--rate", "0"],
        &["bench", "--cpu", "a,b"],
        &["bench", "--plot", "x.pdf"],
        &["bench", "--requests", "3", "--raw"],
        // The built-in tsai2000 has no neutral pose: nothing to cue.
        &["bench", "--kind", "cue"],
    ] {
        let out = sgp(args);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {}", text(&out).1);
    }
    let out = sgp(&["bench", "--service", &service("nobody"), "--requests", "10"]);
    let (_, stderr) = exited(&out, 4);
    assert!(stderr.contains("no sgpd serves"), "{stderr}");
}

#[test]
fn raw_only_needs_no_daemon() {
    let out = sgp(&["bench", "--raw-only", "--requests", "500", "--warmup", "10", "--wait", "spin"]);
    let (stdout, _) = exited(&out, 0);
    assert!(stdout.contains("responses (raw): 500 samples sent in 500 requests, 500 ok"), "{stdout}");
    assert!(!stdout.contains("responses (daemon)"), "{stdout}");
    assert!(
        stdout.contains("raw (sgpd --echo: its own count over its whole run, warm-ups included, 510 requests"),
        "{stdout}"
    );
}

/// `sgpd --echo` on its own service, stopped when dropped.
fn echo_server(name: &str) -> (String, sgp_client::spawn::DaemonChild) {
    require_sgpd();
    let s = service(name);
    let d = sgp_client::spawn::DaemonChild::spawn(&s, &["--echo".to_string()], true, Duration::from_secs(10))
        .expect("start sgpd --echo");
    (s, d)
}

#[test]
fn load_and_demo_against_zeros_are_not_valid_runs_exit_5_with_their_counts() {
    // The echo server answers zeros: every answer differs from the offline solve.
    let (s, _echo) = echo_server("wrong-answers");
    let out = sgp(&["load", "--service", &s, "--requests", "40"]);
    let (stdout, stderr) = exited(&out, 5);
    assert!(stdout.contains("sent=40 answered=40 lost=0 duplicated=0 misrouted=0 wrong=40 "), "{stdout}");
    assert!(stderr.contains("40 wrong answers: the run is not valid"), "{stderr}");

    let out = sgp(&["load", "--service", &s, "--requests", "40", "--json"]);
    let (stdout, _) = exited(&out, 5);
    let j: serde_json::Value = serde_json::from_str(stdout.trim()).expect("one JSON object");
    assert_eq!(
        (j["sent"].as_u64(), j["wrong"].as_u64(), j["by_status"]["ok"].as_u64()),
        (Some(40), Some(40), Some(40))
    );
    assert!(j["round_trip"]["p50"].as_u64().is_some() && j["elapsed_s"].as_f64().is_some(), "{j}");
    let counts: sgp_client::counts::RunCounts = serde_json::from_value(
        serde_json::json!({"sent": j["sent"], "wrong": j["wrong"], "by_status": j["by_status"]}),
    )
    .unwrap();
    assert!(counts.verdict().is_err());

    let out = sgp(&["demo", "--service", &s, "--cases", "1", "--rate", "100", "--json"]);
    let (stdout, stderr) = exited(&out, 5);
    let j: serde_json::Value = serde_json::from_str(stdout.trim()).expect("one JSON object");
    assert!(j["sent"].as_u64().unwrap() > 100 && j["wrong"] == j["sent"], "{j}");
    assert!(stderr.contains("DIFFERS") && stderr.contains("counts: sent="), "{stderr}");
}

#[test]
fn bench_json_prints_the_counts_on_stdout_and_the_report_on_stderr() {
    let out = sgp(&["bench", "--raw-only", "--requests", "300", "--warmup", "10", "--wait", "spin", "--json"]);
    let (stdout, stderr) = exited(&out, 0);
    let j: serde_json::Value = serde_json::from_str(stdout.trim()).expect("one JSON object");
    assert_eq!((j["sent"].as_u64(), j["answered"].as_u64(), j["lost"].as_u64()), (Some(300), Some(300), Some(0)));
    assert!(stderr.contains("responses (raw): 300 samples sent in 300 requests, 300 ok"), "{stderr}");
}

#[test]
fn client_errors_are_typed_per_operation() {
    use sgp_client::client::{CallError, Client, ClientOptions, SolveError, SubmitError, WaitError};
    let (s, mut echo) = echo_server("typed-errors");
    let mut c = Client::connect(&s, ClientOptions::default()).unwrap();
    assert_eq!(c.wait(Duration::from_millis(10)).unwrap_err(), WaitError::NothingInFlight);
    let sample = sgp_core::Sample::default();
    let one = [sgp_ipc::wire::SampleIn::inverse(&sample)];
    let inverse = sgp_ipc::wire::Kind::Inverse;
    assert_eq!(c.submit(inverse, 0, &[]).unwrap_err(), SubmitError::WindowSize(0));
    let too_many = [one[0]; sgp_ipc::wire::WINDOW + 1];
    assert_eq!(c.submit(inverse, 0, &too_many).unwrap_err(), SubmitError::WindowSize(sgp_ipc::wire::WINDOW + 1));
    for _ in 0..sgp_ipc::wire::MAX_IN_FLIGHT {
        c.submit(inverse, 0, &one).unwrap();
    }
    assert_eq!(c.submit(inverse, 0, &one).unwrap_err(), SubmitError::TooManyInFlight);
    while c.wait(Duration::from_secs(1)).is_ok() {}
    // The echo server answers ok with zeros.
    assert!(c.solve(&sample, Duration::from_secs(1)).is_ok());
    echo.stop();
    let e = c.call(&sample, Duration::from_millis(200)).unwrap_err();
    assert!(e.is_daemon_gone(), "{e:?}");
    assert!(matches!(
        e,
        CallError::Submit(SubmitError::DaemonGone { .. }) | CallError::Wait(WaitError::DaemonGone { .. })
    ));
    assert!(matches!(c.solve(&sample, Duration::from_millis(200)), Err(SolveError::Call(e)) if e.is_daemon_gone()));
}

/// A running daemon must serve the bench's `--platform` (its forward and fk
/// inputs are made for it): another platform is refused at connect, naming
/// both, exit 4; the right one is measured.
#[test]
fn a_running_daemon_of_another_platform_is_refused() {
    require_sgpd();
    let scope = sgp_tests::Scope::new("bench-platform").watched(60);
    let desk6 = sgp_tests::data("desk6.toml").display().to_string();
    let daemon = scope.daemon(&["--platform", &desk6]);
    let out = scope.sgp(&["bench", "--service", &scope.service, "--kind", "fk", "--requests", "50", "--warmup", "5"]);
    let (_, stderr) = exited(&out, 4);
    assert!(stderr.contains("serves desk6 (") && stderr.contains("not tsai2000 ("), "{stderr}");
    #[rustfmt::skip]
    let out = scope.sgp(&[
        "bench",
        "--service", &scope.service,
        "--platform", &desk6,
        "--kind", "fk",
        "--requests", "50",
        "--warmup", "5",
    ]);
    let (stdout, _) = exited(&out, 0);
    assert!(stdout.contains("responses (daemon): 50 samples sent in 50 requests, 50 ok"), "{stdout}");
    daemon.stop();
}
