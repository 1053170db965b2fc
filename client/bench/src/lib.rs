//! `sgp bench`: latency profiling of sgpd, and of a bare iceoryx2 echo
//! server beside it (`--raw`), with HdrHistogram reports, budgets and plots.
//!
//! - [`args`]: the command line and the validated configuration.
//! - [`budget`]: `--budget` and durations.
//! - [`harness`]: the measuring loop and its recorders.
//! - [`offline`]: the daemon's handler on the same windows, in this process.
//! - [`series`]: latency over time.
//! - [`session`]: one client: connections, recorders, loop.
//! - [`worker`]: several clients, one process each.
//! - [`result`]: a client's measurements as text (worker -> parent).
//! - [`report`]: tables, ratio, accounting, `.hgrm` files.
//! - [`plot`]: the SVG.
//! - [`progress`]: the progress line.
//! - [`scrape`]: `--scrape`, the scraper of the daemon's metrics endpoint.
//! - `zenoh` (feature `zenoh`): `sgp bench --zenoh`, the bridge against the local round trip and a raw Zenoh echo.
//!
//! The run: start the servers (sgpd with `--spawn-daemon`, `sgpd --echo`
//! with `--raw`: the same server loop answering zeros), connect the clients, then per block and target run every
//! client at once. With both targets, blocks alternate daemon, raw,
//! daemon, ... so that both see the same machine noise, and while one
//! server's block runs the other server process (when this process started
//! it) is stopped (SIGSTOP): in spin mode both would otherwise busy-poll on
//! the one server CPU. With `--scrape`, a third target `scraped` (the same
//! daemon, through a second connection of each client) runs between them,
//! and a scraper thread of this process GETs the daemon's `/metrics` during
//! its blocks only: one run measures the round trip with and without the
//! endpoint scraped, on the same machine noise.

pub mod args;
pub mod budget;
pub mod error;
pub mod harness;
pub mod offline;
pub mod plot;
pub mod progress;
pub mod report;
pub mod result;
pub mod scrape;
pub mod series;
pub mod session;
pub mod worker;
#[cfg(feature = "zenoh")]
pub mod zenoh;

use std::path::PathBuf;
use std::sync::atomic::{AtomicI32, AtomicU64, Ordering};
use std::sync::Arc;
use std::time::Duration;

use sgp_client::counts::{InvalidRun, RunCounts};
use sgp_ipc::exit::{Failure, BUDGET_EXCEEDED, OK};
use sgp_ipc::service::DEFAULT_MAX_CLIENTS;
use sgp_ipc::wait::{WaitMode, WaitPolicy};
use sgp_ipc::wire::{RequestHeader, ResponseHeader, SampleIn, SampleOut};

pub use args::{BenchArgs, BenchConfig};
use budget::{broken_message, format_duration};
use error::RunError;
use harness::{pacing_words, Amount, LoopConfig, Target};
use report::{Context, Outcome};
use result::ClientResult;
use scrape::Scraper;
use session::{Session, SessionSpec};
use sgp_client::pacing::Pacing;

use sgp_client::spawn::{server_present, DaemonChild};

/// Sends `sig` to our child `pid`.
fn signal(pid: u32, sig: libc::c_int) {
    // SAFETY: signalling a child process of ours by its pid.
    unsafe {
        libc::kill(pid as libc::pid_t, sig);
    }
}

/// Starts `sgpd --echo` on `service` (the raw baseline: the daemon's own
/// loop answering zeros) and waits until a client can connect. The kernel
/// kills it (SIGKILL: it may be stopped with SIGSTOP, and then reacts to
/// nothing else) if this process dies first.
fn spawn_echo(
    service: &str,
    wait: WaitPolicy,
    cpu: Option<usize>,
    max_clients: usize,
    stats: &std::path::Path,
) -> Result<DaemonChild, RunError> {
    let mut args: Vec<String> = vec!["--echo".into(), "--stats-json".into(), stats.display().to_string()];
    args.extend(wait.to_args());
    args.extend(["--max-clients".into(), max_clients.to_string()]);
    if let Some(c) = cpu {
        args.extend(["--cpu".into(), c.to_string()]);
    }
    DaemonChild::spawn_with_stderr(service, &args, std::process::Stdio::null(), libc::SIGKILL, Duration::from_secs(10))
        .map_err(RunError::Echo)
}

