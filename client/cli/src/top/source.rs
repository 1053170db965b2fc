//! Where `sgp top` gets its figures: the daemons' statistics services
//! (`N/stats`, [`sgp_ipc::stats_wire`]), read by a thread of its own that
//! sends an [`Update`] to the view whenever a sample arrives (and every
//! [`POLL`] in any case, so that a daemon that stopped publishing is seen
//! to have stopped).

use std::sync::mpsc::Sender;
use std::time::{Duration, Instant};

use iceoryx2::prelude::PortFactory;
use sgp_ipc::attributes;
use sgp_ipc::service::{self, IpcNode};
use sgp_ipc::stats_wire::{self, Snapshot, StatsService, StatsSubscriber};

/// How often the thread looks for samples (and for new daemons).
pub const POLL: Duration = Duration::from_millis(50);
/// Periods without a new sample after which a daemon counts as stopped.
pub const STOPPED_AFTER_PERIODS: u32 = 3;

/// What `sgp top` watches: one service, or every sgp statistics service found.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Watch {
    /// The daemon of this request service.
    One(String),
    /// Every daemon in this iceoryx2 root.
    All,
}

/// One daemon as the view sees it.
#[derive(Debug, Clone, PartialEq)]
pub struct DaemonView {
    /// Its request service `N`.
    pub service: String,
    /// What it serves (platform name and short hash, or echo), from the
    /// statistics service's attributes.
    pub serves: String,
    /// The platform's full content hash, when it serves one.
    pub platform_hash: Option<String>,
    /// The latest sample.
    pub latest: Option<Snapshot>,
    /// The sample before it (for rates).
    pub previous: Option<Snapshot>,
    /// Time since the latest sample arrived.
    pub since_latest: Option<Duration>,
    /// No sample came while `--once` or `--json` waited for one (a daemon
    /// that no longer publishes: stopped, hung, killed).
    pub gave_up: bool,
}

/// A daemon's state, as `sgp top` tells it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Liveness {
    /// No sample yet (still waiting for the first).
    Waiting,
    /// Samples arrive (whether or not it has requests: idle is live).
    Live,
    /// No new sample for [`STOPPED_AFTER_PERIODS`] periods, or none at all
    /// while `--once`/`--json` waited.
    Stopped,
}

impl Liveness {
    /// `waiting`, `live`, `stopped`.
    pub fn name(self) -> &'static str {
        match self {
            Liveness::Waiting => "waiting",
            Liveness::Live => "live",
            Liveness::Stopped => "stopped",
        }
    }
}

impl DaemonView {
    /// Whether it publishes.
    pub fn liveness(&self) -> Liveness {
        match (&self.latest, self.since_latest) {
            (Some(s), Some(age)) => {
                let period = Duration::from_nanos(s.daemon.period_ns.max(1));
                if age > period * STOPPED_AFTER_PERIODS {
                    Liveness::Stopped
                } else {
                    Liveness::Live
                }
            }
            _ if self.gave_up => Liveness::Stopped,
            _ => Liveness::Waiting,
        }
    }
}

/// What the source thread sends.
#[derive(Debug)]
pub enum Update {
    /// Every watched daemon, as of now.
    Daemons(Vec<DaemonView>),
    /// The source cannot work (no iceoryx2 node).
    Failed(String),
}

struct Watched {
    view: DaemonView,
    subscriber: StatsSubscriber,
    _service: StatsService,
    arrived: Option<Instant>,
}

/// The request services of every statistics service in this process's
/// iceoryx2 root.
pub fn discover() -> Vec<String> {
    sgp_client::services::running()
}

fn open(node: &IpcNode, name: &str) -> Result<Watched, String> {
    let stats = stats_wire::open_stats(node, name).map_err(|e| e.to_string())?;
    let subscriber =
        stats.subscriber_builder().create().map_err(|e| format!("cannot subscribe to `{name}/stats`: {e:?}"))?;
    let (serves, platform_hash) = match attributes::served(stats.attributes()) {
        Ok(s) => (s.to_string(), s.platform().map(|p| p.hash.to_string())),
        Err(why) => (format!("unknown ({})", why.0), None),
    };
    Ok(Watched {
        view: DaemonView {
            service: name.to_string(),
            serves,
            platform_hash,
            latest: None,
            previous: None,
            since_latest: None,
            gave_up: false,
        },
        subscriber,
        _service: stats,
        arrived: None,
    })
}

