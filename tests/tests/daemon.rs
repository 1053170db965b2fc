//! The daemon end to end, with the real `sgpd` and `sgp` binaries and real
//! shared memory: bit-for-bit equality with the offline solve, fan-in of
//! eight client processes, bad requests, killed clients, a killed daemon.

use std::os::unix::process::ExitStatusExt;
use std::time::{Duration, Instant};

use sgp_client::client::{Client, ClientOptions, SolveError};
use sgp_core::{Case, Sample, Status};
use sgp_ipc::wait::WaitMode;
use sgp_ipc::wire::MAX_IN_FLIGHT;
use sgp_ipc::wire::{flags, SampleIn};
use sgp_tests::fk_chain::{assert_restarted_chain, fk_warm_start};
use sgp_tests::{
    bin, count, daemon_maps_all_of, data, node_states, parse_kv, poll_until, shm_files, stdout, watchdog, Proc, Scope,
};

#[test]
fn every_reference_case_through_the_daemon_equals_the_offline_solve_bit_for_bit() {
    let scope = Scope::new("e2e").serial(120);
    let daemon = scope.daemon(&["--wait", "spin"]);
    let mut inputs: Vec<Vec<String>> = (1..=7).map(|c| vec!["--case".into(), c.to_string()]).collect();
    inputs.push(vec!["--trajectory".into(), data("static.csv").display().to_string()]);
    for args in inputs {
        let mut offline = vec!["solve"];
        offline.extend(args.iter().map(String::as_str));
        let mut remote = offline.clone();
        remote.extend(["--remote", "--service", &scope.service]);
        let (a, b) = (scope.sgp(&offline), scope.sgp(&remote));
        assert!(a.status.success() && b.status.success(), "{}", String::from_utf8_lossy(&b.stderr));
        assert!(a.stdout.len() > 1000);
        assert_eq!(stdout(&a), stdout(&b), "{args:?}: the daemon's output differs from the offline one");
    }
    let summary = daemon.stop_summary();
    assert!(summary.contains("heap allocations in the request loop: sgp 0 (0.00 per request)"), "{summary}");

    // desk6 (asymmetric) with its own daemon.
    let scope = Scope::new("e2e-desk6");
    let desk = data("desk6.toml").display().to_string();
    let daemon = scope.daemon(&["--platform", &desk]);
    let traj = data("p1.csv").display().to_string();
    let a = scope.sgp(&["solve", "--platform", &desk, "--trajectory", &traj]);
    let b = scope.sgp(&["solve", "--platform", &desk, "--trajectory", &traj, "--remote", "--service", &scope.service]);
    assert!(b.status.success(), "{}", String::from_utf8_lossy(&b.stderr));
    assert_eq!(stdout(&a), stdout(&b));
    // The same trajectory claimed for the wrong platform is refused at
    // connect (the daemon's platform hash), not believed.
    let c = scope.sgp(&["solve", "--trajectory", &traj, "--remote", "--service", &scope.service]);
    assert_eq!(c.status.code(), Some(4));
    let stderr = String::from_utf8_lossy(&c.stderr);
    assert!(stderr.contains("serves desk6 (fd5b9b67bd4c), not tsai2000 (2a4bcacadc49)"), "{stderr}");
    assert!(c.stdout.is_empty(), "nothing is written before the refusal");
    daemon.stop();
}