/// The servers of a run, and which of them this process started.
#[derive(Debug)]
struct Servers {
    // Field order is drop order: resume and stop the echo server first.
    echo: Option<DaemonChild>,
    daemon: Option<DaemonChild>,
    daemon_log: Option<(PathBuf, bool)>,
    /// The `--stats-json` file of each server this process started, and
    /// whether to keep it (in `--hgrm-out`).
    stats: Vec<(Target, PathBuf, bool)>,
}

/// The pids of the servers that may be stopped (SIGSTOP), for the signal handler.
static PAUSABLE: [AtomicI32; 2] = [AtomicI32::new(0), AtomicI32::new(0)];

extern "C" fn resume_and_die(sig: libc::c_int) {
    for p in &PAUSABLE {
        let pid = p.load(Ordering::SeqCst);
        if pid > 0 {
            // SAFETY: kill is async-signal-safe; the pid is a child of ours.
            unsafe { libc::kill(pid, libc::SIGCONT) };
        }
    }
    // SA_RESETHAND restored the default action: die of the same signal once
    // this handler returns (the children then get SIGTERM from the kernel).
    // SAFETY: raise is async-signal-safe.
    unsafe { libc::raise(sig) };
}

/// A stopped server would stay stopped if this process died of a signal
/// (its parent-death SIGTERM stays pending): on SIGINT, SIGTERM and SIGHUP,
/// resume them first.
fn resume_servers_on_signals(pids: [u32; 2]) {
    for (slot, pid) in PAUSABLE.iter().zip(pids) {
        slot.store(pid as i32, Ordering::SeqCst);
    }
    for sig in [libc::SIGINT, libc::SIGTERM, libc::SIGHUP] {
        // SAFETY: the handler only calls async-signal-safe functions; the
        // sigaction struct is fully initialised.
        unsafe {
            let mut sa: libc::sigaction = std::mem::zeroed();
            sa.sa_sigaction = resume_and_die as *const () as libc::sighandler_t;
            sa.sa_flags = libc::SA_RESETHAND;
            libc::sigemptyset(&mut sa.sa_mask);
            libc::sigaction(sig, &sa, std::ptr::null_mut());
        }
    }
}

impl Servers {
    /// Both pids, when this process started both servers (then it pauses them in turn).
    fn pausable(&self) -> Option<[u32; 2]> {
        Some([self.daemon.as_ref()?.pid()?, self.echo.as_ref()?.pid()?])
    }

    /// Lets `t`'s server run and stops the other one, when both are ours.
    fn activate(&self, t: Target) {
        let Some([d, e]) = self.pausable() else { return };
        let (run, pause) = if t.is_daemon() { (d, e) } else { (e, d) };
        signal(pause, libc::SIGSTOP);
        signal(run, libc::SIGCONT);
    }

    fn resume_all(&self) {
        for pid in self
            .daemon
            .as_ref()
            .and_then(DaemonChild::pid)
            .into_iter()
            .chain(self.echo.as_ref().and_then(DaemonChild::pid))
        {
            signal(pid, libc::SIGCONT);
        }
    }

    /// Stops both; returns the JSON summary (`sgpd --stats-json`) of each
    /// server this process started.
    fn stop(mut self) -> Vec<(Target, String)> {
        self.resume_all();
        drop(self.echo.take());
        self.daemon.take().map(|mut d| d.stop());
        if let Some((path, false)) = self.daemon_log.take() {
            let _ = std::fs::remove_file(path);
        }
        let mut out = Vec::new();
        for (t, path, keep) in std::mem::take(&mut self.stats) {
            if let Ok(text) = std::fs::read_to_string(&path) {
                out.push((t, text));
            }
            if !keep {
                let _ = std::fs::remove_file(&path);
            }
        }
        out
    }
}

impl Drop for Servers {
    fn drop(&mut self) {
        self.resume_all();
        if let Some((path, false)) = &self.daemon_log {
            // After an error: the children stop when their fields drop.
            let _ = std::fs::remove_file(path);
        }
        for (_, path, keep) in &self.stats {
            if !keep {
                let _ = std::fs::remove_file(path);
            }
        }
    }
}

/// What `sgp bench` reads of a server's `--stats-json` file.
#[derive(Debug, serde::Deserialize)]
struct ServerStats {
    requests: u64,
    allocations: Option<sgp_core::alloc_count::AllocCounts>,
}

