//! The Zenoh bridge across a network hop whose link is cut again and again,
//! measured from the remote client's side. One implementation for the
//! short version in `tests/tests/bridge_netns.rs` (CI) and for the full
//! run of `scripts/bridge-netns-report.sh` (`tests/examples/bridge_netns.rs`).
//!
//! Three hosts of their own ([`Lab`], as root): `client` runs the remote
//! client (`sgp-remote-calls`), `bridge` runs sgpd and `sgp bridge zenoh`,
//! and `proxy`, between them, forwards the Zenoh TCP connection
//! (`sgp-delay-proxy`: a delay each way and seeded random stalls):
//!
//! ```text
//! client c0 10.77.1.1 --- p0 10.77.1.2  proxy  p1 10.77.2.1 --- b0 10.77.2.2 bridge + sgpd
//! ```
//!
//! Zenoh scouts nowhere: the client connects to the proxy's endpoint, the
//! bridge listens on its own address. The client makes one call at a time
//! (an inverse or forward request of one case-1 sample, alternately, paced
//! at [`Config::period`], each with the deadline [`Config::deadline`]) and
//! prints a line per call ([`Call`]), times on CLOCK_MONOTONIC, which every
//! namespace shares. Per cut: once the client has an answer to a call sent
//! [`Config::settle`] after the last return of the link, the proxy's end
//! of the client's link (`p0`) is set down for [`Config::cut`] (the client
//! sees its link lose carrier; nothing it sends arrives), then up again. The
//! figures ([`Figures`]): each unanswered call's report time against the
//! deadline, the time from the link's return to the first answer, and every
//! answer checked bit for bit against the daemon's handler run here.

use std::time::Duration;

use sgp_core::{Case, Platform};
use sgp_ipc::handler::{handle_into, Physics};
use sgp_ipc::wire::{Kind, RequestHeader, SampleIn, SampleOut};
use sgp_ipc::wire_bytes::bytes_of;

use crate::netns::{monotonic_ns, End, Lab};
use crate::{bin, Daemon, Scope};

/// What to run.
#[derive(Debug, Clone)]
pub struct Config {
    /// How many times the link is cut.
    pub cuts: usize,
    /// How long each cut lasts.
    pub cut: Duration,
    /// How long after the link's return (or the start) a call is sent
    /// whose answer starts the next cut.
    pub settle: Duration,
    /// Each call's deadline.
    pub deadline: Duration,
    /// The client's call period.
    pub period: Duration,
    /// The proxy's delay each way.
    pub delay: Duration,
    /// The proxy's longest stall.
    pub stall_max: Duration,
    /// The mean time between stalls (per direction).
    pub stall_every: Duration,
    /// The seed of the proxy's stalls.
    pub seed: u64,
    /// The goal: service again this soon after the link's return.
    pub service_within: Duration,
}

impl Default for Config {
    fn default() -> Self {
        Self {
            cuts: 20,
            cut: Duration::from_secs(2),
            settle: Duration::from_secs(1),
            deadline: Duration::from_secs(1),
            period: Duration::from_millis(50),
            delay: Duration::from_millis(20),
            stall_max: Duration::from_millis(200),
            stall_every: Duration::from_millis(500),
            seed: 24,
            service_within: Duration::from_secs(1),
        }
    }
}

/// How many distinct samples the calls go through.
const SAMPLES: usize = 100;

/// Call `k`'s request: an inverse (even k) or forward (odd k) request of
/// one case-1 sample.
pub fn request(k: u64) -> (Kind, SampleIn) {
    static INPUTS: std::sync::OnceLock<[Vec<SampleIn>; 2]> = std::sync::OnceLock::new();
    let inputs = INPUTS.get_or_init(|| {
        let model = Platform::preset("tsai2000").expect("the default platform");
        let traj = Case::new(1).expect("case 1").samples(SAMPLES);
        [Kind::Inverse, Kind::Forward].map(|kind| sgp_client::requests::request_inputs(kind, &model, &traj))
    });
    let (kind, i) = if k.is_multiple_of(2) { (Kind::Inverse, 0) } else { (Kind::Forward, 1) };
    (kind, inputs[i][(k / 2) as usize % SAMPLES])
}