#[test]
fn fan_in_eight_client_processes_each_get_their_own_answers() {
    let scope = Scope::new("fan-in").serial(240);
    let daemon = scope.daemon(&["--wait", "hybrid"]);
    let clients: Vec<(u64, Proc)> = (0..8u64)
        .map(|k| {
            let tag = 0x5000 + k;
            let (tag_s, depth) = (tag.to_string(), (1 + k % 4).to_string());
            let wait = ["spin", "hybrid", "event", "hybrid"][k as usize % 4];
            let args =
                ["--requests", "10000", "--tag", &tag_s, "--in-flight", &depth, "--wait", wait, "--timeout-ms", "5000"];
            (tag, scope.start_load(&args))
        })
        .collect();
    let mut total = 0;
    for (tag, p) in clients {
        let out = p.finish(Duration::from_secs(200));
        let kv = parse_kv(&stdout(&out));
        assert!(out.status.success(), "client {tag:#x}: {}", String::from_utf8_lossy(&out.stderr));
        assert_eq!(count(&kv, "sent"), 10_000, "client {tag:#x}");
        assert_eq!(count(&kv, "answered"), 10_000, "client {tag:#x}: {kv:?}");
        for key in ["lost", "duplicated", "misrouted", "wrong", "lost_in_outage"] {
            assert_eq!(count(&kv, key), 0, "client {tag:#x}: {key}");
        }
        total += count(&kv, "answered");
    }
    let summary = daemon.stop_summary();
    assert!(summary.contains(&format!("{total} requests")), "{summary}");
    assert!(summary.contains("sgp 0 (0.00 per request)"), "{summary}");
}

#[test]
fn bad_requests_get_their_status_and_the_next_good_one_is_answered() {
    let scope = Scope::in_process("bad").serial(60);
    let daemon = scope.daemon(&["--wait", "spin"]);
    let mut c =
        Client::connect(&scope.service, ClientOptions { wait: WaitMode::Spin.into(), ..Default::default() }).unwrap();
    let t = Duration::from_secs(2);
    let good = Case::new(4).unwrap().samples(9)[3];
    let want = c.solve(&good, t).unwrap();
    // The answer's header carries the daemon's service time: more than
    // nothing, less than the round trip it is part of.
    let started = Instant::now();
    let (_, service_ns) = c.call(&good, t).unwrap();
    assert!(service_ns > 0 && u128::from(service_ns) < started.elapsed().as_nanos(), "{service_ns} ns");
    let mut cases: Vec<(Sample, Status)> = Vec::new();
    let mut s = good;
    s.xd[2] = f64::NAN;
    cases.push((s, Status::NonFiniteInput));
    let mut s = good;
    s.x[2] = 0.4; // every limb horizontal
    cases.push((s, Status::SingularPose));
    let mut s = good;
    s.x[4] = std::f64::consts::FRAC_PI_2;
    cases.push((s, Status::PitchSingular));
    let model = sgp_core::Platform::preset("tsai2000").unwrap();
    let p = model.base_joint(2) + nalgebra::Vector3::new(0.0, 0.0, 1.2) - model.platform_joint(2); // B_3 above A_3
    cases.push((Sample::at_rest(0.0, [p[0], p[1], p[2], 0.0, 0.0, 0.0]), Status::LimbVertical));
    let mut s = good;
    s.xd[0] = 1e200;
    cases.push((s, Status::NonFiniteResult));
    for (bad, status) in cases {
        let (r, _) = c.call(&bad, t).unwrap();
        assert_eq!(r.status(), Some(status));
        assert!(r.a.iter().chain(&r.lambda).all(|v| *v == 0.0));
        // The next good request is answered normally, bit for bit.
        assert_eq!(c.solve(&good, t).unwrap(), want);
    }
    // Unknown flag bits: bad_request, nothing solved.
    let r = c
        .call_in_place(
            1,
            |h, req| {
                req[0] = SampleIn::inverse(&good);
                h.flags = 1 << 9;
            },
            t,
            |_, a| a[0],
        )
        .unwrap();
    assert_eq!(r.status(), Some(Status::BadRequest));
    assert_eq!(r.detail_index, 1 << 9);
    // SKIP_LAMBDA: tau as usual, lambda zero.
    let r = c
        .call_in_place(
            1,
            |h, req| {
                req[0] = SampleIn::inverse(&good);
                h.flags = flags::SKIP_LAMBDA;
            },
            t,
            |_, a| a[0],
        )
        .unwrap();
    assert_eq!(r.status(), Some(Status::Ok));
    assert_eq!(r.a, want.tau);
    assert!(r.lambda.iter().all(|v| *v == 0.0));
    assert_eq!(c.solve(&good, t).unwrap(), want);
    drop(c);
    let summary = daemon.stop_summary();
    assert!(summary.contains("non_finite_input 1") && summary.contains("bad_request 1"), "{summary}");
}