/// The allocation line of a server's JSON summary (`sgpd --stats-json`).
fn server_allocations(json: &str) -> Option<String> {
    let s: ServerStats = serde_json::from_str(json).ok()?;
    let a = s.allocations?;
    let per = |n: u64| if s.requests > 0 { n as f64 / s.requests as f64 } else { 0.0 };
    Some(format!(
        "its own count over its whole run, warm-ups included, {} requests: sgp {} ({:.2} per request), iceoryx2 {} ({:.2} per request)",
        s.requests,
        a.ours,
        per(a.ours),
        a.theirs,
        per(a.theirs)
    ))
}

/// Where a spawned server writes its JSON summary: in `--hgrm-out` (kept), or a temporary file.
fn stats_path(cfg: &BenchConfig, t: Target) -> (PathBuf, bool) {
    let name = match t {
        Target::Daemon | Target::Scraped => "sgpd-stats.json",
        Target::Raw => "echo-stats.json",
    };
    match &cfg.hgrm_out {
        Some(dir) => (dir.join(name), true),
        None => (std::env::temp_dir().join(format!("sgp-bench-{}-{name}", std::process::id())), false),
    }
}

/// A free port on loopback for a spawned daemon's `--metrics` (the kernel's
/// pick; sgpd binds it a moment later, and says so clearly if it cannot).
fn free_loopback_port() -> Result<std::net::SocketAddr, Failure> {
    let l = std::net::TcpListener::bind("127.0.0.1:0")
        .map_err(|e| Failure::runtime(format!("--scrape: no free port on 127.0.0.1: {e}")))?;
    l.local_addr().map_err(|e| Failure::runtime(format!("--scrape: {e}")))
}

/// The metrics address the scraper reads: given, or (spawned daemon) a free loopback port.
fn metrics_addr(cfg: &BenchConfig) -> Result<Option<std::net::SocketAddr>, Failure> {
    match cfg.scrape {
        None => Ok(None),
        Some(s) => s.addr.map_or_else(free_loopback_port, Ok).map(Some),
    }
}

fn start_servers(
    cfg: &BenchConfig,
    raw_service: Option<&str>,
    metrics: Option<std::net::SocketAddr>,
) -> Result<Servers, Failure> {
    let wants_daemon = cfg.targets.contains(&Target::Daemon);
    let server_cpu = cfg.cpus.as_ref().map(|c| c.server);
    let max_clients = cfg.clients.max(DEFAULT_MAX_CLIENTS);
    let mut servers = Servers { echo: None, daemon: None, daemon_log: None, stats: Vec::new() };
    if let Some(dir) = &cfg.hgrm_out {
        std::fs::create_dir_all(dir).map_err(|e| Failure::runtime(format!("{}: cannot create: {e}", dir.display())))?;
    }
    if wants_daemon && cfg.spawn_daemon {
        let (stats, keep_stats) = stats_path(cfg, Target::Daemon);
        let mut args: Vec<String> = cfg.wait.to_args().into();
        args.extend(["--platform".into(), cfg.platform.clone()]);
        if cfg.kind == sgp_ipc::wire::Kind::Cue {
            // The requests' time step: the pacing's period, else 1 ms (session::samples).
            let dt = cfg.pacing.period().unwrap_or(Duration::from_millis(1)).as_secs_f64();
            args.extend(["--cue-rate".into(), (1.0 / dt).to_string()]);
        }
        args.extend(["--stats-json".into(), stats.display().to_string()]);
        servers.stats.push((Target::Daemon, stats, keep_stats));
        args.extend(["--max-clients".into(), max_clients.to_string()]);
        if let Some(c) = server_cpu {
            args.extend(["--cpu".into(), c.to_string()]);
        }
        if let Some(addr) = metrics {
            args.extend(["--metrics".into(), addr.to_string()]);
        }
        let (path, keep) = match &cfg.hgrm_out {
            Some(dir) => (dir.join("sgpd.log"), true),
            None => (std::env::temp_dir().join(format!("sgp-bench-{}-sgpd.log", std::process::id())), false),
        };
        let log = std::fs::File::create(&path).map_err(|e| Failure::runtime(format!("{}: {e}", path.display())))?;
        match DaemonChild::spawn_with_stderr(
            &cfg.service,
            &args,
            log.into(),
            // It may be stopped (SIGSTOP) when this process dies: only SIGKILL reaches it then.
            libc::SIGKILL,
            Duration::from_secs(10),
        ) {
            Ok(d) => servers.daemon = Some(d),
            Err(e) => {
                let text = std::fs::read_to_string(&path).unwrap_or_default();
                if !keep {
                    let _ = std::fs::remove_file(&path);
                }
                return Err(Failure::runtime(format!("cannot start sgpd: {e}\n{}", text.trim_end())));
            }
        }
        servers.daemon_log = Some((path, keep));
    } else if wants_daemon && !server_present(&cfg.service) {
        return Err(Failure::runtime(format!(
            "no sgpd serves `{}`: start one (`sgpd --service {}`) or pass --spawn-daemon; {}",
            cfg.service,
            cfg.service,
            sgp_client::services::no_daemon_hint(&cfg.service)
        )));
    }
    if let Some(raw) = raw_service {
        let (stats, keep_stats) = stats_path(cfg, Target::Raw);
        servers.echo = Some(spawn_echo(raw, cfg.wait, server_cpu, max_clients, &stats)?);
        servers.stats.push((Target::Raw, stats, keep_stats));
        if wants_daemon && servers.daemon.is_none() && cfg.wait.mode == WaitMode::Spin {
            eprintln!(
                "warning: the daemon on `{}` was not started by this run, so it keeps spinning during the raw blocks and competes with the echo server for a CPU; use --spawn-daemon",
                cfg.service
            );
        }
    }
    Ok(servers)
}