/// The answer the daemon gives to call `k` (its handler, run here).
pub fn expected(oracle: &mut Physics, k: u64) -> SampleOut {
    let (kind, s) = request(k);
    let h = RequestHeader { kind: kind.code(), ..Default::default() };
    let mut out = [SampleOut::default()];
    handle_into(oracle, 1, &h, &[s], &mut out);
    out[0]
}

/// What became of a call.
#[derive(Debug, Clone, PartialEq)]
pub enum Outcome {
    /// Answered: the response's seq and the answer's bytes.
    Answered {
        /// The seq the response carried.
        seq: u64,
        /// The answer (one [`SampleOut`]'s bytes).
        bytes: Vec<u8>,
    },
    /// No answer by the deadline; a bridge still served the key.
    Timeout,
    /// No bridge served the key (the client's session had lost it).
    BridgeGone,
    /// Anything else (an error no cut should cause).
    Failed(String),
}

/// One call of the remote client: its line is
/// `call K seq SEQ sent NS done NS (ok SEQ HEX | timeout | gone | failed TEXT)`.
#[derive(Debug, Clone, PartialEq)]
pub struct Call {
    /// The call's number (0-based; its request is [`request`]`(k)`).
    pub k: u64,
    /// The request's seq (0: not sent).
    pub seq: u64,
    /// CLOCK_MONOTONIC (ns) just before the request was sent.
    pub sent_ns: u64,
    /// CLOCK_MONOTONIC (ns) when the answer or the error came.
    pub done_ns: u64,
    /// What came.
    pub outcome: Outcome,
}

fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

fn unhex(text: &str) -> Option<Vec<u8>> {
    let b = text.as_bytes();
    if !b.len().is_multiple_of(2) {
        return None;
    }
    b.chunks(2).map(|p| u8::from_str_radix(std::str::from_utf8(p).ok()?, 16).ok()).collect()
}

impl Call {
    /// Its line.
    pub fn line(&self) -> String {
        let head = format!("call {} seq {} sent {} done {}", self.k, self.seq, self.sent_ns, self.done_ns);
        match &self.outcome {
            Outcome::Answered { seq, bytes } => format!("{head} ok {seq} {}", hex(bytes)),
            Outcome::Timeout => format!("{head} timeout"),
            Outcome::BridgeGone => format!("{head} gone"),
            Outcome::Failed(why) => format!("{head} failed {}", why.replace('\n', " ")),
        }
    }

    /// The call a line says (None: not a call's line).
    pub fn parse(line: &str) -> Option<Self> {
        let mut w = line.split_whitespace();
        let mut field = |name: &str| -> Option<u64> {
            (w.next()? == name).then_some(())?;
            w.next()?.parse().ok()
        };
        let (k, seq, sent_ns, done_ns) = (field("call")?, field("seq")?, field("sent")?, field("done")?);
        let outcome = match w.next()? {
            "ok" => Outcome::Answered { seq: w.next()?.parse().ok()?, bytes: unhex(w.next()?)? },
            "timeout" => Outcome::Timeout,
            "gone" => Outcome::BridgeGone,
            "failed" => Outcome::Failed(w.collect::<Vec<_>>().join(" ")),
            _ => return None,
        };
        Some(Self { k, seq, sent_ns, done_ns, outcome })
    }

    /// Whether it was answered.
    pub fn answered(&self) -> bool {
        matches!(self.outcome, Outcome::Answered { .. })
    }
}

/// One cut, on CLOCK_MONOTONIC (ns).
#[derive(Debug, Clone, Copy)]
pub struct Cut {
    /// Just before the link was set down.
    pub down_ns: u64,
    /// Just before the link was set up again.
    pub up_ns: u64,
    /// The first answer that came after `up_ns`.
    pub served_ns: u64,
}