#[test]
fn a_killed_client_does_not_disturb_the_others() {
    let scope = Scope::new("kill-client").serial(120);
    let daemon = scope.daemon(&["--wait", "hybrid"]);
    // The observer: 1 kHz for 4 s, every answer checked, 2 s timeout.
    let observer = scope.start_load(&["--duration", "4", "--rate", "1000", "--timeout-ms", "2000", "--tag", "77"]);
    // Victims with their pipelines full (the first keeps it moving, the
    // second holds it unread, ...), killed once they say so.
    let inflight = bin("sgp-inflight");
    for k in 0..5 {
        let args: &[&str] = if k % 2 == 0 { &[&scope.service] } else { &[&scope.service, "hold"] };
        let mut victim = scope.start(&inflight, args);
        let line = victim.wait_stdout("in-flight ", Duration::from_secs(30));
        assert!(line.starts_with(&format!("in-flight {MAX_IN_FLIGHT} ")), "victim {k}: {line}");
        victim.signal(libc::SIGKILL);
        let out = victim.finish(Duration::from_secs(10));
        assert_eq!(out.status.signal(), Some(libc::SIGKILL), "victim {k} ended before it was killed: {:?}", out.status);
    }
    let out = observer.finish(Duration::from_secs(60));
    let kv = parse_kv(&stdout(&out));
    if !out.status.success() {
        let summary = daemon.stop_summary();
        panic!("observer failed: {kv:?}\ndaemon: {summary}");
    }
    assert!(count(&kv, "sent") >= 1000, "{kv:?}");
    assert_eq!(count(&kv, "answered"), count(&kv, "sent"));
    for key in ["lost", "duplicated", "misrouted", "wrong"] {
        assert_eq!(count(&kv, key), 0, "{key}: {kv:?}");
    }
    // A new client still connects and is served.
    let out = scope.load(&["--requests", "1000"]);
    assert!(out.status.success());
    daemon.stop();
}

