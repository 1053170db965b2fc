//! `sgp bench --zenoh ENDPOINT`: the round trip through `sgp bridge zenoh`
//! over loopback, beside two baselines measured in the same run: the local
//! iceoryx2 round trip to the same daemon, and a raw Zenoh get/reply echo
//! (`sgp bridge zenoh --raw-echo`, started here: no daemon, the query's
//! payload sent back from Zenoh's callback), so that the bridge's own cost
//! shows as a ratio (goal: p50 <= 1.2x the raw echo's).
//!
//! Two more targets show where the bridge's time goes, in the same run:
//! - `local after idle`: the local round trip after [`IDLE_GAP`] without a
//!   request, about as long as a remote round trip, so that a hybrid
//!   daemon has gone to sleep as it has between remote requests: what
//!   every bridged request pays the daemon on top of the echo (its
//!   wake-up included);
//! - with `--spawn-bridge`, `bridge, relay only`: a second bridge with
//!   `--inline-us 0`, whose receiving thread hands every query to its relay
//!   thread (the bridge before it answered on the receiving thread).
//!
//! Rounds alternate the targets (local, local after idle, bridge, ...,
//! echo, local, ...), each round a block of closed-loop requests per window
//! size, so that all of them see the same machine noise.

use std::io::{BufRead, BufReader};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use hdrhistogram::Histogram;
use sgp_client::calls::Calls;
use sgp_client::client::{Client, ClientOptions};
use sgp_client::remote::config::{self, Endpoints};
use sgp_client::remote::protocol;
use sgp_client::remote::{RemoteClient, RemoteOptions};
use sgp_client::spawn::{stop_with_parent, DaemonChild};
use sgp_core::platform_file::load_platform;
use sgp_ipc::attributes::PlatformId;
use sgp_ipc::latency::{new_histogram, record, Percentiles};
use sgp_ipc::wait::{WaitMode, WaitPolicy};
use sgp_ipc::wire::{Kind, RequestHeader, SampleIn, SampleOut, WINDOW};
use sgp_ipc::wire_bytes::RequestFrame;
use zenoh::Wait;

use super::args::{unique_service, BenchArgs};
use sgp_ipc::exit::{Failure, OK};

/// The window sizes always measured (`--window W` adds W).
pub const DEFAULT_WINDOWS: [usize; 2] = [1, 32];
/// Rounds (blocks per target) when `--blocks` is not given.
pub const DEFAULT_ROUNDS: u32 = 5;
/// Requests per target and window when `--requests` is not given.
pub const DEFAULT_REQUESTS: u64 = 5000;
/// The pause before each `local after idle` request: longer than a hybrid
/// daemon's default spin window (50 us), and about a loopback Zenoh round
/// trip here (the raw echo's p50, 150 - 230 us).
pub const IDLE_GAP: Duration = Duration::from_micros(200);

/// A validated `sgp bench --zenoh` run.
#[derive(Debug, Clone)]
pub struct ZenohBench {
    /// The bridge's endpoint.
    pub endpoint: String,
    /// Start the bridge here (at `endpoint`), and stop it at the end.
    pub spawn_bridge: bool,
    /// The daemon's service.
    pub service: String,
    /// Start sgpd here.
    pub spawn_daemon: bool,
    /// Its platform (name or file).
    pub platform: String,
    /// The request kind.
    pub kind: Kind,
    /// The paper's case the samples come from.
    pub case: u8,
    /// Window sizes.
    pub windows: Vec<usize>,
    /// Measured requests per target and window (over all rounds).
    pub requests: u64,
    /// Rounds.
    pub rounds: u32,
    /// Unmeasured requests per target and window before the first round.
    pub warmup: u64,
    /// One answer's timeout.
    pub timeout: Duration,
    /// JSON on stdout.
    pub json: bool,
    /// The wait policy of the local client, a spawned daemon and bridge.
    pub wait: WaitPolicy,
    /// A spawned daemon's wait mode, when not `wait`'s (`--daemon-wait`).
    pub daemon_wait: WaitMode,
}