/// What a run saw.
#[derive(Debug, Clone)]
pub struct Run {
    /// The client's calls, in order.
    pub calls: Vec<Call>,
    /// The cuts.
    pub cuts: Vec<Cut>,
    /// The bridge's stderr (its summary last).
    pub bridge: String,
    /// The proxy's stderr (a line per connection).
    pub proxy: String,
    /// The client's stderr.
    pub client: String,
    /// The UDP sockets open on the hosts once all had started (none: nothing scouts).
    pub udp: Vec<String>,
}

/// The hosts' addresses and the links' ends.
const CLIENT: End<'static> = End { host: "client", interface: "c0", address: "10.77.1.1/24" };
const PROXY_IN: End<'static> = End { host: "proxy", interface: "p0", address: "10.77.1.2/24" };
const PROXY_OUT: End<'static> = End { host: "proxy", interface: "p1", address: "10.77.2.1/24" };
const BRIDGE: End<'static> = End { host: "bridge", interface: "b0", address: "10.77.2.2/24" };

/// The address of an end, without its prefix length.
fn host_of(end: End<'_>) -> &str {
    end.address.split('/').next().unwrap_or(end.address)
}

/// The port in `line` after `prefix` (a ready line naming its endpoint).
fn port_after(line: &str, prefix: &str) -> String {
    let at = line.find(prefix).unwrap_or_else(|| panic!("no `{prefix}` in `{line}`")) + prefix.len();
    line[at..].chars().take_while(char::is_ascii_digit).collect()
}

/// How long any one step may wait for the line it waits for.
const STEP: Duration = Duration::from_secs(30);