#[test]
fn a_killed_daemon_is_reported_gone_and_a_restarted_one_serves_again() {
    let scope = Scope::in_process("kill-daemon").serial(120);
    let daemon = scope.daemon(&["--wait", "hybrid"]);
    let options =
        ClientOptions { wait: WaitMode::Hybrid.into(), connect_timeout: Duration::from_secs(10), ..Default::default() };
    let mut c = Client::connect(&scope.service, options).unwrap();
    let samples = Case::new(6).unwrap().samples(201);
    let timeout = Duration::from_millis(300);
    let want: Vec<_> = {
        let mut local = sgp_client::solver::LocalSolver::new(
            sgp_core::Platform::preset("tsai2000").unwrap(),
            sgp_core::Solver::Substructure,
        );
        samples.iter().map(|s| local.solve(s).unwrap()).collect()
    };
    for (s, w) in samples.iter().zip(&want).take(50) {
        assert_eq!(&c.solve(s, timeout).unwrap(), w);
    }
    daemon.kill();
    let started = Instant::now();
    let err = c.solve(&samples[50], timeout).unwrap_err();
    let took = started.elapsed();
    assert!(matches!(&err, SolveError::Call(c) if c.is_daemon_gone()), "{err}");
    assert!(took < timeout + Duration::from_millis(500), "DaemonGone after {took:?}");
    // Still gone: reported at once, not after another timeout.
    let started = Instant::now();
    assert!(matches!(c.solve(&samples[51], timeout), Err(SolveError::Call(c)) if c.is_daemon_gone()));
    assert!(started.elapsed() < timeout + Duration::from_millis(200));

    let daemon = scope.daemon(&["--wait", "hybrid"]);
    c.reconnect().unwrap();
    for (s, w) in samples.iter().zip(&want) {
        assert_eq!(&c.solve(s, timeout).unwrap(), w);
    }
    drop(c);
    daemon.stop();

    // The load tool rides through a restart with --reconnect-within (its
    // own root: only its processes and the daemon's are in it).
    let scope = Scope::new("kill-daemon-load");
    let daemon = scope.daemon(&["--wait", "hybrid"]);
    let before = shm_files(daemon.pid());
    let load =
        scope.start_load(&["--duration", "4", "--rate", "500", "--timeout-ms", "300", "--reconnect-within", "10"]);
    // And one in closed loop with eight requests in flight, which the
    // daemon's death leaves unanswered.
    let deep =
        scope.start_load(&["--duration", "4", "--in-flight", "8", "--timeout-ms", "300", "--reconnect-within", "10"]);
    // Served (the daemon maps all of them), then the daemon dies.
    for pid in [load.pid(), deep.pid()] {
        let (_, served) =
            poll_until(Duration::from_secs(20), || daemon_maps_all_of(daemon.pid(), pid, &before), |ok| *ok);
        assert!(served, "the load client {pid} was never served");
    }
    // Dead nodes already in the root (a reused root slot may hold one that
    // no cleanup removes: a node without its details file, seen once in CI
    // and then in every local run on that slot), left out of the count.
    let (_, dead_before) = node_states(scope.root());
    daemon.kill();
    // It found the daemon gone: looking for one again, it cleaned up after
    // the dead one's nodes, before the new daemon starts.
    let cleaned = |&(_, dead): &(usize, usize)| dead <= dead_before;
    let (states, gone) = poll_until(Duration::from_secs(20), || node_states(scope.root()), cleaned);
    assert!(gone, "the load client never looked for a new daemon: {states:?} (alive, dead; {dead_before} dead before)");
    let daemon = scope.daemon(&["--wait", "hybrid"]);
    for load in [load, deep] {
        let out = load.finish(Duration::from_secs(60));
        let kv = parse_kv(&stdout(&out));
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        assert!(count(&kv, "daemon_gone") >= 1 && count(&kv, "reconnects") == count(&kv, "daemon_gone"), "{kv:?}");
        assert_eq!(count(&kv, "wrong") + count(&kv, "misrouted") + count(&kv, "duplicated"), 0, "{kv:?}");
        // Every sample sent is accounted for, those in flight when the
        // daemon was found gone included.
        let accounted = count(&kv, "answered") + count(&kv, "lost") + count(&kv, "lost_in_outage");
        assert_eq!(count(&kv, "sent"), accounted, "{kv:?}");
    }
    daemon.stop();
}

#[test]
fn connecting_without_a_daemon_fails_clearly_within_the_timeout() {
    let scope = Scope::in_process("no-daemon").watched(30);
    let started = Instant::now();
    let options = ClientOptions { connect_timeout: Duration::from_millis(300), ..Default::default() };
    let err = Client::connect(&scope.service, options).unwrap_err();
    assert!(started.elapsed() < Duration::from_secs(2));
    assert!(err.to_string().starts_with(&format!("no sgpd serves `{}`", scope.service)), "{err}");
    let out = scope.sgp(&["solve", "--case", "1", "--remote", "--service", &scope.service]);
    assert_eq!(out.status.code(), Some(4));
}

#[test]
fn a_second_daemon_on_the_same_service_is_refused() {
    let scope = Scope::new("second").serial(30);
    let first = scope.daemon(&[]);
    let out = scope.command(&bin("sgpd")).args(["--service", &scope.service]).output().unwrap();
    assert_eq!(out.status.code(), Some(i32::from(sgp_ipc::exit::RUNTIME)));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains(&format!("another sgpd already serves `{}`", scope.service)), "{stderr}");
    // The first one is unharmed.
    assert!(scope.load(&["--requests", "100"]).status.success());
    first.stop();
}

