//! The Zenoh configurations of the bridge and of its remote clients: named
//! endpoints, never discovery. Whatever else a configuration says (a file
//! given with `--zenoh-config`, for TLS or access control), multicast
//! scouting and gossip are turned off here: Zenoh's default would send UDP
//! multicast to 224.0.0.224:7446 and gossip to every peer it meets
//! (`docs/remote.md`, "Configuration").

use std::path::{Path, PathBuf};
use std::str::FromStr;
use std::time::Duration;

use zenoh::config::{Config, EndPoint};

/// The bridge's default listening endpoint: loopback only.
pub const DEFAULT_LISTEN: &str = "tcp/127.0.0.1:7447";

/// Where a session listens and what it connects to.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Endpoints {
    /// Endpoints to listen on (the bridge; a remote client listens on none).
    pub listen: Vec<String>,
    /// Endpoints to connect to.
    pub connect: Vec<String>,
    /// A Zenoh configuration file (JSON5) to start from, for what these
    /// options do not set (TLS, access control, ...).
    pub file: Option<PathBuf>,
}

/// Why a configuration cannot be made.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ConfigError {
    /// The configuration file cannot be read or is not a Zenoh configuration.
    #[error("zenoh configuration {path}: {reason}")]
    File {
        /// The file.
        path: PathBuf,
        /// Zenoh's reason.
        reason: String,
    },
    /// An endpoint is not one (for instance `tcp/127.0.0.1:7447`).
    #[error("`{endpoint}` is not a Zenoh endpoint (for instance {DEFAULT_LISTEN}): {reason}")]
    Endpoint {
        /// The endpoint given.
        endpoint: String,
        /// Zenoh's reason.
        reason: String,
    },
    /// A remote client was given nothing to connect to.
    #[error("no endpoint to connect to (for instance --zenoh {DEFAULT_LISTEN})")]
    NoEndpoint,
    /// Zenoh refused a setting.
    #[error("zenoh refused `{key}` = {value}: {reason}")]
    Key {
        /// The configuration key.
        key: String,
        /// The value.
        value: String,
        /// Zenoh's reason.
        reason: String,
    },
}

/// Zenoh's reason without the Rust source location its errors end with
/// (` at /root/.cargo/.../endpoint.rs:615.`): a user has no use for it.
pub(crate) fn zenoh_reason(e: impl std::fmt::Display) -> String {
    let text = e.to_string();
    let trimmed = text.trim_end().trim_end_matches('.');
    if let Some(at) = trimmed.rfind(" at ") {
        let location = &trimmed[at + 4..];
        let line = location.rsplit_once(".rs:").map(|(_, n)| n);
        if !location.contains(' ') && line.is_some_and(|n| !n.is_empty() && n.bytes().all(|b| b.is_ascii_digit())) {
            return trimmed[..at].trim_end().trim_end_matches(':').to_string();
        }
    }
    text
}

fn set(config: &mut Config, key: &str, value: String) -> Result<(), ConfigError> {
    config.insert_json5(key, &value).map_err(|e| ConfigError::Key {
        key: key.to_string(),
        value,
        reason: zenoh_reason(e),
    })
}

/// `e` itself if it is a Zenoh endpoint ([`ConfigError::Endpoint`] if
/// not): the value parser of every `ENDPOINT` option, so that a bad one is
/// a usage error, named with its option, before anything starts.
pub fn endpoint(e: &str) -> Result<String, ConfigError> {
    EndPoint::from_str(e)
        .map(|_| e.to_string())
        .map_err(|r| ConfigError::Endpoint { endpoint: e.to_string(), reason: zenoh_reason(r) })
}

fn endpoint_list(endpoints: &[String]) -> Result<String, ConfigError> {
    for e in endpoints {
        endpoint(e)?;
    }
    Ok(serde_json::to_string(endpoints).unwrap_or_default())
}

fn base(file: Option<&Path>) -> Result<Config, ConfigError> {
    match file {
        None => Ok(Config::default()),
        Some(path) => {
            Config::from_file(path).map_err(|e| ConfigError::File { path: path.to_path_buf(), reason: zenoh_reason(e) })
        }
    }
}

/// No discovery: multicast scouting and gossip off.
fn no_scouting(config: &mut Config) -> Result<(), ConfigError> {
    set(config, "scouting/multicast/enabled", "false".into())?;
    set(config, "scouting/gossip/enabled", "false".into())
}

