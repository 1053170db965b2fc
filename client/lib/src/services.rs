//! Which sgpd services run in this process's iceoryx2 root, and the hint a
//! "no sgpd serves X" message ends with: the services that do run, and the
//! nearest to the name asked for ("did you mean ...?").
//!
//! A daemon serving `N` publishes its statistics on `N/stats`
//! ([`sgp_ipc::stats_wire`]): the listing is those services' `N`, so it
//! names daemons only (not the services of other iceoryx2 programs).

use iceoryx2::prelude::{ipc, CallbackProgression};
use iceoryx2::service::static_config::messaging_pattern::MessagingPattern;
use iceoryx2::service::Service as _;
use sgp_ipc::service;
use sgp_ipc::stats_wire::STATS_SUFFIX;

/// The request services of every sgpd in this process's iceoryx2 root,
/// sorted (empty when none runs, or when the root cannot be read).
pub fn running() -> Vec<String> {
    let mut found = Vec::new();
    let _ = ipc::Service::list(&service::config(), |details| {
        let name = details.static_details.name().to_string();
        if matches!(details.static_details.messaging_pattern(), MessagingPattern::PublishSubscribe(_)) {
            if let Some(n) = name.strip_suffix(STATS_SUFFIX) {
                found.push(n.to_string());
            }
        }
        CallbackProgression::Continue
    });
    found.sort();
    found.dedup();
    found
}

/// The hint after "no sgpd serves `service`": the running sgpd services,
/// and the nearest of them by edit distance when it is near (at most a
/// third of the name's characters differ).
pub fn no_daemon_hint(service: &str) -> String {
    hint(service, &running())
}

/// [`no_daemon_hint`] for the listing `running`.
pub fn hint(service: &str, running: &[String]) -> String {
    if running.is_empty() {
        return "no sgpd service is running".into();
    }
    let listed = running.iter().map(|s| format!("`{s}`")).collect::<Vec<_>>().join(", ");
    let nearest = running
        .iter()
        .map(|s| (edit_distance(service, s), s))
        .filter(|(d, _)| *d <= service.chars().count().div_ceil(3))
        .min_by_key(|(d, _)| *d);
    match nearest {
        Some((_, s)) => format!("did you mean `{s}`? (sgpd services running: {listed})"),
        None => format!("sgpd services running: {listed}"),
    }
}

/// The Levenshtein distance of `a` and `b` (in characters).
pub fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut row: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut diagonal = row[0];
        row[0] = i + 1;
        for (j, &cb) in b.iter().enumerate() {
            let next = (diagonal + usize::from(ca != cb)).min(row[j] + 1).min(row[j + 1] + 1);
            diagonal = row[j + 1];
            row[j + 1] = next;
        }
    }
    row[b.len()]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn edit_distances() {
        assert_eq!(edit_distance("", ""), 0);
        assert_eq!(edit_distance("sgp/solver", "sgp/solver"), 0);
        assert_eq!(edit_distance("sgp/solvr", "sgp/solver"), 1);
        assert_eq!(edit_distance("kitten", "sitting"), 3);
        assert_eq!(edit_distance("", "abc"), 3);
        assert_eq!(edit_distance("abc", ""), 3);
    }

    #[test]
    fn the_hint_lists_the_services_and_the_nearest() {
        let running = vec!["sgp/desk".to_string(), "sgp/solver".to_string()];
        assert_eq!(
            hint("sgp/solvr", &running),
            "did you mean `sgp/solver`? (sgpd services running: `sgp/desk`, `sgp/solver`)"
        );
        assert_eq!(hint("other/thing", &running), "sgpd services running: `sgp/desk`, `sgp/solver`");
        assert_eq!(hint("sgp/solvr", &[]), "no sgpd service is running");
    }
}