impl ZenohBench {
    /// The configuration of `sgp bench --zenoh` from its arguments.
    pub fn from_args(a: &BenchArgs, endpoint: &str) -> Result<Self, Failure> {
        config::client(
            &Endpoints { connect: vec![endpoint.to_string()], ..Default::default() },
            Duration::from_secs(1),
        )
        .map_err(Failure::input)?;
        if a.clients != 1 || a.rate.is_some() || a.raw || a.raw_only || a.budget.is_some() || a.cpu.is_some() {
            return Err(Failure::input(
                "--zenoh measures one closed-loop client against its own baselines: drop --clients, --rate, --raw, --raw-only, --budget and --cpu",
            ));
        }
        if a.duration.is_some() {
            return Err(Failure::input("--zenoh takes --requests (per target and window), not --duration"));
        }
        if a.daemon_wait.is_some() && !a.spawn_daemon {
            return Err(Failure::input("--daemon-wait is the wait of a daemon started here: add --spawn-daemon"));
        }
        let service = match (&a.service, a.spawn_daemon) {
            (Some(s), _) => s.clone(),
            (None, true) => unique_service("bench-zenoh"),
            (None, false) => sgp_ipc::wire::DEFAULT_SERVICE.to_string(),
        };
        protocol::check_service(&service).map_err(Failure::input)?;
        let rounds = a.blocks.unwrap_or(DEFAULT_ROUNDS);
        let requests = a.requests.unwrap_or(DEFAULT_REQUESTS);
        if requests < rounds as u64 {
            return Err(Failure::input(format!("--requests {requests} is fewer than one per round ({rounds} rounds)")));
        }
        let mut windows = DEFAULT_WINDOWS.to_vec();
        if !windows.contains(&(a.window as usize)) {
            windows.push(a.window as usize);
        }
        Ok(Self {
            endpoint: endpoint.to_string(),
            spawn_bridge: a.spawn_bridge,
            service,
            spawn_daemon: a.spawn_daemon,
            platform: a.platform.clone(),
            kind: a.kind,
            case: a.case,
            windows,
            requests,
            rounds,
            warmup: a.warmup.min(2000),
            timeout: Duration::from_millis(a.timeout_ms),
            json: a.json,
            wait: a.wait,
            daemon_wait: a.daemon_wait.unwrap_or(a.wait.mode),
        })
    }
}

/// A child `sgp bridge zenoh`, killed when dropped.
struct BridgeChild {
    child: Child,
    /// Where it listens (from its ready line).
    endpoint: String,
}

impl BridgeChild {
    /// Starts `sgp bridge zenoh ARGS...` and waits for its ready line.
    fn start(args: &[String]) -> Result<Self, Failure> {
        let exe = std::env::current_exe().map_err(Failure::runtime)?;
        let mut cmd = Command::new(exe);
        cmd.arg("bridge").arg("zenoh").args(args).stdin(Stdio::null()).stdout(Stdio::null()).stderr(Stdio::piped());
        stop_with_parent(&mut cmd);
        let mut child = cmd.spawn().map_err(|e| Failure::runtime(format!("cannot start sgp bridge: {e}")))?;
        let stderr = child.stderr.take().ok_or_else(|| Failure::runtime("no stderr pipe"))?;
        let (tx, rx) = std::sync::mpsc::channel();
        std::thread::spawn(move || {
            for line in BufReader::new(stderr).lines().map_while(Result::ok) {
                if line.contains("sgp bridge: ready on") {
                    let _ = tx.send(Ok(line));
                } else if line.starts_with("error") {
                    let _ = tx.send(Err(line));
                }
            }
        });
        let line = match rx.recv_timeout(Duration::from_secs(20)) {
            Ok(Ok(line)) => line,
            Ok(Err(e)) => return Err(Failure::runtime(format!("sgp bridge: {e}"))),
            Err(_) => return Err(Failure::runtime("sgp bridge did not become ready within 20 s")),
        };
        let endpoint = line
            .split("listening on ")
            .nth(1)
            .and_then(|r| r.split([',', ' ']).next())
            .ok_or_else(|| Failure::runtime(format!("no endpoint in the bridge's ready line `{line}`")))?
            .to_string();
        Ok(Self { child, endpoint })
    }
}

