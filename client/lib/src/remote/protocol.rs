//! What the Zenoh bridge and its remote clients agree on (`docs/remote.md`):
//! the key expressions, the identity of the remote client in each query,
//! the bridge's error replies and its description of the platform.
//!
//! | key expression | query payload | reply |
//! |---|---|---|
//! | `sgp/<service>/inverse` | a request message of kind inverse ([`sgp_ipc::wire_bytes`]) | its response message |
//! | `sgp/<service>/forward` | the same, kind forward | its response message |
//! | `sgp/<service>/fk` | the same, kind fk | its response message |
//! | `sgp/<service>/platform` | none | the description ([`describe`]): JSON |
//!
//! An answer's attachment names the daemon session that answered
//! ([`SESSION_LEN`]). A failure is an error reply (`reply_err`) whose
//! payload is the JSON object `{"error": CODE, "message": TEXT}`
//! ([`BridgeError`]).

use std::collections::BTreeMap;

use sgp_ipc::attributes::{self, Serves, Unidentified};
use sgp_ipc::service::MAX_IN_FLIGHT;
use sgp_ipc::wire::{Kind, WINDOW, WIRE_VERSION};

/// The first chunk of every key expression.
pub const KEY_ROOT: &str = "sgp";
/// The last chunk of the platform description's key.
pub const PLATFORM_CHUNK: &str = "platform";
/// The description's key of the window a query may carry ([`WINDOW`]).
pub const KEY_WINDOW: &str = "sgp.bridge.window";
/// The description's key of the queries a remote client may have in flight.
pub const KEY_MAX_IN_FLIGHT: &str = "sgp.bridge.max_in_flight";
/// Bytes of the remote client's id, the query's attachment (a u128,
/// little-endian): the bridge keeps one connection to the daemon per id,
/// so that each remote client has its own forward-kinematics warm start.
pub const CLIENT_ID_LEN: usize = 16;
/// Bytes of an answer's attachment (a reply with a response message): the
/// iceoryx2 id of the daemon's server port that answered, then that of the
/// bridge's connection (its client port) that asked, each a u128,
/// little-endian ([`session_bytes`]). The daemon keeps a forward-kinematics
/// warm start per connection, so two answers with different attachments
/// came through different warm starts: a daemon restarted behind the
/// bridge, or a new connection of the bridge (after an outage, or an idle
/// one closed to make room).
pub const SESSION_LEN: usize = 32;

/// The attachment of an answer of daemon server port `server` to bridge
/// connection `connection` ([`SESSION_LEN`]).
pub fn session_bytes(server: u128, connection: u128) -> [u8; SESSION_LEN] {
    let mut b = [0u8; SESSION_LEN];
    b[..16].copy_from_slice(&server.to_le_bytes());
    b[16..].copy_from_slice(&connection.to_le_bytes());
    b
}

/// Why a name cannot be a service name on the network.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("`{name}` cannot name a service over Zenoh: use 1 to 200 of A-Z a-z 0-9 _ . - and `/` between non-empty parts")]
pub struct BadServiceName {
    /// The name given.
    pub name: String,
}

/// Checks that `service` can be the middle chunks of a key expression: no
/// wildcard or special characters (`*`, `$`, `?`, `#`), no empty chunk.
/// Every key has exactly one chunk after the service's, so no two
/// services' keys can meet.
pub fn check_service(service: &str) -> Result<(), BadServiceName> {
    let ok = !service.is_empty()
        && service.len() <= 200
        && service
            .split('/')
            .all(|chunk| !chunk.is_empty() && chunk.bytes().all(|c| c.is_ascii_alphanumeric() || b"_.-".contains(&c)));
    ok.then_some(()).ok_or_else(|| BadServiceName { name: service.to_string() })
}

/// The key expression of requests of `kind` to `service`: `sgp/<service>/<kind>`.
pub fn kind_key(service: &str, kind: Kind) -> String {
    format!("{KEY_ROOT}/{service}/{}", kind.name())
}

/// The key expression of `service`'s platform description: `sgp/<service>/platform`.
pub fn platform_key(service: &str) -> String {
    format!("{KEY_ROOT}/{service}/{PLATFORM_CHUNK}")
}

/// The codes of the bridge's error replies.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum BridgeErrorCode {
    /// No daemon behind the bridge (none yet, gone, or not answering); the
    /// bridge reconnects by itself when one is back.
    DaemonUnavailable,
    /// The query is not a request: wrong size, no payload, or a header
    /// whose kind is not the key's.
    Malformed,
    /// The bridge cannot take the query now (its connections to the
    /// daemon are all busy, or this remote client has too many queries queued).
    Busy,
}

impl BridgeErrorCode {
    /// Every code.
    pub const ALL: [BridgeErrorCode; 3] =
        [BridgeErrorCode::DaemonUnavailable, BridgeErrorCode::Malformed, BridgeErrorCode::Busy];

    /// Its name in the reply.
    pub fn name(self) -> &'static str {
        match self {
            BridgeErrorCode::DaemonUnavailable => "daemon_unavailable",
            BridgeErrorCode::Malformed => "malformed",
            BridgeErrorCode::Busy => "busy",
        }
    }

    /// The code of a name.
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|c| c.name() == name)
    }
}