/// Makes the lab, runs the cuts, stops everything; returns what was seen.
/// Panics (with what the processes printed) when a step does not happen.
pub fn run(config: &Config) -> Run {
    let lab = Lab::new(&["client", "proxy", "bridge"]);
    lab.link(CLIENT, PROXY_IN);
    lab.link(PROXY_OUT, BRIDGE);
    // What a deployment over a lossy link should set on every host that
    // ends a TCP connection of the path (here the proxy ends the client's):
    // retransmissions of a thin stream at a fixed RTO instead of backing
    // off, so that the first one after a cut's end comes within an RTO
    // (Linux, tcp(7)). With the default backoff the answer can wait for
    // the fourth retransmission, 3.7 s after the cut began (docs/remote.md).
    for host in ["client", "proxy", "bridge"] {
        lab.sysctl(host, "net.ipv4.tcp_thin_linear_timeouts", "1");
    }
    let scope = Scope::new("netns-cuts");
    let daemon = Daemon::start_by(&scope, &[], |program, args| lab.spawn(&scope, "bridge", program, args, true));
    let listen = format!("tcp/{}:0", host_of(BRIDGE));
    let sgp = bin("sgp");
    let mut bridge =
        lab.spawn(&scope, "bridge", &sgp, &["bridge", "zenoh", "--service", &scope.service, "--listen", &listen], true);
    let ready = bridge.wait_stderr(&format!("sgp bridge: ready on `{}`", scope.service), STEP);
    let bridge_at = format!("{}:{}", host_of(BRIDGE), port_after(&ready, &format!("tcp/{}:", host_of(BRIDGE))));
    let ms = |d: Duration| d.as_millis().to_string();
    let mut proxy = lab.spawn(
        &scope,
        "proxy",
        &bin("sgp-delay-proxy"),
        &[
            &format!("{}:0", host_of(PROXY_IN)),
            &bridge_at,
            &ms(config.delay),
            &ms(config.stall_max),
            &ms(config.stall_every),
            &config.seed.to_string(),
        ],
        true,
    );
    let ready = proxy.wait_stderr("sgp-delay-proxy: listening on", STEP);
    let endpoint = format!("tcp/{}:{}", host_of(PROXY_IN), port_after(&ready, &format!("{}:", host_of(PROXY_IN))));
    let mut client = lab.spawn(
        &scope,
        "client",
        &bin("sgp-remote-calls"),
        &[&scope.service, &endpoint, &ms(config.deadline), &ms(config.period)],
        true,
    );
    client.wait_stdout("sgp-remote-calls: connected", STEP);
    // Nothing scouts: no UDP socket on any host, once all are up.
    let udp = ["client", "proxy", "bridge"]
        .iter()
        .flat_map(|h| lab.udp_sockets(h).into_iter().map(move |l| format!("{h}: {l}")))
        .collect();
    let settle_ns = config.settle.as_nanos() as u64;
    let mut since = monotonic_ns();
    let mut cuts = Vec::with_capacity(config.cuts);
    let answered_sent_after =
        |from: u64| move |l: &str| Call::parse(l).is_some_and(|c| c.answered() && c.sent_ns >= from);
    for _ in 0..config.cuts {
        client.wait_stdout_matching(
            "an answer to a call sent after the settling time",
            answered_sent_after(since + settle_ns),
            STEP,
        );
        let down_ns = monotonic_ns();
        lab.set_link(PROXY_IN.host, PROXY_IN.interface, false);
        // The outage itself (a duration, not a readiness wait).
        std::thread::sleep(config.cut);
        let up_ns = monotonic_ns();
        lab.set_link(PROXY_IN.host, PROXY_IN.interface, true);
        let line = client.wait_stdout_matching(
            "an answer after the link's return",
            |l| Call::parse(l).is_some_and(|c| c.answered() && c.done_ns >= up_ns),
            STEP,
        );
        let served_ns = Call::parse(&line).map_or(u64::MAX, |c| c.done_ns);
        cuts.push(Cut { down_ns, up_ns, served_ns });
        since = up_ns;
    }
    client.wait_stdout_matching(
        "an answer to a call sent after the settling time",
        answered_sent_after(since + settle_ns),
        STEP,
    );
    client.signal(libc::SIGTERM);
    let out = client.finish(Duration::from_secs(10));
    bridge.signal(libc::SIGINT);
    let bridge = bridge.finish(Duration::from_secs(10));
    // The bridge's end closed its connections through the proxy: the
    // proxy's line for the last of them has its stalls.
    let last = proxy.stderr_so_far().lines().filter(|l| l.contains(" from ")).count().saturating_sub(1);
    proxy.wait_stderr(&format!("sgp-delay-proxy: connection {last} closed"), STEP);
    proxy.signal(libc::SIGTERM);
    let proxy = proxy.finish(Duration::from_secs(10));
    let _ = daemon.stop();
    let text = |b: &[u8]| String::from_utf8_lossy(b).into_owned();
    Run {
        calls: text(&out.stdout).lines().filter_map(Call::parse).collect(),
        cuts,
        bridge: text(&bridge.stderr),
        proxy: text(&proxy.stderr),
        client: text(&out.stderr),
        udp,
    }
}

/// The figures of a run.
#[derive(Debug, Clone, Default)]
pub struct Figures {
    /// Calls made.
    pub calls: usize,
    /// Answered, right bit for bit.
    pub answered: usize,
    /// Reported as a timeout (a bridge still served the key).
    pub timeouts: usize,
    /// Reported as no bridge (the client's session had lost it).
    pub gone: usize,
    /// Answered wrong (another answer, or the response of another seq).
    pub wrong: usize,
    /// Answered twice (a call or seq seen twice, or the bridge answering
    /// more requests than were sent).
    pub duplicated: usize,
    /// Other errors (each a failure: none is expected).
    pub failed: Vec<String>,
    /// Unanswered calls outside every outage (from a cut to the first
    /// answer after it).
    pub unanswered_outside: usize,
    /// The longest time from a call's send to its report, of the unanswered ones.
    pub max_report: Duration,
    /// The shortest and the median time of an answered call.
    pub fastest: Duration,
    /// The median time of an answered call.
    pub median: Duration,
    /// The longest time of an answered call.
    pub slowest: Duration,
    /// Per cut: from the link's return to the first answer.
    pub service: Vec<Duration>,
    /// What the bridge says it answered.
    pub bridge_answered: Option<u64>,
    /// Connections the proxy saw (1 + reconnections).
    pub connections: usize,
    /// Stalls the proxy held bytes back in.
    pub stalls: u64,
    /// The UDP sockets seen ([`Run::udp`]).
    pub udp: Vec<String>,
}

