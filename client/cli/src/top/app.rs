//! `sgp top`'s state: the daemons' latest views, the sort order, the
//! picked client, whether the histogram shows; key and update handlers
//! that only change this state (drawing is `ui.rs`'s).

use crossterm::event::{KeyCode, KeyEvent, KeyModifiers};
use sgp_ipc::stats_wire::{self, ClientStats, DaemonStats, Snapshot, NEVER};

use super::source::{DaemonView, Liveness, Update};

/// What the client rows are sorted by (descending, except pid).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum SortKey {
    /// Requests per second over the last period (the default).
    #[default]
    Load,
    /// Requests since start.
    Requests,
    /// Failed samples (a status other than ok) since start.
    Failed,
    /// Age of the last request.
    Age,
    /// Process id (ascending).
    Pid,
}

impl SortKey {
    /// Every key, with the key that selects it.
    pub const KEYS: [(char, SortKey); 5] = [
        ('l', SortKey::Load),
        ('r', SortKey::Requests),
        ('f', SortKey::Failed),
        ('a', SortKey::Age),
        ('p', SortKey::Pid),
    ];

    /// Its name in the header.
    pub fn name(self) -> &'static str {
        match self {
            SortKey::Load => "load",
            SortKey::Requests => "requests",
            SortKey::Failed => "failed",
            SortKey::Age => "age",
            SortKey::Pid => "pid",
        }
    }
}

/// One client row, with its rates.
#[derive(Debug, Clone, PartialEq)]
pub struct ClientRow {
    /// The daemon's request service.
    pub service: String,
    /// The client's figures.
    pub stats: ClientStats,
    /// Requests per second over the last period.
    pub requests_per_s: f64,
    /// Samples per second over the last period.
    pub samples_per_s: f64,
}

impl ClientRow {
    /// Samples with a status other than ok.
    pub fn failed(&self) -> u64 {
        self.stats.samples - self.stats.samples_by_status[0].min(self.stats.samples)
    }
}

/// Per-second rate of a counter between two samples.
pub fn rate(now: u64, before: u64, d_now: &DaemonStats, d_before: &DaemonStats) -> f64 {
    let dt = d_now.uptime_ns.saturating_sub(d_before.uptime_ns) as f64 / 1e9;
    if dt > 0.0 {
        now.saturating_sub(before) as f64 / dt
    } else {
        0.0
    }
}

/// The daemon's requests and samples per second over its last period.
pub fn daemon_rates(v: &DaemonView) -> (f64, f64) {
    match (&v.latest, &v.previous) {
        (Some(l), Some(p)) if l.daemon.pid == p.daemon.pid => (
            rate(l.daemon.requests, p.daemon.requests, &l.daemon, &p.daemon),
            rate(l.daemon.samples, p.daemon.samples, &l.daemon, &p.daemon),
        ),
        _ => (0.0, 0.0),
    }
}

/// The daemon's CPU use over its last period (percent of one core).
pub fn daemon_cpu(v: &DaemonView) -> f64 {
    match (&v.latest, &v.previous) {
        (Some(l), Some(p)) if l.daemon.pid == p.daemon.pid => {
            100.0 * rate(l.daemon.cpu_time_ns, p.daemon.cpu_time_ns, &l.daemon, &p.daemon) / 1e9
        }
        _ => 0.0,
    }
}

fn rows_of(v: &DaemonView) -> Vec<ClientRow> {
    let Some(l) = &v.latest else { return Vec::new() };
    let before = |id: [u64; 2]| -> Option<(&ClientStats, &Snapshot)> {
        let p = v.previous.as_ref().filter(|p| p.daemon.pid == l.daemon.pid)?;
        p.clients.iter().find(|c| c.id == id).map(|c| (c, p))
    };
    l.clients
        .iter()
        .map(|c| {
            let (rps, sps) = match before(c.id) {
                Some((b, p)) => (
                    rate(c.requests, b.requests, &l.daemon, &p.daemon),
                    rate(c.samples, b.samples, &l.daemon, &p.daemon),
                ),
                None => (0.0, 0.0),
            };
            ClientRow { service: v.service.clone(), stats: *c, requests_per_s: rps, samples_per_s: sps }
        })
        .collect()
}