/// Keep-alives per lease on an idle link: with Zenoh's lease of 10 s, one
/// every 250 ms (Zenoh's default is 4: one every 2.5 s). Zenoh sends them
/// only when nothing else went out, so a busy link pays nothing. Why: a
/// link outage shorter than the lease (the link down for 2 s) leaves the
/// session up, and TCP resends what it holds only on its own timer (every
/// 500 ms at best while the link is down, backing off when the path only
/// drops); a fresh write after the link's return goes out at once and
/// brings the connection back, so how soon after the return a remote
/// client is served again is bounded by this interval, not by TCP's timer.
/// Measured with 20 cuts of 2 s (docs/remote.md, "Across hosts").
const KEEP_ALIVES_PER_LEASE: &str = "40";
/// Zenoh's own default, which a configuration file may have left as it is.
const ZENOH_KEEP_ALIVES_PER_LEASE: &str = "4";

/// [`KEEP_ALIVES_PER_LEASE`], unless a configuration file set another number.
fn keep_alive(config: &mut Config) -> Result<(), ConfigError> {
    match config.get_json("transport/link/tx/keep_alive") {
        Ok(n) if n != ZENOH_KEEP_ALIVES_PER_LEASE => Ok(()),
        _ => set(config, "transport/link/tx/keep_alive", KEEP_ALIVES_PER_LEASE.into()),
    }
}

/// The bridge's configuration: a peer listening on `endpoints.listen`
/// ([`DEFAULT_LISTEN`] when neither these nor the file name any) and
/// connecting to `endpoints.connect` (for instance a Zenoh router).
pub fn bridge(endpoints: &Endpoints) -> Result<Config, ConfigError> {
    let mut config = base(endpoints.file.as_deref())?;
    set(&mut config, "mode", "\"peer\"".into())?;
    let file_listens = endpoints.file.is_some() && config.get_json("listen/endpoints").is_ok_and(|v| v != "[]");
    match (endpoints.listen.is_empty(), file_listens) {
        (false, _) => set(&mut config, "listen/endpoints", endpoint_list(&endpoints.listen)?)?,
        (true, true) => {}
        (true, false) => set(&mut config, "listen/endpoints", endpoint_list(&[DEFAULT_LISTEN.to_string()])?)?,
    }
    if !endpoints.connect.is_empty() {
        set(&mut config, "connect/endpoints", endpoint_list(&endpoints.connect)?)?;
    }
    keep_alive(&mut config)?;
    no_scouting(&mut config)?;
    Ok(config)
}

/// A remote client's configuration: a Zenoh client that listens on
/// nothing, connects to `endpoints.connect` (or the file's), and waits up
/// to `connect_timeout` for the first connection (retrying every 50 ms,
/// then less often, up to 1 s apart, after a connection is lost).
pub fn client(endpoints: &Endpoints, connect_timeout: Duration) -> Result<Config, ConfigError> {
    let mut config = base(endpoints.file.as_deref())?;
    set(&mut config, "mode", "\"client\"".into())?;
    set(&mut config, "listen/endpoints", "[]".into())?;
    if !endpoints.connect.is_empty() {
        set(&mut config, "connect/endpoints", endpoint_list(&endpoints.connect)?)?;
    }
    if config.get_json("connect/endpoints").map_or(true, |v| v == "[]" || v == "{}") {
        return Err(ConfigError::NoEndpoint);
    }
    set(&mut config, "connect/timeout_ms", connect_timeout.as_millis().max(1).to_string())?;
    set(&mut config, "connect/exit_on_failure", "true".into())?;
    set(
        &mut config,
        "connect/retry",
        r#"{"period_init_ms": 50, "period_max_ms": 1000, "period_increase_factor": 2}"#.into(),
    )?;
    keep_alive(&mut config)?;
    no_scouting(&mut config)?;
    Ok(config)
}

