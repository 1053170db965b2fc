//! `sgp top`: a live view of running daemons from their statistics service
//! (`N/stats`, published by sgpd's housekeeping thread).
//!
//! - [`app`]: the state and its key and update handlers (no drawing).
//! - [`ui`]: the drawing (ratatui).
//! - [`source`]: the thread that reads the statistics and sends updates.
//!
//! This file: the arguments, `--once` (one frame as text) and `--json`
//! (one object) for scripts, and the interactive loop with its terminal
//! guard, which restores the terminal on every way out (return, error,
//! panic).

pub mod app;
pub mod source;
pub mod ui;

use std::io::Write;
use std::time::Duration;

use clap::Args;
use crossterm::event::{self, Event, KeyEventKind};
use crossterm::terminal::{self, EnterAlternateScreen, LeaveAlternateScreen};
use crossterm::ExecutableCommand;
use ratatui::backend::{CrosstermBackend, TestBackend};
use ratatui::buffer::Buffer;
use ratatui::Terminal;
use serde_json::{json, Map, Value};
use sgp_ipc::stats_wire::{self, kind_slot_name, limit_slot_name, status_slot_name, Latency, NEVER};

use crate::exit::{Failure, OK};
use app::App;
use source::{DaemonView, Source, Update, Watch};

/// `sgp top`'s arguments.
#[derive(Debug, Clone, Args)]
pub struct TopArgs {
    /// Watch the daemon of this service only (default: every sgpd found in
    /// this iceoryx2 root).
    #[arg(long)]
    pub service: Option<String>,
    /// Print one frame as text and exit.
    #[arg(long, conflicts_with = "json")]
    pub once: bool,
    /// Print one JSON object (every daemon and client, all counters) and exit.
    #[arg(long)]
    pub json: bool,
    /// With --once or --json: wait this long for every daemon's first
    /// sample (and for a daemon at all).
    #[arg(long, default_value_t = 3000, value_name = "MS")]
    pub timeout_ms: u64,
    /// With --once: the frame's width and height (characters).
    #[arg(long, default_value = "160x40", value_name = "WxH", value_parser = parse_size)]
    pub size: (u16, u16),
}

fn parse_size(s: &str) -> Result<(u16, u16), String> {
    let bad = || format!("`{s}` is not WIDTHxHEIGHT (for instance 160x40, each 20..=1000)");
    let (w, h) = s.split_once('x').ok_or_else(bad)?;
    let (w, h) = (w.parse::<u16>().map_err(|_| bad())?, h.parse::<u16>().map_err(|_| bad())?);
    if (20..=1000).contains(&w) && (5..=1000).contains(&h) {
        Ok((w, h))
    } else {
        Err(bad())
    }
}

/// What `sgp top` does.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mode {
    /// The interactive view.
    Interactive,
    /// One text frame.
    Once,
    /// One JSON object.
    Json,
}

/// A validated `sgp top`.
#[derive(Debug, Clone)]
pub struct TopConfig {
    /// What to watch.
    pub watch: Watch,
    /// What to do.
    pub mode: Mode,
    /// First-sample wait of `--once` and `--json`.
    pub timeout: Duration,
    /// `--once`'s frame size.
    pub size: (u16, u16),
}

impl TopConfig {
    /// Validates the arguments.
    pub fn from_args(a: &TopArgs) -> Result<Self, Failure> {
        let watch = match &a.service {
            Some(s) if s.is_empty() => return Err(Failure::input("--service must not be empty")),
            Some(s) => Watch::One(s.clone()),
            None => Watch::All,
        };
        let mode = match (a.once, a.json) {
            (_, true) => Mode::Json,
            (true, _) => Mode::Once,
            _ => Mode::Interactive,
        };
        Ok(Self { watch, mode, timeout: Duration::from_millis(a.timeout_ms), size: a.size })
    }
}