/// The state of the view.
#[derive(Debug, Clone, Default)]
pub struct App {
    /// The daemons, as of the last update.
    pub daemons: Vec<DaemonView>,
    /// Every daemon's client rows, sorted.
    pub rows: Vec<ClientRow>,
    /// The sort order.
    pub sort: SortKey,
    /// The picked row (index into `rows`).
    pub selected: usize,
    /// Whether the latency histogram shows.
    pub show_histogram: bool,
    /// Whether the view ends.
    pub should_quit: bool,
    /// Why the source failed, if it did.
    pub error: Option<String>,
}

impl App {
    /// A view of these daemons.
    pub fn new(daemons: Vec<DaemonView>) -> Self {
        let mut app = Self::default();
        app.set_daemons(daemons);
        app
    }

    fn set_daemons(&mut self, daemons: Vec<DaemonView>) {
        let picked = self.rows.get(self.selected).map(|r| (r.service.clone(), r.stats.id));
        self.daemons = daemons;
        self.rows = self.daemons.iter().flat_map(rows_of).collect();
        self.sort_rows();
        // The same client stays picked across updates and sorts.
        if let Some((service, id)) = picked {
            if let Some(k) = self.rows.iter().position(|r| r.service == service && r.stats.id == id) {
                self.selected = k;
            }
        }
        self.selected = self.selected.min(self.rows.len().saturating_sub(1));
    }

    fn sort_rows(&mut self) {
        let key = self.sort;
        let by = |r: &ClientRow| -> (f64, u64) {
            match key {
                SortKey::Load => (-r.requests_per_s, u64::MAX - r.stats.requests),
                SortKey::Requests => (0.0, u64::MAX - r.stats.requests),
                SortKey::Failed => (0.0, u64::MAX - r.failed()),
                SortKey::Age => {
                    (0.0, if r.stats.last_request_age_ns == NEVER { u64::MAX } else { r.stats.last_request_age_ns })
                }
                SortKey::Pid => (0.0, r.stats.pid),
            }
        };
        self.rows.sort_by(|a, b| {
            let (ka, kb) = (by(a), by(b));
            ka.0.total_cmp(&kb.0)
                .then(ka.1.cmp(&kb.1))
                .then(stats_wire::whole(a.stats.id).cmp(&stats_wire::whole(b.stats.id)))
        });
    }

    /// A new update from the source.
    pub fn on_update(&mut self, update: Update) {
        match update {
            Update::Daemons(d) => self.set_daemons(d),
            Update::Failed(e) => self.error = Some(e),
        }
    }

    /// A key press.
    pub fn on_key(&mut self, key: KeyEvent) {
        match key.code {
            KeyCode::Char('q') | KeyCode::Esc => self.should_quit = true,
            KeyCode::Char('c') if key.modifiers.contains(KeyModifiers::CONTROL) => self.should_quit = true,
            KeyCode::Char('h') => self.show_histogram = !self.show_histogram,
            KeyCode::Down | KeyCode::Char('j') => {
                self.selected = (self.selected + 1).min(self.rows.len().saturating_sub(1))
            }
            KeyCode::Up | KeyCode::Char('k') => self.selected = self.selected.saturating_sub(1),
            KeyCode::Char(c) => {
                if let Some((_, key)) = SortKey::KEYS.iter().find(|(k, _)| *k == c) {
                    let picked = self.rows.get(self.selected).map(|r| (r.service.clone(), r.stats.id));
                    self.sort = *key;
                    self.sort_rows();
                    if let Some((service, id)) = picked {
                        self.selected =
                            self.rows.iter().position(|r| r.service == service && r.stats.id == id).unwrap_or(0);
                    }
                }
            }
            _ => {}
        }
    }