/// The endpoints of `endpoints` as a person reads them (for messages).
pub fn describe(endpoints: &[String]) -> String {
    match endpoints {
        [] => "the configuration file's endpoints".to_string(),
        e => e.join(", "),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn zenoh_reasons_lose_their_source_location_and_nothing_else() {
        // A bad endpoint's reason as Zenoh words it.
        let bad = EndPoint::from_str("tcp/").unwrap_err();
        let reason = zenoh_reason(&bad);
        assert!(bad.to_string().contains(".rs:"), "{bad}");
        assert!(!reason.contains(".rs:") && !reason.contains(" at /"), "{reason}");
        assert!(reason.starts_with("Endpoints must be of the form"), "{reason}");
        assert_eq!(zenoh_reason("refused at /a/b/c.rs:12."), "refused");
        assert_eq!(zenoh_reason("Timeout at /x/orchestrator.rs:388"), "Timeout");
        // What is not a source location stays.
        assert_eq!(zenoh_reason("no route at all"), "no route at all");
        assert_eq!(zenoh_reason("bad value at key.rs:x"), "bad value at key.rs:x");
        let err = ConfigError::Endpoint { endpoint: "tcp/".into(), reason };
        assert!(!err.to_string().contains(".rs:"), "{err}");
    }

    #[test]
    fn every_configuration_has_scouting_off_and_named_endpoints() {
        let e = Endpoints { listen: vec!["tcp/127.0.0.1:17447".into()], ..Default::default() };
        let b = bridge(&e).unwrap();
        assert_eq!(b.get_json("scouting/multicast/enabled").unwrap(), "false");
        assert_eq!(b.get_json("scouting/gossip/enabled").unwrap(), "false");
        assert_eq!(b.get_json("listen/endpoints").unwrap(), r#"["tcp/127.0.0.1:17447"]"#);
        let d = bridge(&Endpoints::default()).unwrap();
        assert_eq!(d.get_json("listen/endpoints").unwrap(), format!(r#"["{DEFAULT_LISTEN}"]"#));
        let c = client(
            &Endpoints { connect: vec![DEFAULT_LISTEN.into()], ..Default::default() },
            Duration::from_millis(700),
        )
        .unwrap();
        assert_eq!(c.get_json("scouting/multicast/enabled").unwrap(), "false");
        assert_eq!(c.get_json("scouting/gossip/enabled").unwrap(), "false");
        assert_eq!(c.get_json("listen/endpoints").unwrap(), "[]");
        assert_eq!(c.get_json("connect/timeout_ms").unwrap(), "700");
        for config in [&b, &d, &c] {
            assert_eq!(config.get_json("transport/link/tx/keep_alive").unwrap(), KEEP_ALIVES_PER_LEASE);
            assert_eq!(config.get_json("transport/link/tx/lease").unwrap(), "10000", "Zenoh's lease");
        }
    }

    #[test]
    fn the_shipped_example_files_load_and_scouting_stays_off() {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/zenoh");
        for (file, listen) in [("bridge-network.json5", "tcp/0.0.0.0:7447"), ("bridge-tls.json5", "tls/0.0.0.0:7447")] {
            let e = Endpoints { file: Some(dir.join(file)), ..Default::default() };
            let c = bridge(&e).unwrap_or_else(|err| panic!("{file}: {err}"));
            assert_eq!(c.get_json("listen/endpoints").unwrap(), format!(r#"["{listen}"]"#), "{file}");
            assert_eq!(c.get_json("scouting/multicast/enabled").unwrap(), "false", "{file}");
            assert_eq!(c.get_json("scouting/gossip/enabled").unwrap(), "false", "{file}");
        }
        let e = Endpoints {
            connect: vec!["tls/192.0.2.10:7447".into()],
            file: Some(dir.join("client-tls.json5")),
            ..Default::default()
        };
        let c = client(&e, Duration::from_secs(1)).unwrap();
        assert_eq!(c.get_json("transport/link/tls/enable_mtls").unwrap(), "true");
        // A file that turns scouting on is overruled.
        let on = std::env::temp_dir().join(format!("sgp-scouting-on-{}.json5", std::process::id()));
        std::fs::write(&on, "{ scouting: { multicast: { enabled: true }, gossip: { enabled: true } } }").unwrap();
        let c = bridge(&Endpoints { file: Some(on.clone()), ..Default::default() }).unwrap();
        let _ = std::fs::remove_file(&on);
        assert_eq!(c.get_json("scouting/multicast/enabled").unwrap(), "false");
        assert_eq!(c.get_json("scouting/gossip/enabled").unwrap(), "false");
    }

    #[test]
    fn bad_endpoints_and_files_are_named() {
        let e = Endpoints { listen: vec!["nonsense".into()], ..Default::default() };
        assert!(matches!(bridge(&e), Err(ConfigError::Endpoint { endpoint, .. }) if endpoint == "nonsense"));
        assert_eq!(client(&Endpoints::default(), Duration::from_secs(1)).unwrap_err(), ConfigError::NoEndpoint);
        let f = Endpoints { file: Some("/nonexistent/zenoh.json5".into()), ..Default::default() };
        assert!(matches!(bridge(&f), Err(ConfigError::File { .. })));
    }
}