impl Drop for BridgeChild {
    fn drop(&mut self) {
        // SAFETY: signalling our own child.
        unsafe {
            libc::kill(self.child.id() as libc::pid_t, libc::SIGINT);
        }
        let started = Instant::now();
        while started.elapsed() < Duration::from_secs(5) {
            if let Ok(Some(_)) = self.child.try_wait() {
                return;
            }
            std::thread::sleep(Duration::from_millis(10));
        }
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// What one round trip is measured against.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Target {
    Local,
    LocalIdle,
    Bridge,
    Relay,
    Echo,
}

impl Target {
    /// The targets of a run (the relay-only bridge only when the bridges are started here).
    fn of_run(spawn_bridge: bool) -> Vec<Target> {
        let all = [Target::Local, Target::LocalIdle, Target::Bridge, Target::Relay, Target::Echo];
        all.into_iter().filter(|t| spawn_bridge || *t != Target::Relay).collect()
    }
    fn name(self) -> &'static str {
        match self {
            Target::Local => "local iceoryx2",
            Target::LocalIdle => "local after idle",
            Target::Bridge => "bridge (zenoh)",
            Target::Relay => "bridge, relay only",
            Target::Echo => "raw zenoh echo",
        }
    }
    fn key(self) -> &'static str {
        match self {
            Target::Local => "local",
            Target::LocalIdle => "local_after_idle",
            Target::Bridge => "bridge",
            Target::Relay => "bridge_relay_only",
            Target::Echo => "echo",
        }
    }
}

/// The connections of a run.
struct Targets {
    local: Client,
    bridge: RemoteClient,
    /// The relay-only bridge's client (with `--spawn-bridge`).
    relay: Option<RemoteClient>,
    /// When the last answer came (the idle gap counts from there).
    last: Instant,
    echo_session: zenoh::Session,
    echo: zenoh::query::Querier<'static>,
    samples: Vec<SampleIn>,
    kind: Kind,
    timeout: Duration,
    at: usize,
    out: [SampleOut; WINDOW],
}

impl Targets {
    /// Before a `local after idle` request: spins (so that this client is
    /// awake, as a bridge's receiving thread is) until [`IDLE_GAP`] has
    /// passed since the last answer.
    fn idle_gap(&self) {
        while self.last.elapsed() < IDLE_GAP {
            std::hint::spin_loop();
        }
    }

    /// One request of `w` samples to `target`; Err on no (good) answer.
    fn one(&mut self, target: Target, w: usize) -> Result<(), String> {
        let n = self.samples.len();
        let start = self.at % (n - w);
        self.at += w;
        let window = &self.samples[start..start + w];
        match target {
            Target::Local | Target::LocalIdle => {
                self.local
                    .call_window(self.kind, 0, window, self.timeout, &mut self.out)
                    .map_err(|e| format!("local: {e}"))?;
            }
            Target::Bridge => {
                self.bridge
                    .call_window(self.kind, 0, window, self.timeout, &mut self.out)
                    .map_err(|e| format!("bridge: {e}"))?;
            }
            Target::Relay => {
                let relay = self.relay.as_mut().ok_or("no relay-only bridge in this run")?;
                relay
                    .call_window(self.kind, 0, window, self.timeout, &mut self.out)
                    .map_err(|e| format!("bridge, relay only: {e}"))?;
            }
            Target::Echo => {
                let h = RequestHeader { kind: self.kind.code(), ..Default::default() };
                let bytes = RequestFrame::new(h, window).encode();
                let replies = self.echo.get().payload(bytes).wait().map_err(|e| format!("echo: {e}"))?;
                let reply = replies.recv_timeout(self.timeout).map_err(|e| format!("echo: {e}"))?;
                let Some(reply) = reply else { return Err("echo: no reply within the timeout".into()) };
                reply.result().map_err(|e| format!("echo: error reply {:?}", e.payload().to_bytes()))?;
                return Ok(());
            }
        }
        if self.out[..w].iter().any(|o| o.status != 0) {
            return Err(format!(
                "{}: a sample of the trajectory failed (status {})",
                target.name(),
                self.out[0].status
            ));
        }
        Ok(())
    }
}

