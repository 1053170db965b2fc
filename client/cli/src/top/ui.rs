//! `sgp top`'s drawing: the daemons' lines, the client table, the picked
//! client's statuses, and the last period's service-time histogram. Only
//! draws; the state is [`App`]'s.

use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::style::{Modifier, Style};
use ratatui::text::Line;
use ratatui::widgets::{Bar, BarChart, BarGroup, Block, Paragraph, Row, Table, TableState};
use ratatui::Frame;
use sgp_ipc::stats_wire::{self, status_slot_name, BUCKET_BOUNDS_NS, NEVER, NO_CPU};

use super::app::{daemon_cpu, daemon_rates, App, ClientRow, SortKey};
use super::source::DaemonView;

/// A time in nanoseconds for a person: ns, us, ms or s.
pub fn duration(ns: u64) -> String {
    match ns {
        NEVER => "-".into(),
        n if n < 1_000 => format!("{n} ns"),
        n if n < 1_000_000 => format!("{:.2} us", n as f64 / 1e3),
        n if n < 1_000_000_000 => format!("{:.2} ms", n as f64 / 1e6),
        n => format!("{:.1} s", n as f64 / 1e9),
    }
}

/// An uptime: 3d04h, 2h05m, 4m07s, 12s.
pub fn uptime(ns: u64) -> String {
    let s = ns / 1_000_000_000;
    match s {
        s if s >= 86_400 => format!("{}d{:02}h", s / 86_400, s % 86_400 / 3600),
        s if s >= 3600 => format!("{}h{:02}m", s / 3600, s % 3600 / 60),
        s if s >= 60 => format!("{}m{:02}s", s / 60, s % 60),
        s => format!("{s}s"),
    }
}

/// The daemon's two lines: what it is, then what it does.
pub fn daemon_lines(v: &DaemonView) -> [String; 2] {
    let state = v.liveness().name();
    let Some(s) = &v.latest else {
        return [format!("{}  {}  {state}: no statistics sample yet", v.service, v.serves), String::new()];
    };
    let d = &s.daemon;
    let (rps, sps) = daemon_rates(v);
    let wait = match d.wait_mode {
        0 => "spin".to_string(),
        1 => format!("hybrid {} us", d.spin_us),
        _ => "event".to_string(),
    };
    let cpu = if d.cpu == NO_CPU { String::new() } else { format!(" on cpu {}", d.cpu) };
    let p = &d.service_period;
    let rt = &d.round_trip_period;
    let round_trip = if rt.count == 0 {
        String::new()
    } else {
        format!("  round trip p50 {} p99 {} max {}", duration(rt.p50), duration(rt.p99), duration(rt.max))
    };
    [
        format!(
            "{}  {}  {state}  pid {}  wait {wait}{cpu}  cpu {:.1}%  up {}  clients {}/{}  allocs sgp {} iceoryx2 {}",
            v.service,
            v.serves,
            d.pid,
            daemon_cpu(v),
            uptime(d.uptime_ns),
            d.clients,
            d.max_clients,
            d.allocations_sgp,
            d.allocations_iceoryx2,
        ),
        format!(
            "  {rps:.0} req/s  {sps:.0} samples/s  service p50 {} p99 {} max {}{round_trip}  requests {}  samples {}  failed {}  warnings {}  wake-ups {}  blocking waits {}",
            duration(p.p50),
            duration(p.p99),
            duration(p.max),
            d.requests,
            d.samples,
            d.samples - d.samples_by_status[0].min(d.samples),
            d.warnings_by_limit.iter().sum::<u64>(),
            d.notifies,
            d.blocking_waits,
        ),
    ]
}

const HEADER: [&str; 11] =
    ["daemon", "client", "pid", "req/s", "requests", "samples", "failed", "warnings", "last", "waits", "state"];

