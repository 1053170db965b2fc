//! Several bench clients: one `sgp bench-worker` process each (hidden
//! subcommand of this same executable), driven by the parent over a pipe.
//!
//! Protocol, one line each. Parent -> worker (stdin): `run TARGET requests N`,
//! `run TARGET time_ns N`, `finish`. Worker -> parent (stdout): `ready`
//! (connected), `progress N` (requests done so far, every 250 ms when asked
//! for), `done` (a block finished), the result in the form of
//! [`ClientResult`], `error MESSAGE`. So the parent starts every block on
//! every client at once, and switches targets between blocks.

use super::error::ArgsError;
use std::io::{BufRead, BufReader, Write};
use std::process::{Child, ChildStdin, Command, Stdio};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering::Relaxed};
use std::sync::mpsc::{channel, Receiver, Sender};
use std::sync::Arc;
use std::time::Duration;

use clap::Args;
use sgp_core::Case;
use sgp_ipc::wait::WaitPolicy;
use sgp_ipc::wire::Kind;

use super::harness::{Amount, LoopConfig, Target};
use super::result::{ClientResult, BEGIN, END};
use super::session::{Session, SessionSpec};
use sgp_client::pacing::Pacing;
use sgp_client::spawn::stop_with_parent;
use sgp_ipc::exit::{Failure, OK, RUNTIME};

/// Arguments of `sgp bench-worker` (started by `sgp bench --clients N`).
#[derive(Debug, Clone, Args)]
pub struct WorkerArgs {
    /// 1-based client number.
    #[arg(long)]
    pub client: usize,
    /// TARGET=SERVICE, once per target.
    #[arg(long = "target", value_name = "TARGET=SERVICE", required = true)]
    pub targets: Vec<String>,
    /// How the client waits.
    #[command(flatten)]
    pub wait: WaitPolicy,
    /// Trajectory case.
    #[arg(long)]
    pub case: u8,
    /// What the requests ask.
    #[arg(long, value_enum)]
    pub kind: Kind,
    /// Samples per request.
    #[arg(long)]
    pub window: usize,
    /// The platform of the requests.
    #[arg(long)]
    pub platform: String,
    /// Rate (absent: closed loop).
    #[arg(long)]
    pub rate: Option<f64>,
    /// Deadline (ns).
    #[arg(long)]
    pub deadline_ns: Option<u64>,
    /// Answer timeout (ns).
    #[arg(long)]
    pub timeout_ns: u64,
    /// Warm-up requests per block.
    #[arg(long)]
    pub warmup: u64,
    /// Schedule offset (ns).
    #[arg(long, default_value_t = 0)]
    pub phase_ns: u64,
    /// CPU to pin to.
    #[arg(long)]
    pub cpu: Option<usize>,
    /// Monotonic origin of the time series (ns).
    #[arg(long)]
    pub origin_ns: u64,
    /// Report progress lines.
    #[arg(long)]
    pub progress: bool,
}

impl WorkerArgs {
    /// The command line for `spec`.
    pub fn command_line(spec: &SessionSpec, progress: bool) -> Vec<String> {
        let c = &spec.config;
        let mut a = vec!["bench-worker".to_string(), "--client".into(), spec.client.to_string()];
        for (t, s) in &spec.services {
            a.extend(["--target".into(), format!("{}={s}", t.name())]);
        }
        a.extend(spec.wait.to_args());
        a.extend(["--case".into(), spec.case.number().to_string()]);
        a.extend(["--kind".into(), c.kind.name().into(), "--window".into(), c.window.to_string()]);
        a.extend(["--platform".into(), spec.platform.clone()]);
        if let Pacing::Rate { hz, .. } = c.pacing {
            a.extend(["--rate".into(), hz.to_string()]);
        }
        if let Some(d) = c.deadline {
            a.extend(["--deadline-ns".into(), d.as_nanos().to_string()]);
        }
        a.extend(["--timeout-ns".into(), c.timeout.as_nanos().to_string(), "--warmup".into(), c.warmup.to_string()]);
        a.extend(["--phase-ns".into(), c.phase.as_nanos().to_string()]);
        if let Some(cpu) = spec.cpu {
            a.extend(["--cpu".into(), cpu.to_string()]);
        }
        a.extend(["--origin-ns".into(), spec.origin_ns.to_string()]);
        if progress {
            a.push("--progress".into());
        }
        a
    }