/// Runs `sgp bench --zenoh`.
pub fn run(cfg: &ZenohBench) -> Result<u8, Failure> {
    let model = load_platform(&cfg.platform).map_err(Failure::input)?;
    let _daemon = if cfg.spawn_daemon {
        let mut args: Vec<String> = WaitPolicy::new(cfg.daemon_wait, cfg.wait.spin).to_args().into();
        args.extend(["--platform".into(), cfg.platform.clone()]);
        Some(
            DaemonChild::spawn(&cfg.service, &args, true, Duration::from_secs(10))
                .map_err(|e| Failure::runtime(format!("cannot start sgpd: {e}")))?,
        )
    } else {
        None
    };
    let mut bridge_args: Vec<String> = vec!["--service".into(), cfg.service.clone()];
    bridge_args.extend(cfg.wait.to_args());
    let _bridge = if cfg.spawn_bridge {
        let mut a = bridge_args.clone();
        a.extend(["--listen".into(), cfg.endpoint.clone()]);
        Some(BridgeChild::start(&a)?)
    } else {
        None
    };
    // The relay-only bridge, at a port of its own.
    let relay_child = if cfg.spawn_bridge {
        let mut a = bridge_args.clone();
        a.extend(["--inline-us".into(), "0".into(), "--listen".into(), "tcp/127.0.0.1:0".into()]);
        Some(BridgeChild::start(&a)?)
    } else {
        None
    };
    let echo_service = format!("{}.raw-echo", cfg.service);
    let mut echo_args = vec!["--service".to_string(), echo_service.clone(), "--raw-echo".into()];
    echo_args.extend(["--listen".into(), "tcp/127.0.0.1:0".into()]);
    let echo_child = BridgeChild::start(&echo_args)?;

    let required = PlatformId::of(&model);
    let local = Client::connect(
        &cfg.service,
        ClientOptions {
            wait: WaitPolicy::from(WaitMode::Spin),
            connect_timeout: Duration::from_secs(5),
            require_platform: Some(required.clone()),
            ..ClientOptions::default()
        },
    )
    .map_err(Failure::runtime)?;
    let mut options = RemoteOptions::new(&cfg.endpoint);
    options.connect_timeout = Duration::from_secs(5);
    options.require_platform = Some(required);
    let relay = match &relay_child {
        Some(child) => {
            let mut o = options.clone();
            o.endpoints.connect = vec![child.endpoint.clone()];
            Some(RemoteClient::connect(&cfg.service, o).map_err(Failure::runtime)?)
        }
        None => None,
    };
    let bridge = RemoteClient::connect(&cfg.service, options).map_err(Failure::runtime)?;
    let echo_endpoints = Endpoints { connect: vec![echo_child.endpoint.clone()], ..Default::default() };
    let echo_config = config::client(&echo_endpoints, Duration::from_secs(5)).map_err(Failure::input)?;
    let echo_session = zenoh::open(echo_config).wait().map_err(|e| Failure::runtime(format!("zenoh: {e}")))?;
    let echo = echo_session
        .declare_querier(protocol::kind_key(&echo_service, cfg.kind))
        .timeout(cfg.timeout)
        .wait()
        .map_err(|e| Failure::runtime(format!("zenoh: {e}")))?;
    let traj = sgp_core::Case::new(cfg.case)
        .map(|c| c.samples(sgp_core::trajectory::CASE_SAMPLES))
        .ok_or_else(|| Failure::input(format!("no case {} (1..7)", cfg.case)))?;
    let samples = sgp_client::requests::request_inputs(cfg.kind, &model, &traj);
    if samples.len() <= WINDOW {
        return Err(Failure::input("the case has too few samples"));
    }
    let mut t = Targets {
        local,
        bridge,
        relay,
        last: Instant::now(),
        echo_session,
        echo,
        samples,
        kind: cfg.kind,
        timeout: cfg.timeout,
        at: 0,
        out: [SampleOut::default(); WINDOW],
    };
    let targets = Target::of_run(cfg.spawn_bridge);
    let mut hists: Vec<Vec<Histogram<u64>>> =
        cfg.windows.iter().map(|_| targets.iter().map(|_| new_histogram()).collect()).collect();
    eprintln!(
        "sgp bench --zenoh: `{}` through the bridge at {}, the raw echo at {}; {} x {} requests per target and window ({} rounds), windows {:?}",
        cfg.service, cfg.endpoint, echo_child.endpoint, cfg.kind.name(), cfg.requests, cfg.rounds, cfg.windows
    );
    for &w in &cfg.windows {
        for &target in &targets {
            for _ in 0..cfg.warmup {
                t.one(target, w).map_err(Failure::runtime)?;
            }
        }
    }
    let per_round = cfg.requests / cfg.rounds as u64;
    let started = Instant::now();
    for round in 0..cfg.rounds {
        for (wi, &w) in cfg.windows.iter().enumerate() {
            for (ti, &target) in targets.iter().enumerate() {
                for _ in 0..per_round {
                    if target == Target::LocalIdle {
                        t.idle_gap();
                    }
                    let t0 = Instant::now();
                    t.one(target, w).map_err(Failure::runtime)?;
                    t.last = Instant::now();
                    record(&mut hists[wi][ti], (t.last - t0).as_nanos() as u64);
                }
            }
        }
        eprint!("\rround {}/{} ({:.1} s)", round + 1, cfg.rounds, started.elapsed().as_secs_f64());
    }
    eprintln!();
    drop(t.echo);
    let _ = t.echo_session.close().wait();
    report(cfg, &targets, &hists);
    Ok(OK)
}