fn specs(cfg: &BenchConfig, raw_service: Option<&str>, origin_ns: u64) -> Vec<SessionSpec> {
    let services: Vec<(Target, String)> = cfg
        .targets
        .iter()
        .map(|&t| (t, if t.is_daemon() { cfg.service.clone() } else { raw_service.unwrap_or_default().to_string() }))
        .collect();
    (0..cfg.clients)
        .map(|i| SessionSpec {
            client: i + 1,
            services: services.clone(),
            wait: cfg.wait,
            case: cfg.case,
            platform: cfg.platform.clone(),
            config: LoopConfig {
                pacing: cfg.pacing,
                deadline: cfg.deadline,
                timeout: cfg.timeout,
                warmup: cfg.warmup,
                // Paced clients spread over the period, as independent controllers would be.
                phase: cfg.pacing.period().map_or(Duration::ZERO, |p| p * i as u32 / cfg.clients as u32),
                kind: cfg.kind,
                window: cfg.window,
            },
            cpu: cfg.cpus.as_ref().map(|c| c.client(i)),
            origin_ns,
        })
        .collect()
}

/// Runs every block: per block, each target in turn; the scraper scrapes
/// during the `scraped` blocks only.
fn run_blocks(
    cfg: &BenchConfig,
    servers: &Servers,
    scraper: Option<&Scraper>,
    mut run: impl FnMut(Target, Amount) -> Result<(), Failure>,
) -> Result<(), Failure> {
    for b in 0..cfg.blocks {
        for &t in &cfg.targets {
            servers.activate(t);
            let scraped = scraper.filter(|_| t == Target::Scraped);
            if let Some(s) = scraped {
                s.resume();
            }
            let result = run(t, cfg.block_amount(b));
            if let Some(s) = scraped {
                s.pause();
            }
            result?;
        }
    }
    servers.resume_all();
    Ok(())
}

fn title(cfg: &BenchConfig, raw_service: Option<&str>, metrics: Option<std::net::SocketAddr>) -> String {
    let mut s = String::from("sgp bench:");
    if cfg.targets.contains(&Target::Daemon) {
        s += &format!(" daemon `{}`{}", cfg.service, if cfg.spawn_daemon { " (spawned)" } else { "" });
    }
    if let (Some(sc), Some(addr)) = (&cfg.scrape, metrics) {
        s += &format!(", scraped (the same daemon, GET http://{addr}/metrics every {})", format_duration(sc.period));
    }
    if let Some(r) = raw_service {
        s += &format!("{} raw (sgpd --echo) `{r}`", if cfg.targets.len() > 1 { "," } else { "" });
    }
    let (pacing, amount) = (pacing_words(&cfg.pacing, ""), cfg.amount.words());
    s += &format!(
        "\n{} requests of {} sample{} (platform {}); {} client{}, {pacing}, wait {}, {amount} per client and target in {} block{} (+{} warm-up requests each), case {}",
        cfg.kind.name(),
        cfg.window,
        if cfg.window > 1 { "s" } else { "" },
        cfg.platform,
        cfg.clients,
        if cfg.clients > 1 { "s" } else { "" },
        cfg.wait,
        cfg.blocks,
        if cfg.blocks > 1 { "s" } else { "" },
        cfg.warmup,
        cfg.case.number()
    );
    if let Some(c) = &cfg.cpus {
        let clients: Vec<String> = (0..cfg.clients).map(|i| c.client(i).to_string()).collect();
        s += &format!("\ncpus: servers on {}, clients on {}", c.server, clients.join(","));
    }
    s += &format!(
        "\npayload per sample: request {} B + header {} B, response {} B + header {} B",
        size_of::<SampleIn>(),
        size_of::<RequestHeader>(),
        size_of::<SampleOut>(),
        size_of::<ResponseHeader>()
    );
    s
}