fn client_cells(r: &ClientRow) -> [String; 11] {
    let c = &r.stats;
    [
        r.service.clone(),
        format!("{:08x}", stats_wire::whole(c.id) as u32),
        if c.pid == 0 { "-".into() } else { c.pid.to_string() },
        format!("{:.0}", r.requests_per_s),
        c.requests.to_string(),
        c.samples.to_string(),
        r.failed().to_string(),
        c.warnings.to_string(),
        duration(c.last_request_age_ns),
        if c.requests == 0 {
            "-".into()
        } else if c.blocks == 1 {
            "blocks".into()
        } else {
            "spins".into()
        },
        if c.gone == 1 { "gone".into() } else { "live".into() },
    ]
}

/// The picked client's statuses, one line.
pub fn picked_line(app: &App) -> String {
    let Some(r) = app.rows.get(app.selected) else { return "no client".into() };
    let c = &r.stats;
    let statuses: Vec<String> = c
        .samples_by_status
        .iter()
        .enumerate()
        .filter(|(_, n)| **n > 0)
        .map(|(k, n)| format!("{} {n}", status_slot_name(k).unwrap_or("unknown")))
        .collect();
    let kinds: Vec<String> = c
        .samples_by_kind
        .iter()
        .enumerate()
        .filter(|(_, n)| **n > 0)
        .map(|(k, n)| format!("{} {n}", stats_wire::kind_slot_name(k).unwrap_or("?")))
        .collect();
    format!(
        "client {:032x} (node {:032x}): samples by kind [{}], by status [{}], max service time this period {}",
        stats_wire::whole(c.id),
        stats_wire::whole(c.node_id),
        kinds.join(", "),
        statuses.join(", "),
        duration(c.service_max_period_ns)
    )
}

/// The label of histogram bucket `k` (its upper bound).
pub fn bucket_label(k: usize) -> String {
    match BUCKET_BOUNDS_NS.get(k) {
        Some(&b) if b < 1_000 => format!("{b}n"),
        Some(&b) if b < 1_000_000 => format!("{}u", b as f64 / 1e3),
        Some(&b) => format!("{}m", b as f64 / 1e6),
        None => "more".into(),
    }
}

/// Draws the whole view.
pub fn draw(frame: &mut Frame, app: &App) {
    let daemons = 2 * app.daemons.len().max(1) as u16;
    let hist = if app.show_histogram { 12 } else { 0 };
    let [title, daemon_area, table_area, picked_area, hist_area] = Layout::vertical([
        Constraint::Length(1),
        Constraint::Length(daemons),
        Constraint::Min(3),
        Constraint::Length(1),
        Constraint::Length(hist),
    ])
    .areas(frame.area());
    let keys: Vec<String> = SortKey::KEYS
        .iter()
        .map(|(k, s)| if *s == app.sort { format!("[{k}]{}", s.name()) } else { format!("{k} {}", s.name()) })
        .collect();
    frame.render_widget(
        Paragraph::new(format!("sgp top  sort: {}  up/down pick  h histogram  q quit", keys.join(" "))),
        title,
    );
    let lines: Vec<Line> = match (&app.error, app.daemons.is_empty()) {
        (Some(e), _) => vec![Line::from(format!("error: {e}"))],
        (None, true) => {
            vec![Line::from("no sgpd statistics service found (is a daemon running in this iceoryx2 root?)")]
        }
        (None, false) => app.daemons.iter().flat_map(daemon_lines).map(Line::from).collect(),
    };
    frame.render_widget(Paragraph::new(lines), daemon_area);
    draw_table(frame, app, table_area);
    frame.render_widget(Paragraph::new(picked_line(app)), picked_area);
    if app.show_histogram {
        draw_histogram(frame, app, hist_area);
    }
}