#[test]
fn more_clients_than_max_clients_are_refused_clearly() {
    let scope = Scope::in_process("max-clients").serial(30);
    let daemon = scope.daemon(&["--max-clients", "2"]);
    let o = ClientOptions::default;
    let mut a = Client::connect(&scope.service, o()).unwrap();
    let _b = Client::connect(&scope.service, o()).unwrap();
    let err = Client::connect(&scope.service, o()).unwrap_err();
    assert!(err.to_string().contains("maximum number of clients"), "{err}");
    // The others are unaffected.
    let s = Case::new(1).unwrap().samples(3)[1];
    a.solve(&s, Duration::from_secs(1)).unwrap();
    drop(a);
    daemon.stop();
}

#[test]
fn daemon_options_histogram_stats_and_bad_arguments() {
    // Bad arguments: a clear message, exit 2, no service left behind.
    let scope = Scope::new("options").serial(60);
    let out = scope.command(&bin("sgpd")).args(["--platform", "nope.toml"]).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("nope.toml: cannot read"));
    let out = scope.command(&bin("sgpd")).args(["--wait", "sleepy"]).output().unwrap();
    assert_eq!(out.status.code(), Some(2));

    let dir = std::env::temp_dir().join(format!("sgpd-options-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let hgrm = dir.join("service.hgrm");
    let mut daemon = scope.daemon(&["--stats-every", "0.2", "--hgrm-out", hgrm.to_str().unwrap(), "--wait", "event"]);
    let out = scope.load(&["--requests", "3000", "--wait", "event"]);
    assert!(out.status.success());
    // A periodic summary after the load, besides the final one.
    daemon.proc.wait_stderr("3000 requests", Duration::from_secs(10));
    let stderr = daemon.stop_summary();
    assert!(stderr.contains("3000 requests"), "{stderr}");
    assert!(stderr.matches("service time: p50").count() >= 2, "no periodic summary: {stderr}");
    let parsed = sgp_ipc::latency::read_hgrm(&std::fs::read_to_string(&hgrm).unwrap()).unwrap();
    assert_eq!(parsed.total_count, 3000);
    assert!(parsed.rows.last().unwrap().quantile == 1.0);
}

#[test]
fn daemons_on_one_service_name_in_two_roots_do_not_see_each_other() {
    let _watchdog = watchdog("two-roots", 60);
    let a = Scope::new("two-roots-a");
    let mut b = Scope::new("two-roots-b");
    b.service = a.service.clone();
    // In one root the second daemon would be refused (see above).
    let (da, db) = (a.daemon(&[]), b.daemon(&[]));
    let (oa, ob) = (a.load(&["--requests", "300"]), b.load(&["--requests", "200", "--tag", "2"]));
    assert!(oa.status.success() && ob.status.success(), "{}", String::from_utf8_lossy(&ob.stderr));
    // The default root (no variable) has no daemon on that name.
    let none = std::process::Command::new(bin("sgp"))
        .env_remove(sgp_tests::ROOT_ENV)
        .args(["load", "--service", &a.service, "--requests", "1"])
        .output()
        .unwrap();
    assert_eq!(none.status.code(), Some(4), "{}", String::from_utf8_lossy(&none.stdout));
    let (sa, sb) = (da.stop(), db.stop());
    let (sa, sb) = (String::from_utf8_lossy(&sa.stderr), String::from_utf8_lossy(&sb.stderr));
    assert!(sa.contains(&format!("{}: 300 requests", a.service)), "{sa}");
    assert!(sb.contains(&format!("{}: 200 requests", b.service)), "{sb}");
}

/// `Client::fk` with `FkStart::Previous` after a timeout starts cold: the
/// daemon's warm start is unknown then (the timed-out request may or may
/// not have been solved). The answer after the timeout is the offline cold
/// answer bit for bit; before it, the warm chain's.
#[test]
fn fk_after_a_timeout_starts_cold() {
    use sgp_client::client::FkStart;
    use sgp_core::forward_kinematics::{forward_kinematics, FkWorkspace, Guess};
    let scope = Scope::in_process("fk-timeout").serial(60);
    let daemon = scope.daemon(&["--wait", "hybrid"]);
    let mut c = Client::connect(&scope.service, ClientOptions::default()).unwrap();
    let model = sgp_core::Platform::preset("tsai2000").unwrap();
    // The warm chain, offline and through the daemon.
    let (_, samples, inputs) = fk_warm_start(&mut c, &model);
    let input = |k: usize| inputs[k].limb_input();
    let t = Duration::from_secs(2);
    // A request that times out: the daemon is stopped.
    daemon.proc.signal(libc::SIGSTOP);
    let e = c.fk(samples[5].t, &input(5), FkStart::Previous, Duration::from_millis(100)).unwrap_err();
    daemon.proc.signal(libc::SIGCONT);
    assert!(matches!(&e, SolveError::Call(_)), "{e}");
    // The next one starts cold, and then the chain goes on warm from it.
    let mut cold = FkWorkspace::new(&model);
    for k in 6..9 {
        let guess = if k == 6 { Guess::Default } else { Guess::Previous };
        forward_kinematics(&model, &mut cold, &input(k), guess).unwrap();
        assert_eq!(c.fk(samples[k].t, &input(k), FkStart::Previous, t).unwrap(), *cold.solution(), "sample {k}");
    }
    drop(c);
    daemon.stop();
}

/// A daemon killed and restarted between two requests, none of them in
/// flight: the client's next send reaches the new daemon on the same port
/// (no error, no reconnect), and the client says the answer came from
/// another daemon (`server_changes`). The new daemon has no warm start for
/// this client: its answer to a request that says to go on from the
/// previous one is the offline cold answer bit for bit, and the chain goes
/// on warm from it.
#[test]
fn a_daemon_restarted_between_two_requests_is_told_by_its_answer() {
    let scope = Scope::in_process("fk-restart-between").serial(60);
    let daemon = scope.daemon(&["--wait", "hybrid"]);
    let options = ClientOptions { connect_timeout: Duration::from_secs(10), ..Default::default() };
    let mut c = Client::connect(&scope.service, options).unwrap();
    let model = sgp_core::Platform::preset("tsai2000").unwrap();
    let chain = fk_warm_start(&mut c, &model);
    assert_eq!(c.server_changes(), 0);
    daemon.kill();
    let daemon = scope.daemon(&["--wait", "hybrid"]);
    assert_restarted_chain(&mut c, Client::server_changes, &model, chain);
    drop(c);
    daemon.stop();
}

/// A platform with `[limits]` through the daemon: `sgp solve --remote`
/// writes the offline output byte for byte, limit columns included (the
/// daemon's `warnings`, `detail_index` and `detail_value`), and the daemon's
/// request loop still allocates nothing.
#[test]
fn limit_warnings_through_the_daemon_equal_the_offline_ones() {
    let scope = Scope::new("e2e-limits").serial(120);
    let plat = data("tsai2000_limits.toml").display().to_string();
    let daemon = scope.daemon(&["--platform", &plat]);
    for case in ["1", "6"] {
        let a = scope.sgp(&["solve", "--platform", &plat, "--case", case]);
        let b = scope.sgp(&["solve", "--platform", &plat, "--case", case, "--remote", "--service", &scope.service]);
        assert!(a.status.success() && b.status.success(), "{}", String::from_utf8_lossy(&b.stderr));
        assert!(stdout(&a).lines().next().unwrap().ends_with(",status,limit,limit_limb,limit_value"));
        assert_eq!(stdout(&a), stdout(&b), "case {case}: the daemon's limits differ from the offline ones");
        if case == "6" {
            assert!(stdout(&a).contains(",ok,force_limit,5,"), "case 6 breaks the force limit on limb 5");
        }
    }
    let summary = daemon.stop_summary();
    assert!(summary.contains("heap allocations in the request loop: sgp 0 (0.00 per request)"), "{summary}");
}