fn ns(d: u64) -> Duration {
    Duration::from_nanos(d)
}

/// The `q` quantile (0..=1) of sorted `v`.
pub fn quantile(v: &[Duration], q: f64) -> Duration {
    if v.is_empty() {
        return Duration::ZERO;
    }
    v[((v.len() - 1) as f64 * q).round() as usize]
}

fn ms(d: Duration) -> f64 {
    d.as_secs_f64() * 1e3
}

impl Figures {
    /// Counts and checks `run`'s calls.
    pub fn of(run: &Run) -> Self {
        let model = Platform::preset("tsai2000").expect("the default platform");
        let mut oracle = Physics::new(model, 1);
        let mut f = Figures { calls: run.calls.len(), udp: run.udp.clone(), ..Default::default() };
        let mut seen = std::collections::HashSet::new();
        let mut seqs = std::collections::HashSet::new();
        let mut times = Vec::new();
        for c in &run.calls {
            if !seen.insert(c.k) || (c.seq != 0 && !seqs.insert(c.seq)) {
                f.duplicated += 1;
            }
            let in_outage = run.cuts.iter().any(|cut| c.done_ns >= cut.down_ns && c.sent_ns <= cut.served_ns);
            match &c.outcome {
                Outcome::Answered { seq, bytes } => {
                    let want = expected(&mut oracle, c.k);
                    if *seq != c.seq || bytes.as_slice() != bytes_of(&[want]) {
                        f.wrong += 1;
                    } else {
                        f.answered += 1;
                    }
                    times.push(ns(c.done_ns - c.sent_ns));
                }
                unanswered => {
                    match unanswered {
                        Outcome::Timeout => f.timeouts += 1,
                        Outcome::BridgeGone => f.gone += 1,
                        Outcome::Failed(why) => f.failed.push(format!("call {}: {why}", c.k)),
                        Outcome::Answered { .. } => unreachable!(),
                    }
                    f.max_report = f.max_report.max(ns(c.done_ns - c.sent_ns));
                    f.unanswered_outside += usize::from(!in_outage);
                }
            }
        }
        times.sort();
        f.fastest = times.first().copied().unwrap_or_default();
        f.median = quantile(&times, 0.5);
        f.slowest = times.last().copied().unwrap_or_default();
        f.service = run.cuts.iter().map(|c| ns(c.served_ns.saturating_sub(c.up_ns))).collect();
        f.bridge_answered =
            run.bridge.split("sgp bridge: answered ").nth(1).and_then(|r| r.split(' ').next()?.parse().ok());
        // The call in flight when the client was stopped may have been answered too.
        if f.bridge_answered.is_some_and(|n| n > f.calls as u64 + 1) {
            f.duplicated += 1;
        }
        f.connections = run.proxy.lines().filter(|l| l.contains(" from ") && l.contains(" to ")).count();
        f.stalls = run
            .proxy
            .lines()
            .filter(|l| l.contains(" closed: "))
            .flat_map(|l| {
                l.split(" stalls").filter_map(|s| s.rsplit(['(', ' ']).next()?.parse::<u64>().ok()).collect::<Vec<_>>()
            })
            .sum();
        f
    }