fn draw_table(frame: &mut Frame, app: &App, area: Rect) {
    let rows = app.rows.iter().map(|r| Row::new(client_cells(r)));
    let service = app.rows.iter().map(|r| r.service.len()).max().unwrap_or(6).max(6) as u16;
    let widths = [
        Constraint::Length(service),
        Constraint::Length(8),
        Constraint::Length(8),
        Constraint::Length(8),
        Constraint::Length(10),
        Constraint::Length(10),
        Constraint::Length(8),
        Constraint::Length(8),
        Constraint::Length(10),
        Constraint::Length(6),
        Constraint::Length(5),
        Constraint::Min(0),
    ];
    let table = Table::new(rows, widths)
        .header(Row::new(HEADER).style(Style::default().add_modifier(Modifier::BOLD)))
        .row_highlight_style(Style::default().add_modifier(Modifier::REVERSED))
        .highlight_symbol(">");
    let mut state = TableState::default().with_selected((!app.rows.is_empty()).then_some(app.selected));
    frame.render_stateful_widget(table, area, &mut state);
}

fn draw_histogram(frame: &mut Frame, app: &App, area: Rect) {
    let Some(v) = app.histogram_daemon() else { return };
    let Some(s) = &v.latest else { return };
    let counts = &s.daemon.buckets_period;
    // From the first to the last bucket with a count (at least 4 wide).
    let first = counts.iter().position(|&n| n > 0).unwrap_or(0);
    let last = counts.iter().rposition(|&n| n > 0).unwrap_or(3).max(first + 3).min(counts.len() - 1);
    let bars: Vec<Bar> = (first..=last)
        .map(|k| Bar::default().value(counts[k]).label(Line::from(bucket_label(k))).text_value(counts[k].to_string()))
        .collect();
    let chart = BarChart::default()
        .block(Block::bordered().title(format!("{}: service time, last period (bucket upper bounds)", v.service)))
        .data(BarGroup::default().bars(&bars))
        .bar_width(5)
        .bar_gap(1);
    frame.render_widget(chart, area);
}

#[cfg(test)]
mod tests {
    use super::*;
    use ratatui::backend::TestBackend;
    use ratatui::Terminal;

    fn text(app: &App, w: u16, h: u16) -> String {
        let mut t = Terminal::new(TestBackend::new(w, h)).unwrap();
        t.draw(|f| draw(f, app)).unwrap();
        super::super::buffer_text(t.backend().buffer())
    }

    #[test]
    fn the_view_draws_daemon_clients_and_histogram() {
        let mut app =
            App::new(vec![super::super::app::tests::view("sgp/a", &[(0xabc, 100, 30), (0xdef, 400, 10)], 65)]);
        let t = text(&app, 200, 20);
        assert!(t.contains("sgp/a  tsai2000 (2a4bcacadc49)  live  pid 1"), "{t}");
        assert!(t.contains("up 1m05s"), "{t}");
        assert!(t.contains("[l]load"), "{t}");
        let first_row = t.lines().find(|l| l.contains("00000def")).unwrap();
        assert!(first_row.starts_with('>'), "the picked row is marked: {t}");
        assert!(t.find("00000def").unwrap() < t.find("00000abc").unwrap(), "sorted by load: {t}");
        app.on_key(crossterm::event::KeyEvent::new(
            crossterm::event::KeyCode::Char('h'),
            crossterm::event::KeyModifiers::NONE,
        ));
        app.daemons[0].latest.as_mut().unwrap().daemon.buckets_period[3] = 7;
        let t = text(&app, 200, 30);
        assert!(t.contains("service time, last period"), "{t}");
        assert!(t.contains("1u"), "{t}");
    }

    #[test]
    fn durations_read_well() {
        assert_eq!(duration(999), "999 ns");
        assert_eq!(duration(1_500), "1.50 us");
        assert_eq!(duration(2_500_000), "2.50 ms");
        assert_eq!(duration(NEVER), "-");
        assert_eq!(uptime(3_725_000_000_000), "1h02m");
        assert_eq!(bucket_label(0), "250n");
        assert_eq!(bucket_label(3), "1u");
        assert_eq!(bucket_label(BUCKET_BOUNDS_NS.len()), "more");
    }
}