/// Runs `sgp top`.
pub fn run(c: &TopConfig) -> Result<u8, Failure> {
    match c.mode {
        Mode::Interactive => interactive(c),
        Mode::Once | Mode::Json => {
            let mut source = Source::new(c.watch.clone()).map_err(Failure::runtime)?;
            let views = source.first_samples(c.timeout);
            // A daemon whose service is there but sends nothing is shown
            // stopped; no service at all is an error.
            if views.is_empty() {
                let what = match &c.watch {
                    Watch::One(s) => format!(
                        "no statistics from an sgpd on `{s}` within {} ms (is it running?)",
                        c.timeout.as_millis()
                    ),
                    Watch::All => {
                        format!("no sgpd statistics found within {} ms (is a daemon running?)", c.timeout.as_millis())
                    }
                };
                let why = source.last_error.map(|e| format!(": {e}")).unwrap_or_default();
                return Err(Failure::runtime(format!("{what}{why}")));
            }
            let out = match c.mode {
                Mode::Json => json_of(&views).to_string() + "\n",
                _ => frame_text(&App::new(views), c.size),
            };
            std::io::stdout().write_all(out.as_bytes()).map_err(Failure::runtime)?;
            Ok(OK)
        }
    }
}

/// A drawn buffer as text: one line per row, trailing blanks trimmed.
pub fn buffer_text(b: &Buffer) -> String {
    let w = b.area.width as usize;
    let mut out = String::new();
    for row in b.content().chunks(w) {
        let line: String = row.iter().map(|c| c.symbol()).collect();
        out.push_str(line.trim_end());
        out.push('\n');
    }
    while out.ends_with("\n\n") {
        out.pop();
    }
    out
}

/// One frame of the view, as text.
pub fn frame_text(app: &App, (w, h): (u16, u16)) -> String {
    let Ok(mut t) = Terminal::new(TestBackend::new(w, h));
    if t.draw(|f| ui::draw(f, app)).is_err() {
        return String::new();
    }
    buffer_text(t.backend().buffer())
}

fn named(values: &[u64], name: impl Fn(usize) -> Option<&'static str>) -> Value {
    let m: Map<String, Value> =
        values.iter().enumerate().filter_map(|(k, v)| name(k).map(|n| (n.to_string(), json!(v)))).collect();
    Value::Object(m)
}

fn latency_json(l: &Latency) -> Value {
    let s = |ns: u64| ns as f64 / 1e9;
    json!({"count": l.count, "p50_s": s(l.p50), "p90_s": s(l.p90), "p99_s": s(l.p99), "p999_s": s(l.p999), "max_s": s(l.max), "sum_s": s(l.sum)})
}

/// The JSON object of `--json`.
pub fn json_of(views: &[DaemonView]) -> Value {
    let daemons: Vec<Value> = views
        .iter()
        .map(|v| {
            let mut o = json!({"service": v.service, "serves": v.serves, "platform_hash": v.platform_hash, "state": v.liveness().name()});
            if let Some(s) = &v.latest {
                let d = &s.daemon;
                let (rps, sps) = app::daemon_rates(v);
                let clients: Vec<Value> = s
                    .clients
                    .iter()
                    .map(|c| {
                        json!({
                            "id": format!("{:032x}", stats_wire::whole(c.id)),
                            "node_id": format!("{:032x}", stats_wire::whole(c.node_id)),
                            "pid": c.pid,
                            "requests": c.requests,
                            "samples": c.samples,
                            "samples_by_kind": named(&c.samples_by_kind, kind_slot_name),
                            "samples_by_status": named(&c.samples_by_status, status_slot_name),
                            "warnings": c.warnings,
                            "last_request_age_s": (c.last_request_age_ns != NEVER).then(|| c.last_request_age_ns as f64 / 1e9),
                            "service_max_period_s": c.service_max_period_ns as f64 / 1e9,
                            "blocks": c.blocks == 1,
                            "gone": c.gone == 1,
                        })
                    })
                    .collect();
                let extra = json!({
                    "seq": d.seq,
                    "pid": d.pid,
                    "period_s": d.period_ns as f64 / 1e9,
                    "uptime_s": d.uptime_ns as f64 / 1e9,
                    "cpu_time_s": d.cpu_time_ns as f64 / 1e9,
                    "cpu_percent": app::daemon_cpu(v),
                    "requests": d.requests,
                    "samples": d.samples,
                    "requests_per_s": rps,
                    "samples_per_s": sps,
                    "requests_by_kind": named(&d.requests_by_kind, kind_slot_name),
                    "samples_by_kind": named(&d.samples_by_kind, kind_slot_name),
                    "samples_by_status": named(&d.samples_by_status, status_slot_name),
                    "warnings_by_limit": named(&d.warnings_by_limit, limit_slot_name),
                    "service_time_period": latency_json(&d.service_period),
                    "service_time_total": latency_json(&d.service_total),
                    "round_trip_period": latency_json(&d.round_trip_period),
                    "round_trip_total": latency_json(&d.round_trip_total),
                    "histogram_period": {"bounds_ns": stats_wire::BUCKET_BOUNDS_NS.to_vec(), "counts": d.buckets_period.to_vec()},
                    "notifies": d.notifies,
                    "notify_failures": d.notify_failures,
                    "blocking_waits": d.blocking_waits,
                    "unanswered": d.unanswered,
                    "receive_errors": d.receive_errors,
                    "dropped_records": d.dropped_records,
                    "allocations": {"sgp": d.allocations_sgp, "iceoryx2": d.allocations_iceoryx2},
                    "wait_mode": (["spin", "hybrid", "event"].get(d.wait_mode as usize).copied().unwrap_or("unknown")),
                    "spin_us": d.spin_us,
                    "cpu": (d.cpu != stats_wire::NO_CPU).then_some(d.cpu),
                    "max_clients": d.max_clients,
                    "clients": clients,
                });
                if let (Some(o), Value::Object(e)) = (o.as_object_mut(), extra) {
                    o.extend(e);
                }
            }
            o
        })
        .collect();
    json!({ "daemons": daemons })
}