    /// What falls short of the goals: every answer right, or reported
    /// within the deadline (`slack` for the report itself), none wrong or
    /// duplicated, none unanswered outside an outage, service again within
    /// `config.service_within` of every return of the link; and the hop as
    /// slow as configured.
    pub fn problems(&self, config: &Config, slack: Duration) -> Vec<String> {
        let mut p = Vec::new();
        if self.answered == 0 {
            p.push("no call was answered".to_string());
        }
        if self.wrong > 0 {
            p.push(format!("{} answers wrong", self.wrong));
        }
        if self.duplicated > 0 {
            p.push(format!("{} answers duplicated", self.duplicated));
        }
        if !self.failed.is_empty() {
            p.push(format!(
                "{} calls failed otherwise: {:?}",
                self.failed.len(),
                &self.failed[..self.failed.len().min(5)]
            ));
        }
        if self.unanswered_outside > 0 {
            p.push(format!("{} calls unanswered outside the outages", self.unanswered_outside));
        }
        if self.max_report > config.deadline + slack {
            p.push(format!(
                "an unanswered call reported after {:.1} ms (deadline {:.0} ms)",
                ms(self.max_report),
                ms(config.deadline)
            ));
        }
        for (i, s) in self.service.iter().enumerate() {
            if *s > config.service_within {
                p.push(format!(
                    "cut {}: served again {:.0} ms after the link's return (goal {:.0} ms)",
                    i + 1,
                    ms(*s),
                    ms(config.service_within)
                ));
            }
        }
        if self.fastest < 2 * config.delay {
            p.push(format!(
                "a call took {:.1} ms, less than the hop's round trip {:.0} ms",
                ms(self.fastest),
                ms(2 * config.delay)
            ));
        }
        if !self.udp.is_empty() {
            p.push(format!("UDP sockets open (scouting?): {:?}", self.udp));
        }
        if self.stalls == 0 && config.stall_max > Duration::ZERO {
            p.push("the proxy stalled nothing".to_string());
        }
        p
    }

    /// The figures as text.
    pub fn text(&self, config: &Config) -> String {
        let mut service = self.service.clone();
        service.sort();
        format!(
            "{cuts} cuts of {cut:.1} s, a {delay:.0} ms delay each way and stalls of up to {stall:.0} ms (seed {seed}); \
             calls every {period:.0} ms, deadline {deadline:.0} ms\n\
             calls {calls}: answered {answered} (right bit for bit), timeouts {timeouts}, bridge gone {gone}, wrong {wrong}, duplicated {dup}, other errors {failed}, unanswered outside the outages {outside}\n\
             unanswered: reported at most {report:.1} ms after the send (deadline {deadline:.0} ms)\n\
             service after the link's return: p50 {s50:.0} ms, max {smax:.0} ms (goal {goal:.0} ms)\n\
             answered calls: fastest {fast:.1} ms, median {med:.1} ms, slowest {slow:.1} ms\n\
             bridge answered {bridge}; proxy connections {conn}, stalls {stalls}",
            cuts = self.service.len(),
            cut = config.cut.as_secs_f64(),
            delay = ms(config.delay),
            stall = ms(config.stall_max),
            seed = config.seed,
            period = ms(config.period),
            deadline = ms(config.deadline),
            calls = self.calls,
            answered = self.answered,
            timeouts = self.timeouts,
            gone = self.gone,
            wrong = self.wrong,
            dup = self.duplicated,
            failed = self.failed.len(),
            outside = self.unanswered_outside,
            report = ms(self.max_report),
            s50 = ms(quantile(&service, 0.5)),
            smax = ms(service.last().copied().unwrap_or_default()),
            goal = ms(config.service_within),
            fast = ms(self.fastest),
            med = ms(self.median),
            slow = ms(self.slowest),
            bridge = self.bridge_answered.map_or("?".to_string(), |n| n.to_string()),
            conn = self.connections,
            stalls = self.stalls,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_calls_line_reads_back() {
        for outcome in [
            Outcome::Answered { seq: 4, bytes: vec![0, 1, 0xfe, 0xff] },
            Outcome::Timeout,
            Outcome::BridgeGone,
            Outcome::Failed("no answer\nat all".into()),
        ] {
            let c = Call { k: 3, seq: 4, sent_ns: 10, done_ns: 20, outcome };
            let back = Call::parse(&c.line()).unwrap();
            match &c.outcome {
                Outcome::Failed(_) => assert_eq!(back.outcome, Outcome::Failed("no answer at all".into())),
                _ => assert_eq!(back, c),
            }
        }
        assert_eq!(Call::parse("sgp-remote-calls: connected"), None);
        assert_eq!(Call::parse("call 1 seq 2 sent 3 done 4 ok 2 abc"), None);
    }
}