fn us(ns: u64) -> f64 {
    ns as f64 / 1e3
}

fn report(cfg: &ZenohBench, targets: &[Target], hists: &[Vec<Histogram<u64>>]) {
    let mut json = serde_json::Map::new();
    // The table on stdout, or on stderr when stdout is for the JSON.
    let line = |s: String| if cfg.json { eprintln!("{s}") } else { println!("{s}") };
    line("window  target              count     p50 us    p90 us    p99 us  p99.9 us    max us".to_string());
    for (wi, &w) in cfg.windows.iter().enumerate() {
        let p: Vec<Percentiles> = hists[wi].iter().map(Percentiles::of).collect();
        let of = |t: Target| targets.iter().position(|&x| x == t).map(|i| &p[i]);
        let mut per = serde_json::Map::new();
        for (ti, target) in targets.iter().enumerate() {
            let q = &p[ti];
            line(format!(
                "{w:<6}  {:<18} {:>6} {:>10.1} {:>9.1} {:>9.1} {:>9.1} {:>9.1}",
                target.name(),
                q.count,
                us(q.p50),
                us(q.p90),
                us(q.p99),
                us(q.p999),
                us(q.max)
            ));
            per.insert(target.key().into(), serde_json::to_value(q).unwrap_or_default());
        }
        let ratio = |a: u64, b: u64| if b == 0 { f64::NAN } else { a as f64 / b as f64 };
        // Every run has these four targets; the ratios need all of them,
        // and the targets' own percentiles above are kept either way.
        if let (Some(b), Some(e), Some(l), Some(idle)) =
            (of(Target::Bridge), of(Target::Echo), of(Target::Local), of(Target::LocalIdle))
        {
            let p50 = ratio(b.p50, e.p50);
            line(format!(
                "        bridge / raw echo: p50 {p50:.3} (goal <= 1.2: {}), p99 {:.3}; bridge - echo at p50: {:.1} us",
                if p50 <= 1.2 { "met" } else { "NOT met" },
                ratio(b.p99, e.p99),
                us(b.p50) - us(e.p50)
            ));
            line(format!(
                "        the daemon's round trip after {} us idle (what a bridged request pays it), p50: {:.1} us = {:.3} of the raw echo's (local when busy: {:.1} us)",
                IDLE_GAP.as_micros(),
                us(idle.p50),
                ratio(idle.p50, e.p50),
                us(l.p50)
            ));
            per.insert("ratio_p50_bridge_over_echo".into(), serde_json::json!(p50));
            per.insert("ratio_p99_bridge_over_echo".into(), serde_json::json!(ratio(b.p99, e.p99)));
            per.insert("ratio_p50_local_after_idle_over_echo".into(), serde_json::json!(ratio(idle.p50, e.p50)));
            if let Some(r) = of(Target::Relay) {
                line(format!(
                    "        relay only (--inline-us 0) / raw echo: p50 {:.3}, p99 {:.3}",
                    ratio(r.p50, e.p50),
                    ratio(r.p99, e.p99)
                ));
                per.insert("ratio_p50_relay_only_over_echo".into(), serde_json::json!(ratio(r.p50, e.p50)));
                per.insert("ratio_p99_relay_only_over_echo".into(), serde_json::json!(ratio(r.p99, e.p99)));
            }
        }
        json.insert(format!("w{w}"), serde_json::Value::Object(per));
    }
    if cfg.json {
        println!("{}", serde_json::Value::Object(json));
    }
}