/// Writes the report to stdout (to stderr with `--json`, whose JSON is
/// stdout's); a reader that went away (`| head`) ends the run quietly.
fn emit(cfg: &BenchConfig, text: &str) -> Result<(), Failure> {
    use std::io::Write;
    if cfg.json {
        eprint!("{text}");
        return Ok(());
    }
    let mut out = std::io::stdout().lock();
    out.write_all(text.as_bytes()).and_then(|()| out.flush()).map_err(|e| match e.kind() {
        std::io::ErrorKind::BrokenPipe => Failure::quiet(OK),
        _ => Failure::runtime(format!("writing the report: {e}")),
    })
}

/// The offline line: the daemon's handler on the same windows in this
/// process, its samples/s and the daemon's (all clients) against it.
fn offline_line(cfg: &BenchConfig, outcome: &Outcome) -> Result<String, Failure> {
    let model = sgp_core::platform_file::load_platform(&cfg.platform)
        .map_err(|e| Failure::runtime(format!("--platform: {e}")))?;
    let inputs = sgp_client::requests::request_inputs(cfg.kind, &model, &session::samples(cfg.case, cfg.pacing));
    let dt = cfg.pacing.period().unwrap_or(Duration::from_millis(1)).as_secs_f64();
    let offline = offline::samples_per_second(&model, cfg.kind, cfg.window, &inputs, dt);
    let daemon: f64 = outcome.clients.iter().filter_map(|c| c.get(Target::Daemon)).map(|r| r.counts.rate()).sum();
    let mut line = format!(
        "offline: {offline:.0} samples/s (the daemon's handler in this process, the same windows of {}, median of {} blocks of {} ms); daemon/offline {:.2}",
        cfg.window,
        offline::BLOCKS,
        offline::BLOCK.as_millis(),
        daemon / offline
    );
    if cfg.kind == sgp_ipc::wire::Kind::Cue {
        let us = |ns: u64| ns as f64 / 1000.0;
        for c in offline::cue_step_costs(&model, &inputs, dt) {
            for (what, p) in [
                (format!("each step's least of {} rounds", c.rounds), &c.least),
                ("every step of every round".to_string(), &c.all),
            ] {
                line.push_str(&format!(
                    "\ncue step, {} (offline, one sample per call, {} steps, {what}): p50 {:.2} us  p99 {:.2} us  p99.9 {:.2} us  max {:.2} us",
                    c.name,
                    c.steps,
                    us(p.p50),
                    us(p.p99),
                    us(p.p999),
                    us(p.max)
                ));
            }
        }
    }
    Ok(line)
}