/// One error reply of the bridge.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{}: {message}", code.name())]
pub struct BridgeError {
    /// What went wrong.
    pub code: BridgeErrorCode,
    /// For a person.
    pub message: String,
}

#[derive(serde::Serialize, serde::Deserialize)]
struct ErrorJson {
    error: String,
    message: String,
}

impl BridgeError {
    /// An error of `code` saying `message`.
    pub fn new(code: BridgeErrorCode, message: impl Into<String>) -> Self {
        Self { code, message: message.into() }
    }

    /// The reply payload: `{"error": CODE, "message": TEXT}`.
    pub fn to_json(&self) -> String {
        let j = ErrorJson { error: self.code.name().to_string(), message: self.message.clone() };
        serde_json::to_string(&j).unwrap_or_default()
    }

    /// The error in an error reply's payload, if it is one of the bridge's.
    pub fn parse(payload: &[u8]) -> Option<Self> {
        let j: ErrorJson = serde_json::from_slice(payload).ok()?;
        Some(Self { code: BridgeErrorCode::from_name(&j.error)?, message: j.message })
    }
}

/// The platform description the bridge replies on `sgp/<service>/platform`:
/// a JSON object of the daemon's service attributes (the same keys and
/// values, [`sgp_ipc::attributes`]), plus [`KEY_WINDOW`] and [`KEY_MAX_IN_FLIGHT`].
pub fn describe(serves: &Serves) -> String {
    let mut map: BTreeMap<&str, String> = attributes::pairs(serves).into_iter().collect();
    map.insert(KEY_WINDOW, WINDOW.to_string());
    map.insert(KEY_MAX_IN_FLIGHT, MAX_IN_FLIGHT.to_string());
    serde_json::to_string(&map).unwrap_or_default()
}

/// Why a description cannot be used.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum DescriptionError {
    /// Not a JSON object of strings.
    #[error("the bridge's platform description is not a JSON object of strings: {0}")]
    NotJson(String),
    /// The bridge relays another wire version.
    #[error("the bridge relays wire v{got}, this client speaks v{WIRE_VERSION}")]
    WireVersion {
        /// The bridge's version (as it wrote it).
        got: String,
    },
    /// It says nothing usable about what the daemon serves.
    #[error("{0}")]
    Unidentified(Unidentified),
}

/// What a description says the daemon behind the bridge serves.
pub fn parse_description(payload: &[u8]) -> Result<Serves, DescriptionError> {
    let map: BTreeMap<String, String> =
        serde_json::from_slice(payload).map_err(|e| DescriptionError::NotJson(e.to_string()))?;
    let version = map.get(attributes::KEY_WIRE_VERSION).cloned().unwrap_or_default();
    if version != WIRE_VERSION.to_string() {
        return Err(DescriptionError::WireVersion { got: version });
    }
    attributes::served_by(|k| map.get(k).cloned()).map_err(DescriptionError::Unidentified)
}

#[cfg(test)]
mod tests {
    use super::*;
    use sgp_ipc::attributes::PlatformId;

    #[test]
    fn keys_follow_the_service_name() {
        assert_eq!(kind_key("sgp", Kind::Inverse), "sgp/sgp/inverse");
        assert_eq!(kind_key("lab-2", Kind::Fk), "sgp/lab-2/fk");
        assert_eq!(platform_key("lab-2"), "sgp/lab-2/platform");
        for bad in ["", "/a", "a/", "a//b", "a*", "x$y", "q?", "#", "a b", &"x".repeat(201)] {
            assert!(check_service(bad).is_err(), "{bad}");
        }
        assert!(check_service("sgp.test_1-a").is_ok());
        assert!(check_service("sgp-test/zenoh/123-0").is_ok());
    }

    #[test]
    fn a_description_round_trips() {
        let p = PlatformId::of(&sgp_core::Platform::preset("tsai2000").unwrap());
        let text = describe(&Serves::Physics(p.clone()));
        assert!(text.contains("\"sgp.bridge.window\":\"64\""), "{text}");
        assert_eq!(parse_description(text.as_bytes()).unwrap(), Serves::Physics(p));
        assert_eq!(parse_description(describe(&Serves::Echo).as_bytes()).unwrap(), Serves::Echo);
        let old = text.replace("\"sgp.wire.version\":\"2\"", "\"sgp.wire.version\":\"1\"");
        assert_eq!(parse_description(old.as_bytes()).unwrap_err(), DescriptionError::WireVersion { got: "1".into() });
        assert!(matches!(parse_description(b"[1]"), Err(DescriptionError::NotJson(_))));
    }

    #[test]
    fn error_replies_round_trip_and_others_are_not_ours() {
        for code in BridgeErrorCode::ALL {
            let e = BridgeError::new(code, "why \"quoted\"");
            assert_eq!(BridgeError::parse(e.to_json().as_bytes()), Some(e));
        }
        assert_eq!(BridgeError::parse(b"Timeout"), None, "zenoh's own timeout reply");
        assert_eq!(BridgeError::parse(br#"{"error":"nonsense","message":""}"#), None);
    }
}
