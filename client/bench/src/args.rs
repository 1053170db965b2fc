//! The command lines of `sgp bench` and of its hidden helpers, and the
//! validated configuration of a run.

use std::path::PathBuf;
use std::time::Duration;

use clap::Args;
use sgp_core::Case;
use sgp_ipc::wait::WaitPolicy;
use sgp_ipc::wire::{Kind, DEFAULT_MAX_CLIENTS, DEFAULT_SERVICE, WINDOW};

use super::budget::{parse_duration, Budget};
use super::error::{ArgsError, CpuPlanError, DurationError};
use super::harness::{Amount, Target};
use sgp_client::pacing::Pacing;
use sgp_ipc::exit::Failure;

/// Arguments of `sgp bench`.
#[derive(Debug, Clone, Args)]
pub struct BenchArgs {
    /// The daemon's service name [default: sgp/inverse-dynamics; with
    /// --spawn-daemon a unique name].
    #[arg(long)]
    pub service: Option<String>,
    /// Start sgpd as a child process for the run (stopped at the end).
    #[arg(long)]
    pub spawn_daemon: bool,
    /// Number of client processes measuring at once.
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..=64))]
    pub clients: u32,
    /// Pace every client at HZ requests per second, on an absolute schedule
    /// (latency is measured from the intended send time).
    #[arg(long, value_name = "HZ", conflicts_with = "closed_loop")]
    pub rate: Option<f64>,
    /// Send each request as soon as the previous answer is back (the default).
    #[arg(long)]
    pub closed_loop: bool,
    /// Measure for this long per target (for instance 10s, 500ms; a bare number is seconds) [default: 5s].
    #[arg(long, value_name = "S", conflicts_with = "requests")]
    pub duration: Option<String>,
    /// Measure this many requests per client and target.
    #[arg(long, value_name = "K", value_parser = clap::value_parser!(u64).range(1..))]
    pub requests: Option<u64>,
    /// The trajectory the requests carry: one of the paper's cases (1..7).
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u8).range(1..=7))]
    pub case: u8,
    /// What the requests ask: inverse dynamics (the trajectory's samples),
    /// forward dynamics (their states and the inverse solve's forces),
    /// forward kinematics (their limb lengths and rates) or motion cueing
    /// (the specific force and angular velocity the trajectory delivers, as
    /// vehicle samples; needs a --platform with a neutral pose; the report
    /// adds the cueing step's cost, sgp and classical, in this process).
    #[arg(long, value_enum, default_value_t = Kind::Inverse)]
    pub kind: Kind,
    /// Samples per request (1 to the protocol's window, 64): consecutive
    /// samples of the trajectory, answered in one response.
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u16).range(1..=WINDOW as i64))]
    pub window: u16,
    /// The platform the requests are made for: a spawned daemon serves it,
    /// a running one must (checked at connect). A built-in name or a
    /// platform TOML file.
    #[arg(long, default_value = "tsai2000")]
    pub platform: String,
    /// How the client, a spawned daemon and the echo server wait.
    #[command(flatten)]
    pub wait: WaitPolicy,
    /// CPUs: the first runs the spawned daemon's request thread and the raw
    /// echo server, the others the clients, round-robin (one entry: all on
    /// it). For instance 0,1 or 0,1-3.
    #[arg(long, value_name = "LIST")]
    pub cpu: Option<String>,
    /// Latency budgets on the merged daemon round trip, for instance
    /// "p99=20us,p99.99=100us,max=1ms"; exit code 3 when one is exceeded.
    #[arg(long, value_name = "SPEC")]
    pub budget: Option<String>,
    /// An answer later than this counts as a deadline miss [default: the
    /// period when paced, else the budget's max].
    #[arg(long, value_name = "DURATION")]
    pub deadline: Option<String>,
    /// Write .hgrm percentile distributions (microseconds) into DIR.
    #[arg(long, value_name = "DIR")]
    pub hgrm_out: Option<PathBuf>,
    /// Write an SVG (or PNG) with the percentile distribution and latency over time.
    #[arg(long, value_name = "FILE.svg")]
    pub plot: Option<PathBuf>,
    /// Print the counts of the run (both targets added) as one JSON object
    /// on stdout; the report goes to stderr.
    #[arg(long)]
    pub json: bool,
    /// Also measure `sgpd --echo` (the daemon's own loop answering zeros:
    /// same payloads, same wait strategy), alternating in blocks, and print
    /// the ratio daemon/raw.
    #[arg(long)]
    pub raw: bool,
    /// Also measure the daemon while its Prometheus endpoint is scraped
    /// every PERIOD (for instance 100ms): a third target, `scraped`, in
    /// blocks alternating with the unscraped daemon (and raw), through a
    /// second connection of each client to the same daemon; a thread of
    /// this process GETs /metrics during the scraped blocks only. With
    /// --spawn-daemon sgpd serves its metrics on a free loopback port;
    /// otherwise give the running daemon's with --metrics-addr.
    #[arg(long, value_name = "PERIOD")]
    pub scrape: Option<String>,
    /// With --scrape: the daemon's metrics address (its `--metrics`),
    /// HOST:PORT [default with --spawn-daemon: a free port on 127.0.0.1].
    #[arg(long, value_name = "ADDR", requires = "scrape")]
    pub metrics_addr: Option<std::net::SocketAddr>,
    /// Measure only the echo server (`sgpd --echo`).
    #[arg(long, conflicts_with = "raw")]
    pub raw_only: bool,
    /// Paced runs: also show the latency from the actual send (not corrected
    /// for coordinated omission).
    #[arg(long)]
    pub uncorrected: bool,
    /// Blocks per target [default: 10 with --raw or --scrape, else 1].
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=10_000))]
    pub blocks: Option<u32>,
    /// Unmeasured closed-loop requests at the start of every block.
    #[arg(long, default_value_t = 1000)]
    pub warmup: u64,
    /// Measure the round trip through `sgp bridge zenoh` at this endpoint
    /// (for instance tcp/127.0.0.1:7447), beside the local iceoryx2 round
    /// trip and a raw Zenoh echo started for the run, for windows 1 and 32
    /// (and --window); rounds by --blocks, requests per target and window
    /// by --requests.
    #[cfg(feature = "zenoh")]
    #[arg(long, value_name = "ENDPOINT", value_parser = sgp_client::remote::config::endpoint)]
    pub zenoh: Option<String>,
    /// With --zenoh: start the bridge at that endpoint for the run.
    #[cfg(feature = "zenoh")]
    #[arg(long, requires = "zenoh")]
    pub spawn_bridge: bool,
    /// With --zenoh --spawn-daemon: the spawned daemon's wait (spin, hybrid,
    /// event) when it is not --wait's, for instance a spinning daemon behind
    /// a hybrid bridge [default: --wait].
    #[cfg(feature = "zenoh")]
    #[arg(long, requires = "zenoh", value_name = "spin|hybrid|event")]
    pub daemon_wait: Option<sgp_ipc::wait::WaitMode>,
    /// Give up on one answer after this many milliseconds (counted as lost).
    #[arg(long, default_value_t = 1000, value_parser = clap::value_parser!(u64).range(1..=600_000))]
    pub timeout_ms: u64,
}