/// `sgp bench`.
pub fn run(cfg: &BenchConfig) -> Result<u8, Failure> {
    let origin_ns = series::monotonic_ns();
    let raw_service = cfg.targets.contains(&Target::Raw).then(|| args::unique_service("bench-raw"));
    let metrics = metrics_addr(cfg)?;
    let servers = start_servers(cfg, raw_service.as_deref(), metrics)?;
    if let Some(pids) = servers.pausable() {
        resume_servers_on_signals(pids);
    }
    let scraper =
        match (cfg.scrape, metrics) {
            (Some(s), Some(addr)) => Some(Scraper::start(addr, s.period).map_err(|e| {
                Failure::runtime(format!("--scrape: the daemon's metrics endpoint does not answer: {e}"))
            })?),
            _ => None,
        };
    let specs = specs(cfg, raw_service.as_deref(), origin_ns);
    let done: Vec<Arc<AtomicU64>> = specs.iter().map(|_| Arc::new(AtomicU64::new(0))).collect();
    let total = match cfg.amount {
        Amount::Requests(k) => progress::Total::Requests(k * (cfg.clients * cfg.targets.len()) as u64),
        Amount::Time(d) => progress::Total::Time(d * cfg.targets.len() as u32),
    };
    let results: Vec<ClientResult> = if cfg.clients == 1 {
        let mut session = Session::connect(&specs[0], done[0].clone())?;
        let progress = progress::Progress::start(done.clone(), total);
        run_blocks(cfg, &servers, scraper.as_ref(), |t, a| Ok(session.run(t, a)?))?;
        progress.finish();
        vec![session.result()]
    } else {
        let report = std::io::IsTerminal::is_terminal(&std::io::stderr());
        let mut workers = worker::Workers::start(&specs, &done, report)?;
        let progress = progress::Progress::start(done.clone(), total);
        run_blocks(cfg, &servers, scraper.as_ref(), |t, a| workers.run(t, a))?;
        progress.finish();
        workers.finish()?
    };
    let scrapes = scraper.map(Scraper::finish);
    let server_stats = servers.stop();
    let outcome = Outcome::new(results, &cfg.targets);
    let scrape_line = match (&scrapes, cfg.scrape, outcome.get(Target::Daemon), outcome.get(Target::Scraped)) {
        (Some(st), Some(sc), Some(d), Some(s)) => Some(scrape::report_line(st, sc.period, &d.rtt, &s.rtt)),
        _ => None,
    };
    let offline = cfg.targets.contains(&Target::Daemon).then(|| offline_line(cfg, &outcome)).transpose()?;
    let ctx = Context {
        title: title(cfg, raw_service.as_deref(), metrics),
        pacing: cfg.pacing,
        uncorrected: cfg.uncorrected,
        deadline: cfg.deadline,
        server_allocations: server_stats.iter().filter_map(|(t, json)| Some((*t, server_allocations(json)?))).collect(),
        offline,
        scrape: scrape_line,
    };
    emit(cfg, &report::render(&ctx, &outcome))?;
    if let Some(dir) = &cfg.hgrm_out {
        let files = report::write_hgrms(dir, &outcome, cfg.pacing != Pacing::ClosedLoop)?;
        emit(cfg, &format!("hgrm files: {} in {}\n", files.len(), dir.display()))?;
    }
    if let Some(path) = &cfg.plot {
        plot::write_plot(path, &plot::title(cfg), &outcome).map_err(Failure::runtime)?;
        emit(cfg, &format!("plot: {}\n", path.display()))?;
    }
    let mut all = RunCounts::default();
    for (_, m) in &outcome.merged {
        all.add(&m.counts.run);
    }
    if cfg.json {
        let json = serde_json::to_string(&all).map_err(|e| Failure::runtime(format!("the JSON counts: {e}")))?;
        println!("{json}");
    } else {
        emit(cfg, &format!("counts: {all}\n"))?;
    }
    let mut code = OK;
    if let Some(budget) = &cfg.budget {
        let judged = if cfg.targets.contains(&Target::Daemon) { Target::Daemon } else { Target::Raw };
        let verdicts = outcome.get(judged).map(|m| budget.check(&m.rtt)).unwrap_or_default();
        let shown: Vec<String> = verdicts.iter().map(ToString::to_string).collect();
        emit(cfg, &format!("budget ({} round trip): {}\n", judged.name(), shown.join(", ")))?;
        if let Some(msg) = broken_message(&verdicts) {
            eprintln!("error: {msg}");
            code = BUDGET_EXCEEDED;
        }
    }
    if let Err(e) = all.verdict() {
        return Err(Failure { code: InvalidRun::EXIT_CODE, message: e.to_string() });
    }
    Ok(code)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_allocations_are_read_from_the_json_summary() {
        let json = r#"{"service":"s/x","by_status":{"ok":12000},"allocations":{"ours":0,"theirs":24143},"uptime_s":3.8,"requests":12000}"#;
        assert_eq!(
            server_allocations(json).unwrap(),
            "its own count over its whole run, warm-ups included, 12000 requests: sgp 0 (0.00 per request), iceoryx2 24143 (2.01 per request)"
        );
        assert_eq!(server_allocations(r#"{"requests":0,"allocations":null}"#), None);
        assert_eq!(server_allocations("service time: p50 4.84 us"), None);
    }
}