    /// The daemon whose histogram shows: the picked client's, else the first.
    pub fn histogram_daemon(&self) -> Option<&DaemonView> {
        let service = self.rows.get(self.selected).map(|r| r.service.as_str());
        self.daemons.iter().find(|d| Some(d.service.as_str()) == service).or(self.daemons.first())
    }

    /// Whether every daemon is stopped or none is found.
    pub fn all_stopped(&self) -> bool {
        self.daemons.iter().all(|d| d.liveness() != Liveness::Live)
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use std::time::Duration;

    pub(crate) fn view(service: &str, clients: &[(u128, u64, u64)], uptime_s: u64) -> DaemonView {
        let snap = |scale: u64, up: u64| Snapshot {
            daemon: DaemonStats {
                seq: up,
                pid: 1,
                period_ns: 1_000_000_000,
                uptime_ns: up * 1_000_000_000,
                requests: clients.iter().map(|c| c.1).sum::<u64>() * scale / 2,
                ..DaemonStats::default()
            },
            clients: clients
                .iter()
                .map(|&(id, requests, pid)| ClientStats {
                    id: stats_wire::halves(id),
                    pid,
                    requests: requests * scale / 2,
                    samples: requests * scale / 2,
                    samples_by_status: {
                        let mut s = [0; stats_wire::STATUS_SLOTS];
                        s[0] = requests * scale / 2 - pid % 3;
                        s
                    },
                    last_request_age_ns: pid * 1000,
                    ..ClientStats::default()
                })
                .collect(),
        };
        DaemonView {
            service: service.into(),
            serves: "tsai2000 (2a4bcacadc49)".into(),
            platform_hash: None,
            latest: Some(snap(2, uptime_s)),
            previous: Some(snap(1, uptime_s - 1)),
            since_latest: Some(Duration::from_millis(10)),
            gave_up: false,
        }
    }

    fn key(c: char) -> KeyEvent {
        KeyEvent::new(KeyCode::Char(c), KeyModifiers::NONE)
    }

    #[test]
    fn rows_sort_by_load_then_by_key_and_the_pick_follows() {
        let mut app = App::new(vec![view("a", &[(1, 100, 30), (2, 400, 10), (3, 200, 20)], 5)]);
        // Load: requests per second over the last period (half the requests here).
        let ids: Vec<u128> = app.rows.iter().map(|r| stats_wire::whole(r.stats.id)).collect();
        assert_eq!(ids, [2, 3, 1]);
        assert_eq!(app.rows[0].requests_per_s, 200.0);
        app.selected = 2; // client 1
        app.on_key(key('p'));
        let ids: Vec<u128> = app.rows.iter().map(|r| stats_wire::whole(r.stats.id)).collect();
        assert_eq!(ids, [2, 3, 1]);
        assert_eq!(app.sort, SortKey::Pid);
        assert_eq!(stats_wire::whole(app.rows[app.selected].stats.id), 1, "the pick follows its client");
        app.on_key(key('a'));
        assert_eq!(app.rows.iter().map(|r| r.stats.pid).collect::<Vec<_>>(), [10, 20, 30]);
        app.on_key(key('f'));
        assert_eq!(app.rows[0].failed(), 2);
        app.on_key(KeyEvent::new(KeyCode::Up, KeyModifiers::NONE));
        app.on_key(KeyEvent::new(KeyCode::Up, KeyModifiers::NONE));
        app.on_key(KeyEvent::new(KeyCode::Up, KeyModifiers::NONE));
        assert_eq!(app.selected, 0);
        assert!(!app.show_histogram);
        app.on_key(key('h'));
        assert!(app.show_histogram);
        assert!(!app.should_quit);
        app.on_key(key('q'));
        assert!(app.should_quit);
    }

    /// Rates over the last period: requests and samples apart (samples
    /// are twice the requests here), the daemon's CPU in percent of a core,
    /// and none across a restart (another pid: its counters began again).
    #[test]
    fn rates_are_per_second_over_the_period_and_none_across_a_restart() {
        let mut v = view("a", &[(1, 100, 30)], 5);
        for snap in [v.latest.as_mut().unwrap(), v.previous.as_mut().unwrap()] {
            let c = &mut snap.clients[0];
            c.samples = 2 * c.requests;
        }
        v.latest.as_mut().unwrap().daemon.samples = 300;
        v.previous.as_mut().unwrap().daemon.samples = 100;
        v.latest.as_mut().unwrap().daemon.cpu_time_ns = 750_000_000;
        v.previous.as_mut().unwrap().daemon.cpu_time_ns = 500_000_000;
        let row = &App::new(vec![v.clone()]).rows[0];
        assert_eq!((row.requests_per_s, row.samples_per_s), (50.0, 100.0));
        assert_eq!(daemon_rates(&v), (50.0, 200.0));
        assert_eq!(daemon_cpu(&v), 25.0, "a quarter of a core");
        v.previous.as_mut().unwrap().daemon.pid = 2;
        assert_eq!((daemon_rates(&v), daemon_cpu(&v)), ((0.0, 0.0), 0.0));
        let row = &App::new(vec![v]).rows[0];
        assert_eq!((row.requests_per_s, row.samples_per_s), (0.0, 0.0));
    }

    /// The age sort puts a client that never sent last; the picked client
    /// stays picked when an update reorders the rows; up moves one row;
    /// the histogram is the picked client's daemon's.
    #[test]
    fn the_pick_the_age_order_and_the_histogram_follow_the_client() {
        let mut app = App::new(vec![view("a", &[(1, 100, 30), (2, 400, 10)], 5), view("b", &[(3, 200, 20)], 5)]);
        app.rows.iter_mut().for_each(|r| r.stats.last_request_age_ns = r.stats.pid);
        let never = app.rows.iter().position(|r| r.stats.pid == 10).unwrap();
        app.rows[never].stats.last_request_age_ns = NEVER;
        app.on_key(key('a'));
        assert_eq!(app.rows.iter().map(|r| r.stats.pid).collect::<Vec<_>>(), [20, 30, 10]);
        // Pick client 3 (daemon b): the histogram is b's.
        app.on_key(key('l'));
        app.selected = app.rows.iter().position(|r| stats_wire::whole(r.stats.id) == 3).unwrap();
        assert_eq!(app.histogram_daemon().unwrap().service, "b");
        // An update where client 3 sends the most moves it first: still picked.
        let update = vec![view("a", &[(1, 100, 30), (2, 400, 10)], 6), view("b", &[(3, 900, 20)], 6)];
        app.on_update(Update::Daemons(update));
        assert_eq!(stats_wire::whole(app.rows[app.selected].stats.id), 3);
        assert_eq!(app.selected, 0);
        app.on_key(KeyEvent::new(KeyCode::Down, KeyModifiers::NONE));
        app.on_key(KeyEvent::new(KeyCode::Down, KeyModifiers::NONE));
        app.on_key(KeyEvent::new(KeyCode::Up, KeyModifiers::NONE));
        assert_eq!(app.selected, 1, "down twice, up once");
        // One daemon stopped, one live: not all stopped.
        let mut stopped = view("c", &[], 5);
        stopped.since_latest = Some(Duration::from_secs(10));
        assert!(!App::new(vec![stopped.clone(), view("a", &[], 5)]).all_stopped());
        assert!(App::new(vec![stopped]).all_stopped());
    }

    #[test]
    fn a_daemon_without_new_samples_for_three_periods_is_stopped() {
        let mut v = view("a", &[], 5);
        assert_eq!(v.liveness(), Liveness::Live);
        v.since_latest = Some(Duration::from_millis(3100));
        assert_eq!(v.liveness(), Liveness::Stopped);
        v.latest = None;
        assert_eq!(v.liveness(), Liveness::Waiting);
        v.gave_up = true;
        assert_eq!(v.liveness(), Liveness::Stopped, "--once found the service but no sample");
        assert!(App::new(vec![v]).all_stopped());
    }
}