/// The CPUs of a run.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct CpuPlan {
    /// The daemon's request thread and the echo server.
    pub server: usize,
    /// The clients, round-robin.
    pub clients: Vec<usize>,
}

impl CpuPlan {
    /// Parses `0,1` or `0,1-3`.
    pub fn parse(text: &str) -> Result<Self, CpuPlanError> {
        let mut cpus = Vec::new();
        for part in text.split(',').map(str::trim) {
            let bad = || CpuPlanError { text: text.to_string(), part: part.to_string() };
            let (lo, hi) = match part.split_once('-') {
                Some((a, b)) => {
                    (a.trim().parse::<usize>().map_err(|_| bad())?, b.trim().parse::<usize>().map_err(|_| bad())?)
                }
                None => {
                    let c = part.parse::<usize>().map_err(|_| bad())?;
                    (c, c)
                }
            };
            if lo > hi || hi >= libc::CPU_SETSIZE as usize {
                return Err(bad());
            }
            cpus.extend(lo..=hi);
        }
        let server = cpus[0];
        let clients = if cpus.len() > 1 { cpus[1..].to_vec() } else { vec![server] };
        Ok(Self { server, clients })
    }

    /// The CPU of client `i` (0-based).
    pub fn client(&self, i: usize) -> usize {
        self.clients[i % self.clients.len()]
    }
}