    /// The spec these arguments describe.
    pub fn spec(&self) -> Result<SessionSpec, ArgsError> {
        let mut services = Vec::new();
        for t in &self.targets {
            let (name, service) = t.split_once('=').ok_or_else(|| ArgsError::Target(t.clone()))?;
            let target = Target::from_name(name).ok_or_else(|| ArgsError::Target(t.clone()))?;
            services.push((target, service.to_string()));
        }
        let pacing = match self.rate {
            Some(hz) => Pacing::rate(hz).map_err(ArgsError::Rate)?,
            None => Pacing::ClosedLoop,
        };
        Ok(SessionSpec {
            client: self.client,
            services,
            wait: self.wait,
            case: Case::new(self.case).ok_or(ArgsError::Case(self.case))?,
            platform: self.platform.clone(),
            config: LoopConfig {
                pacing,
                deadline: self.deadline_ns.map(Duration::from_nanos),
                timeout: Duration::from_nanos(self.timeout_ns),
                warmup: self.warmup,
                phase: Duration::from_nanos(self.phase_ns),
                kind: self.kind,
                window: self.window,
            },
            cpu: self.cpu,
            origin_ns: self.origin_ns,
        })
    }
}

fn say(line: &str) {
    let mut out = std::io::stdout().lock();
    let _ = writeln!(out, "{line}");
    let _ = out.flush();
}

/// `sgp bench-worker`: connects, then obeys the parent's lines on stdin.
pub fn run(args: &WorkerArgs) -> Result<u8, Failure> {
    let fail = |message: String| {
        say(&format!("error {}", message.replace('\n', " ")));
        Err(Failure { code: RUNTIME, message })
    };
    let spec = match args.spec() {
        Ok(s) => s,
        Err(e) => return fail(e.to_string()),
    };
    let done = Arc::new(AtomicU64::new(0));
    let mut session = match Session::connect(&spec, done.clone()) {
        Ok(s) => s,
        Err(e) => return fail(e.to_string()),
    };
    let stop = Arc::new(AtomicBool::new(false));
    let reporter = args.progress.then(|| {
        let (done, stop) = (done.clone(), stop.clone());
        std::thread::spawn(move || {
            let mut last = u64::MAX;
            while !stop.load(Relaxed) {
                let n = done.load(Relaxed);
                if n != last {
                    say(&format!("progress {n}"));
                    last = n;
                }
                std::thread::sleep(Duration::from_millis(250));
            }
        })
    });
    say("ready");
    let mut line = String::new();
    let stdin = std::io::stdin();
    let outcome = loop {
        line.clear();
        match stdin.lock().read_line(&mut line) {
            Ok(0) => break Err("the parent closed the pipe".to_string()),
            Ok(_) => {}
            Err(e) => break Err(format!("reading the parent's commands: {e}")),
        }
        let f: Vec<&str> = line.split_whitespace().collect();
        match f[..] {
            ["run", target, unit, n] => {
                let (Some(t), Ok(n)) = (Target::from_name(target), n.parse::<u64>()) else {
                    break Err(format!("bad command `{}`", line.trim()));
                };
                let amount = match unit {
                    "requests" => Amount::Requests(n),
                    "time_ns" => Amount::Time(Duration::from_nanos(n)),
                    _ => break Err(format!("bad command `{}`", line.trim())),
                };
                if let Err(e) = session.run(t, amount) {
                    break Err(e.to_string());
                }
                say("done");
            }
            ["finish"] => break Ok(()),
            _ => break Err(format!("bad command `{}`", line.trim())),
        }
    };
    stop.store(true, Relaxed);
    if let Some(r) = reporter {
        let _ = r.join();
    }
    match outcome {
        Ok(()) => {
            let mut out = std::io::stdout().lock();
            session.result().write(&mut out).and_then(|()| out.flush()).map_err(Failure::runtime)?;
            Ok(OK)
        }
        Err(e) => fail(e),
    }
}

enum Msg {
    Ready,
    Done,
    Result(Box<ClientResult>),
    Error(String),
    Exited,
}

/// The parent's side: the worker processes.
#[derive(Debug)]
pub struct Workers {
    children: Vec<(Child, ChildStdin)>,
    rx: Receiver<(usize, Msg)>,
}

impl std::fmt::Debug for Msg {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Msg::Ready => "ready",
            Msg::Done => "done",
            Msg::Result(_) => "result",
            Msg::Error(_) => "error",
            Msg::Exited => "exited",
        })
    }
}

fn read_worker(i: usize, out: impl std::io::Read, progress: Arc<AtomicU64>, tx: Sender<(usize, Msg)>) {
    let mut lines = BufReader::new(out).lines();
    while let Some(Ok(line)) = lines.next() {
        let msg = if let Some(n) = line.strip_prefix("progress ") {
            progress.store(n.trim().parse().unwrap_or(0), Relaxed);
            continue;
        } else if line == "ready" {
            Msg::Ready
        } else if line == "done" {
            Msg::Done
        } else if let Some(e) = line.strip_prefix("error ") {
            Msg::Error(e.to_string())
        } else if line.starts_with(BEGIN) {
            let mut text = line + "\n";
            for l in lines.by_ref() {
                let Ok(l) = l else { break };
                let end = l == END;
                text += &l;
                text.push('\n');
                if end {
                    break;
                }
            }
            match ClientResult::read(&text) {
                Ok(r) => Msg::Result(Box::new(r)),
                Err(e) => Msg::Error(format!("unreadable result: {e}")),
            }
        } else {
            Msg::Error(format!("unexpected output `{line}`"))
        };
        if tx.send((i, msg)).is_err() {
            return;
        }
    }
    let _ = tx.send((i, Msg::Exited));
}