/// Restores the terminal when dropped: on return, on error, and on a
/// panic (the hook restores it before the message is printed).
struct TerminalGuard;

fn restore() {
    let _ = terminal::disable_raw_mode();
    let _ = std::io::stdout().execute(LeaveAlternateScreen);
    let _ = std::io::stdout().execute(crossterm::cursor::Show);
}

impl TerminalGuard {
    fn enter() -> std::io::Result<Self> {
        terminal::enable_raw_mode()?;
        let guard = TerminalGuard;
        std::io::stdout().execute(EnterAlternateScreen)?;
        let hook = std::panic::take_hook();
        std::panic::set_hook(Box::new(move |info| {
            restore();
            hook(info);
        }));
        Ok(guard)
    }
}

impl Drop for TerminalGuard {
    fn drop(&mut self) {
        restore();
    }
}

fn interactive(c: &TopConfig) -> Result<u8, Failure> {
    if !std::io::IsTerminal::is_terminal(&std::io::stdout()) {
        return Err(Failure::input("the interactive view needs a terminal; use --once or --json in scripts"));
    }
    let (tx, rx) = std::sync::mpsc::channel::<Update>();
    source::spawn(c.watch.clone(), tx).map_err(Failure::runtime)?;
    let _guard = TerminalGuard::enter().map_err(Failure::runtime)?;
    let mut terminal = Terminal::new(CrosstermBackend::new(std::io::stdout())).map_err(Failure::runtime)?;
    terminal.clear().map_err(Failure::runtime)?;
    let mut app = App::default();
    while !app.should_quit {
        while let Ok(u) = rx.try_recv() {
            app.on_update(u);
        }
        terminal.draw(|f| ui::draw(f, &app)).map_err(Failure::runtime)?;
        if event::poll(source::POLL).map_err(Failure::runtime)? {
            match event::read().map_err(Failure::runtime)? {
                Event::Key(k) if k.kind == KeyEventKind::Press => app.on_key(k),
                _ => {}
            }
        }
    }
    Ok(OK)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_parse_and_bad_ones_are_named() {
        assert_eq!(parse_size("160x40"), Ok((160, 40)));
        assert!(parse_size("160").unwrap_err().contains("WIDTHxHEIGHT"));
        assert!(parse_size("5x5").is_err());
    }

    #[test]
    fn the_json_has_the_counts_by_name() {
        let v = app::tests::view("sgp/a", &[(1, 10, 7)], 3);
        let j = json_of(&[v]);
        let d = &j["daemons"][0];
        assert_eq!(d["state"], "live");
        assert_eq!(d["requests"], 10);
        assert_eq!(d["clients"][0]["pid"], 7);
        assert_eq!(d["clients"][0]["samples_by_status"]["ok"], 9);
        assert_eq!(d["requests_by_kind"]["unknown"], 0);
        assert!(d["clients"][0]["samples_by_status"].get("reserved").is_none());
    }
}