/// A duration option: with a unit, or a bare number of seconds.
fn seconds_or_duration(text: &str) -> Result<Duration, DurationError> {
    match text.trim().parse::<f64>() {
        Ok(s) if s.is_finite() && s > 0.0 && s < 1e6 => Ok(Duration::from_secs_f64(s)),
        Ok(_) => Err(DurationError::NotPositive(text.to_string())),
        Err(_) => parse_duration(text),
    }
}

/// A validated `sgp bench` configuration.
#[derive(Debug, Clone)]
pub struct BenchConfig {
    /// The daemon's service (resolved: given, unique when spawned, or the default).
    pub service: String,
    /// Start sgpd for the run.
    pub spawn_daemon: bool,
    /// Client processes.
    pub clients: usize,
    /// Closed loop or a rate.
    pub pacing: Pacing,
    /// Per client and target, over all blocks.
    pub amount: Amount,
    /// The trajectory.
    pub case: Case,
    /// What the requests ask.
    pub kind: Kind,
    /// Samples per request.
    pub window: usize,
    /// The platform (its name or TOML file; loaded and checked).
    pub platform: String,
    /// Wait strategy.
    pub wait: WaitPolicy,
    /// CPUs.
    pub cpus: Option<CpuPlan>,
    /// Budgets.
    pub budget: Option<Budget>,
    /// Deadline for misses.
    pub deadline: Option<Duration>,
    /// .hgrm directory.
    pub hgrm_out: Option<PathBuf>,
    /// SVG plot.
    pub plot: Option<PathBuf>,
    /// The counts as JSON on stdout, the report on stderr.
    pub json: bool,
    /// The targets measured, in block order.
    pub targets: Vec<Target>,
    /// Show uncorrected figures beside the corrected ones.
    pub uncorrected: bool,
    /// Blocks per target.
    pub blocks: u32,
    /// Warm-up requests per block.
    pub warmup: u64,
    /// Answer timeout.
    pub timeout: Duration,
    /// `--scrape`: the scraped target's scraping.
    pub scrape: Option<ScrapeConfig>,
}

/// How the `scraped` target is scraped.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ScrapeConfig {
    /// Between two scrapes.
    pub period: Duration,
    /// The metrics endpoint; `None`: a spawned daemon's, on a free loopback port.
    pub addr: Option<std::net::SocketAddr>,
}

/// A service name unique to this process and moment.
pub fn unique_service(kind: &str) -> String {
    let nanos = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.subsec_nanos());
    format!("sgp/{kind}.{}.{nanos:09}", std::process::id())
}