/// Takes every waiting sample of `w`; true when a new one arrived.
fn drain(w: &mut Watched) -> bool {
    let mut fresh = false;
    while let Ok(Some(sample)) = w.subscriber.receive() {
        let snap = Snapshot { daemon: *sample.user_header(), clients: sample.payload().to_vec() };
        if w.view.latest.as_ref().is_some_and(|l| l.daemon.seq == snap.daemon.seq && l.daemon.pid == snap.daemon.pid) {
            continue;
        }
        w.view.previous = w.view.latest.replace(snap);
        w.arrived = Some(Instant::now());
        fresh = true;
    }
    fresh
}

/// The source's state on its own thread (iceoryx2 ports stay on the thread
/// that made them).
pub struct Source {
    node: IpcNode,
    watch: Watch,
    watched: Vec<Watched>,
    last_discovery: Option<Instant>,
    /// Why the last daemon that could not be opened was not.
    pub last_error: Option<String>,
}

impl std::fmt::Debug for Source {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Source").field("watch", &self.watch).field("daemons", &self.watched.len()).finish()
    }
}

impl Source {
    /// A source with its own iceoryx2 node.
    pub fn new(watch: Watch) -> Result<Self, String> {
        let node = service::node(&format!("sgp-top.{}", std::process::id())).map_err(|e| e.to_string())?;
        Ok(Self { node, watch, watched: Vec::new(), last_discovery: None, last_error: None })
    }

    /// Opens the daemons not yet watched (every second at most), takes the
    /// samples waiting; returns the views and whether anything changed.
    pub fn poll(&mut self) -> (Vec<DaemonView>, bool) {
        let mut changed = false;
        if self.last_discovery.is_none_or(|t| t.elapsed() >= Duration::from_millis(500)) {
            self.last_discovery = Some(Instant::now());
            let names = match &self.watch {
                Watch::One(n) => vec![n.clone()],
                Watch::All => discover(),
            };
            for n in names {
                if !self.watched.iter().any(|w| w.view.service == n) {
                    match open(&self.node, &n) {
                        Ok(w) => {
                            self.watched.push(w);
                            changed = true;
                        }
                        Err(e) => self.last_error = Some(e),
                    }
                }
            }
        }
        for w in &mut self.watched {
            changed |= drain(w);
            w.view.since_latest = w.arrived.map(|t| t.elapsed());
        }
        (self.watched.iter().map(|w| w.view.clone()).collect(), changed)
    }

    /// The views once every watched daemon has sent a sample, or `within`
    /// has passed (then as they are, those without a sample marked
    /// `gave_up`; none found: empty).
    pub fn first_samples(&mut self, within: Duration) -> Vec<DaemonView> {
        let until = Instant::now() + within;
        loop {
            let (mut views, _) = self.poll();
            let all = !views.is_empty() && views.iter().all(|v| v.latest.is_some());
            if all || Instant::now() >= until {
                for v in &mut views {
                    v.gave_up = v.latest.is_none();
                }
                return views;
            }
            std::thread::sleep(Duration::from_millis(10));
        }
    }
}

/// The source thread of the interactive view: sends the views every
/// [`POLL`] until the receiver is gone.
pub fn spawn(watch: Watch, tx: Sender<Update>) -> std::io::Result<std::thread::JoinHandle<()>> {
    std::thread::Builder::new().name("sgp-top-source".into()).spawn(move || {
        let mut source = match Source::new(watch) {
            Ok(s) => s,
            Err(e) => {
                let _ = tx.send(Update::Failed(e));
                return;
            }
        };
        loop {
            let (views, _) = source.poll();
            if tx.send(Update::Daemons(views)).is_err() {
                return;
            }
            std::thread::sleep(POLL);
        }
    })
}