impl Workers {
    /// Starts one worker per spec and waits until every one is connected.
    /// `progress[i]` follows worker i's completed requests.
    pub fn start(specs: &[SessionSpec], progress: &[Arc<AtomicU64>], report_progress: bool) -> Result<Self, Failure> {
        let exe = std::env::current_exe().map_err(|e| Failure::runtime(format!("cannot find this executable: {e}")))?;
        let (tx, rx) = channel();
        let mut children = Vec::with_capacity(specs.len());
        for (i, spec) in specs.iter().enumerate() {
            let mut cmd = Command::new(&exe);
            cmd.args(WorkerArgs::command_line(spec, report_progress)).stdin(Stdio::piped()).stdout(Stdio::piped());
            // A killed parent leaves no client behind (it would see its stdin close only after its block).
            stop_with_parent(&mut cmd);
            let mut child =
                cmd.spawn().map_err(|e| Failure::runtime(format!("cannot start bench client {}: {e}", spec.client)))?;
            let (Some(stdin), Some(stdout)) = (child.stdin.take(), child.stdout.take()) else {
                return Err(Failure::runtime("bench client without pipes"));
            };
            let (p, tx) = (progress[i].clone(), tx.clone());
            std::thread::spawn(move || read_worker(i, stdout, p, tx));
            children.push((child, stdin));
        }
        let mut me = Self { children, rx };
        me.expect("connect", |m| matches!(m, Msg::Ready))?;
        Ok(me)
    }

    /// Waits for one message of the awaited kind from every worker.
    fn expect(&mut self, what: &str, want: impl Fn(&Msg) -> bool) -> Result<Vec<Msg>, Failure> {
        let mut got: Vec<Option<Msg>> = (0..self.children.len()).map(|_| None).collect();
        while got.iter().any(Option::is_none) {
            let (i, msg) = self.rx.recv().map_err(|_| Failure::runtime("every bench client is gone"))?;
            if matches!(msg, Msg::Exited) && got[i].is_some() {
                continue; // it exited after its answer (after `finish`)
            }
            if want(&msg) {
                got[i] = Some(msg);
                continue;
            }
            let why = match msg {
                Msg::Error(e) => e,
                Msg::Exited => "it exited".to_string(),
                other => format!("it said `{other:?}`"),
            };
            return Err(Failure::runtime(format!("bench client {} failed to {what}: {why}", i + 1)));
        }
        Ok(got.into_iter().flatten().collect())
    }

    fn tell(&mut self, line: &str) -> Result<(), Failure> {
        for (i, (_, stdin)) in self.children.iter_mut().enumerate() {
            writeln!(stdin, "{line}")
                .and_then(|()| stdin.flush())
                .map_err(|e| Failure::runtime(format!("bench client {}: {e}", i + 1)))?;
        }
        Ok(())
    }

    /// Runs one block on every worker at once; returns when all are done.
    pub fn run(&mut self, target: Target, amount: Amount) -> Result<(), Failure> {
        let line = match amount {
            Amount::Requests(n) => format!("run {} requests {n}", target.name()),
            Amount::Time(d) => format!("run {} time_ns {}", target.name(), d.as_nanos()),
        };
        self.tell(&line)?;
        self.expect("run a block", |m| matches!(m, Msg::Done)).map(drop)
    }

    /// Collects every worker's result; the workers exit.
    pub fn finish(mut self) -> Result<Vec<ClientResult>, Failure> {
        self.tell("finish")?;
        let msgs = self.expect("report", |m| matches!(m, Msg::Result(_)))?;
        Ok(msgs
            .into_iter()
            .filter_map(|m| match m {
                Msg::Result(r) => Some(*r),
                _ => None,
            })
            .collect())
    }
}

impl Drop for Workers {
    fn drop(&mut self) {
        // Normally they exit after `finish`; on an error, closing their
        // stdin ends them, and a stuck one is killed after 2 s.
        for (mut child, stdin) in self.children.drain(..) {
            drop(stdin);
            let deadline = std::time::Instant::now() + Duration::from_secs(2);
            while std::time::Instant::now() < deadline && !matches!(child.try_wait(), Ok(Some(_))) {
                std::thread::sleep(Duration::from_millis(10));
            }
            let _ = child.kill();
            let _ = child.wait();
        }
    }
}