impl BenchConfig {
    /// Validates the arguments.
    pub fn from_args(a: &BenchArgs) -> Result<Self, Failure> {
        let input = |m: String| Failure::input(m);
        let pacing = match a.rate {
            Some(hz) => Pacing::rate(hz).map_err(Failure::input)?,
            None => Pacing::ClosedLoop,
        };
        let amount = match (&a.duration, a.requests) {
            (_, Some(k)) => Amount::Requests(k),
            (Some(d), None) => Amount::Time(
                seconds_or_duration(d).map_err(|source| ArgsError::Duration { option: "--duration", source })?,
            ),
            (None, None) => Amount::Time(Duration::from_secs(5)),
        };
        let scrape = match &a.scrape {
            None => None,
            Some(_) if a.raw_only => {
                return Err(input("--scrape measures the daemon: it does not go with --raw-only".to_string()))
            }
            Some(p) => {
                let period = parse_duration(p).map_err(|source| ArgsError::Duration { option: "--scrape", source })?;
                if period.is_zero() {
                    return Err(input(format!("--scrape {p}: the period must be more than 0")));
                }
                if a.metrics_addr.is_none() && !a.spawn_daemon {
                    return Err(input(
                        "--scrape needs the daemon's metrics address: --metrics-addr ADDR (the running sgpd's --metrics), or --spawn-daemon"
                            .to_string(),
                    ));
                }
                Some(ScrapeConfig { period, addr: a.metrics_addr })
            }
        };
        let mut targets = if a.raw_only { vec![Target::Raw] } else { vec![Target::Daemon] };
        if scrape.is_some() {
            targets.push(Target::Scraped);
        }
        if a.raw {
            targets.push(Target::Raw);
        }
        let blocks = a.blocks.unwrap_or(if targets.len() > 1 { 10 } else { 1 });
        if let Amount::Requests(k) = amount {
            if k < blocks as u64 {
                return Err(input(format!("--requests {k} is fewer than the {blocks} blocks")));
            }
        }
        let service = match &a.service {
            Some(s) if s.is_empty() => return Err(input("--service must not be empty".to_string())),
            Some(s) => s.clone(),
            None if a.spawn_daemon => unique_service("bench"),
            None => DEFAULT_SERVICE.to_string(),
        };
        let budget = a.budget.as_deref().map(str::parse::<Budget>).transpose().map_err(ArgsError::from)?;
        let deadline = match &a.deadline {
            Some(d) => Some(parse_duration(d).map_err(|source| ArgsError::Duration { option: "--deadline", source })?),
            None => pacing.period().or_else(|| budget.as_ref().and_then(Budget::max)),
        };
        if let Some(p) = &a.plot {
            if !matches!(
                p.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase).as_deref(),
                Some("svg" | "png")
            ) {
                return Err(input(format!("{}: the plot file must end in .svg (or .png)", p.display())));
            }
        }
        if a.uncorrected && pacing == Pacing::ClosedLoop {
            return Err(input("--uncorrected needs --rate: a closed loop has nothing to correct".to_string()));
        }
        let model =
            sgp_core::platform_file::load_platform(&a.platform).map_err(|e| input(format!("--platform: {e}")))?;
        if a.kind == Kind::Cue && model.cueing().neutral.is_none() {
            return Err(input(format!("--kind cue: {}: {}", a.platform, sgp_core::cueing::CueError::NoNeutral)));
        }
        let clients = a.clients as usize;
        if clients > DEFAULT_MAX_CLIENTS && !a.spawn_daemon && !a.raw_only {
            eprintln!(
                "note: {clients} clients: the daemon must run with --max-clients {clients} or more (the default is {DEFAULT_MAX_CLIENTS})"
            );
        }
        Ok(Self {
            service,
            spawn_daemon: a.spawn_daemon,
            clients,
            pacing,
            amount,
            case: Case::new(a.case).ok_or_else(|| input(format!("no case {} (1..7)", a.case)))?,
            kind: a.kind,
            window: a.window as usize,
            platform: a.platform.clone(),
            wait: a.wait,
            cpus: a.cpu.as_deref().map(CpuPlan::parse).transpose().map_err(ArgsError::from)?,
            budget,
            deadline,
            hgrm_out: a.hgrm_out.clone(),
            plot: a.plot.clone(),
            json: a.json,
            targets,
            uncorrected: a.uncorrected,
            blocks,
            warmup: a.warmup,
            timeout: Duration::from_millis(a.timeout_ms),
            scrape,
        })
    }

    /// What block `b` (0-based) of one target runs.
    pub fn block_amount(&self, b: u32) -> Amount {
        match self.amount {
            Amount::Requests(k) => {
                let (per, extra) = (k / self.blocks as u64, k % self.blocks as u64);
                Amount::Requests(per + ((b as u64) < extra) as u64)
            }
            Amount::Time(d) => Amount::Time(d / self.blocks),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Debug, Parser)]
    struct Cli {
        #[command(flatten)]
        bench: BenchArgs,
    }

    fn config(args: &[&str]) -> Result<BenchConfig, Failure> {
        let cli = Cli::try_parse_from(std::iter::once("bench").chain(args.iter().copied())).map_err(Failure::input)?;
        BenchConfig::from_args(&cli.bench)
    }

    #[test]
    fn cpu_lists() {
        let p = CpuPlan::parse("0,1").unwrap();
        assert_eq!((p.server, p.client(0), p.client(3)), (0, 1, 1));
        let p = CpuPlan::parse("1, 0,2-3").unwrap();
        assert_eq!((p.server, p.client(0), p.client(1), p.client(2), p.client(3)), (1, 0, 2, 3, 0));
        assert_eq!(CpuPlan::parse("3").unwrap().client(5), 3);
        for bad in ["", "a", "1,", "3-1", "1-", "99999"] {
            assert!(CpuPlan::parse(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn defaults_and_resolution() {
        let c = config(&[]).unwrap();
        assert_eq!(c.pacing, Pacing::ClosedLoop);
        assert_eq!(c.amount, Amount::Time(Duration::from_secs(5)));
        assert_eq!(c.service, DEFAULT_SERVICE);
        assert_eq!(c.targets, vec![Target::Daemon]);
        assert_eq!((c.blocks, c.deadline), (1, None));
        assert_eq!((c.kind, c.window, c.platform.as_str()), (Kind::Inverse, 1, "tsai2000"));
        let c = config(&["--kind", "fk", "--window", "64"]).unwrap();
        assert_eq!((c.kind, c.window), (Kind::Fk, 64));
        assert_eq!(config(&["--kind", "forward"]).unwrap().kind, Kind::Forward);
        let c = config(&["--spawn-daemon", "--raw", "--rate", "1000", "--requests", "25"]).unwrap();
        assert!(c.service.starts_with("sgp/bench.") && c.service != DEFAULT_SERVICE);
        assert_eq!(c.targets, vec![Target::Daemon, Target::Raw]);
        assert_eq!(c.blocks, 10);
        assert_eq!(c.deadline, Some(Duration::from_millis(1)));
        let per: Vec<Amount> = (0..10).map(|b| c.block_amount(b)).collect();
        assert_eq!(per[0], Amount::Requests(3));
        assert_eq!(per[9], Amount::Requests(2));
        let c = config(&["--duration", "2", "--budget", "p99=20us,max=2ms", "--raw-only"]).unwrap();
        assert_eq!(c.amount, Amount::Time(Duration::from_secs(2)));
        assert_eq!(c.deadline, Some(Duration::from_millis(2)));
        assert_eq!(c.targets, vec![Target::Raw]);
        assert_eq!(config(&["--duration", "500ms"]).unwrap().amount, Amount::Time(Duration::from_millis(500)));
    }

    #[test]
    fn scraping() {
        let c = config(&["--scrape", "50ms", "--spawn-daemon", "--raw", "--requests", "40"]).unwrap();
        assert_eq!(c.targets, vec![Target::Daemon, Target::Scraped, Target::Raw]);
        assert_eq!(c.scrape, Some(ScrapeConfig { period: Duration::from_millis(50), addr: None }));
        assert_eq!(c.blocks, 10);
        let c = config(&["--scrape", "1s", "--metrics-addr", "127.0.0.1:9464"]).unwrap();
        assert_eq!(c.targets, vec![Target::Daemon, Target::Scraped]);
        assert_eq!(c.scrape.unwrap().addr, Some("127.0.0.1:9464".parse().unwrap()));
        let e = config(&["--scrape", "100ms"]).unwrap_err();
        assert!(e.message.contains("--scrape needs") && e.message.contains("--metrics-addr"), "{}", e.message);
        let e = config(&["--scrape", "100", "--spawn-daemon"]).unwrap_err();
        assert!(e.message.starts_with("--scrape: "), "{}", e.message);
    }

    #[test]
    fn bad_arguments_are_input_errors() {
        for bad in [
            &["--rate", "0"][..],
            &["--rate", "1000", "--closed-loop"],
            &["--duration", "-1"],
            &["--duration", "1", "--requests", "5"],
            &["--requests", "5", "--raw"],
            &["--budget", "p99=20"],
            &["--deadline", "soon"],
            &["--plot", "x.pdf"],
            &["--uncorrected"],
            &["--cpu", "x"],
            &["--wait", "sleep"],
            &["--clients", "0"],
            &["--service", ""],
            &["--case", "8"],
            &["--kind", "dynamics"],
            &["--window", "0"],
            &["--window", "65"],
            &["--platform", "nonesuch"],
            &["--scrape", "100ms"],
            &["--scrape", "100ms", "--spawn-daemon", "--raw-only"],
            &["--scrape", "0ms", "--spawn-daemon"],
            &["--scrape", "100", "--spawn-daemon"],
            &["--metrics-addr", "127.0.0.1:9464"],
            &["--scrape", "100ms", "--metrics-addr", "localhost"],
        ] {
            let e = config(bad).err().unwrap_or_else(|| panic!("{bad:?} accepted"));
            assert_eq!(e.code, sgp_ipc::exit::BAD_INPUT, "{bad:?}");
        }
    }
}
