//! What a daemon's request-response service says about itself: iceoryx2
//! service attributes, written once by the daemon when it creates the
//! service and readable by every process that opens it, before it sends
//! anything (`docs/wire.md`, "Service attributes").
//!
//! | key | value |
//! |---|---|
//! | [`KEY_WIRE_VERSION`] `sgp.wire.version` | [`WIRE_VERSION`] in decimal (`2`) |
//! | [`KEY_SERVES`] `sgp.serves` | [`SERVES_PHYSICS`] (`physics`) or [`SERVES_ECHO`] (`echo`, `sgpd --echo`) |
//! | [`KEY_PLATFORM_SCHEME`] `sgp.platform.scheme` | [`HASH_SCHEME`] (`sgp-platform-sha256-v1`); physics only |
//! | [`KEY_PLATFORM_HASH`] `sgp.platform.sha256` | the platform's content hash, 64 lowercase hex digits; physics only |
//! | [`KEY_PLATFORM_NAME`] `sgp.platform.name` | the platform's name (see [`attribute_name`]); physics only, absent when the name is empty |
//!
//! `sgpd --echo` answers zeros and serves no platform: it says `echo` and
//! carries no platform keys, so that a client that requires a platform is
//! refused by it rather than handed zeros.
//!
//! The attributes of a service never change while it exists, and a service
//! outlives its daemon while clients hold it. So the daemon requires its own
//! attributes when it reopens a service ([`verifier`]): a daemon serving
//! another platform (or another build) cannot take over a service whose
//! clients were told something else; it is refused at start-up
//! ([`crate::service::ServiceError::OtherIdentity`]). The attributes of a
//! service therefore always describe the daemon that serves it.
//!
//! A client reads them with [`served`] and compares the hash itself, rather
//! than passing an `AttributeVerifier` to `open_with_attributes`: iceoryx2
//! 0.10 reports a failed verification as a bare `IncompatibleAttributes`,
//! without the key or the service's value, and a client that requires a
//! platform must say which platform the daemon serves instead.

use std::fmt;

use iceoryx2::prelude::{AttributeSet, AttributeVerifier};
use iceoryx2::service::attribute::{AttributeKey, AttributeValue};
use sgp_core::identity::{PlatformHash, HASH_SCHEME};
use sgp_core::Platform;

use crate::wire::WIRE_VERSION;

/// The wire version the daemon speaks (decimal).
pub const KEY_WIRE_VERSION: &str = "sgp.wire.version";
/// What the daemon answers with: [`SERVES_PHYSICS`] or [`SERVES_ECHO`].
pub const KEY_SERVES: &str = "sgp.serves";
/// The scheme of [`KEY_PLATFORM_HASH`] ([`HASH_SCHEME`]).
pub const KEY_PLATFORM_SCHEME: &str = "sgp.platform.scheme";
/// The served platform's content hash (64 lowercase hex digits).
pub const KEY_PLATFORM_HASH: &str = "sgp.platform.sha256";
/// The served platform's name (informative: not hashed, not compared).
pub const KEY_PLATFORM_NAME: &str = "sgp.platform.name";
/// [`KEY_SERVES`] of a daemon solving a platform's physics.
pub const SERVES_PHYSICS: &str = "physics";
/// [`KEY_SERVES`] of `sgpd --echo` (zeros, no platform).
pub const SERVES_ECHO: &str = "echo";
/// Hex digits of a hash shown in messages ([`PlatformId::short_hash`]).
pub const SHORT_HASH_DIGITS: usize = 12;
/// The longest attribute value iceoryx2 0.10 stores (bytes).
pub const MAX_VALUE_LEN: usize = 256;

/// A platform as a client names it: its content hash (what is compared)
/// and its name (for messages only).
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct PlatformId {
    /// The platform's name (empty when unknown).
    pub name: String,
    /// Its content hash under [`HASH_SCHEME`].
    pub hash: PlatformHash,
}

impl PlatformId {
    /// The identity of `model`: its name and content hash.
    pub fn of(model: &Platform) -> Self {
        Self { name: model.name().to_string(), hash: model.content_hash() }
    }

    /// A platform known by its hash alone.
    pub fn from_hash(hash: PlatformHash) -> Self {
        Self { name: String::new(), hash }
    }

    /// The first [`SHORT_HASH_DIGITS`] hex digits of the hash.
    pub fn short_hash(&self) -> String {
        let mut s = self.hash.to_string();
        s.truncate(SHORT_HASH_DIGITS);
        s
    }
}

impl From<PlatformHash> for PlatformId {
    fn from(hash: PlatformHash) -> Self {
        Self::from_hash(hash)
    }
}

impl fmt::Display for PlatformId {
    /// `desk6 (fd5b9b67bd4c)`, or `platform fd5b9b67bd4c` without a name.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.name.is_empty() {
            true => write!(f, "platform {}", self.short_hash()),
            false => write!(f, "{} ({})", self.name, self.short_hash()),
        }
    }
}

/// What a daemon answers with, as its service says.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Serves {
    /// The physics of this platform.
    Physics(PlatformId),
    /// `sgpd --echo`: zeros, no platform.
    Echo,
}

impl Serves {
    /// The platform, if it serves one.
    pub fn platform(&self) -> Option<&PlatformId> {
        match self {
            Serves::Physics(p) => Some(p),
            Serves::Echo => None,
        }
    }
}

impl fmt::Display for Serves {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Serves::Physics(p) => write!(f, "{p}"),
            Serves::Echo => f.write_str("echo (sgpd --echo: zeros, no platform)"),
        }
    }
}

/// Why a client that requires a platform refuses a daemon ([`refusal`]).
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Refusal {
    /// The daemon serves this other platform.
    Mismatch(PlatformId),
    /// The daemon names no platform the client can check: why (`sgpd
    /// --echo`, or attributes this build cannot read).
    Unknown(String),
}

/// Whether a client that requires platform `required` refuses a daemon
/// that serves `served` (as its attributes say, or as a bridge relays
/// them): None when it serves that platform (compared by content hash).
/// The one check of the local and the remote clients.
pub fn refusal(served: Result<&Serves, &Unidentified>, required: &PlatformId) -> Option<Refusal> {
    match served {
        Ok(Serves::Physics(p)) if p.hash == required.hash => None,
        Ok(Serves::Physics(p)) => Some(Refusal::Mismatch(p.clone())),
        Ok(Serves::Echo) => Some(Refusal::Unknown("it is `sgpd --echo`, which answers zeros".to_string())),
        Err(why) => Some(Refusal::Unknown(why.to_string())),
    }
}

/// Why a service's attributes say nothing usable about what it serves: a
/// daemon of another build (without them, or with another hash scheme).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{0}")]
pub struct Unidentified(pub String);

/// The platform's name as the [`KEY_PLATFORM_NAME`] value: every character
/// outside printable ASCII (iceoryx2 stores ASCII only) becomes `?`, cut to
/// [`MAX_VALUE_LEN`] bytes; None for an empty name (iceoryx2 stores no empty
/// values).
pub fn attribute_name(name: &str) -> Option<String> {
    let s: String = name.chars().map(|c| if (' '..='~').contains(&c) { c } else { '?' }).take(MAX_VALUE_LEN).collect();
    (!s.is_empty()).then_some(s)
}

/// The attributes of a service that `serves`, as (key, value) pairs in the
/// order of the table above.
pub fn pairs(serves: &Serves) -> Vec<(&'static str, String)> {
    let mut out = vec![(KEY_WIRE_VERSION, WIRE_VERSION.to_string())];
    match serves {
        Serves::Echo => out.push((KEY_SERVES, SERVES_ECHO.to_string())),
        Serves::Physics(p) => {
            out.push((KEY_SERVES, SERVES_PHYSICS.to_string()));
            out.push((KEY_PLATFORM_SCHEME, HASH_SCHEME.to_string()));
            out.push((KEY_PLATFORM_HASH, p.hash.to_string()));
            if let Some(name) = attribute_name(&p.name) {
                out.push((KEY_PLATFORM_NAME, name));
            }
        }
    }
    out
}

/// The daemon's attributes as an iceoryx2 verifier: `open_or_create_with_attributes`
/// defines them on a service it creates and requires them of one it reopens.
pub fn verifier(serves: &Serves) -> AttributeVerifier {
    pairs(serves).iter().fold(AttributeVerifier::new(), |v, (key, value)| {
        // Keys are short ASCII constants, values ASCII of at most
        // MAX_VALUE_LEN bytes, and there are at most 5 of iceoryx2's 8.
        let key = AttributeKey::try_from(*key).expect("an attribute key iceoryx2 accepts");
        let value = AttributeValue::try_from(value.as_str()).expect("an attribute value iceoryx2 accepts");
        v.require(&key, &value).expect("at most 5 attributes")
    })
}

/// The first value of `key` in `attributes`, if any (and if UTF-8).
pub fn value_of(attributes: &AttributeSet, key: &str) -> Option<String> {
    attributes
        .iter()
        .find(|a| std::str::from_utf8(a.key()).is_ok_and(|k| k == key))
        .and_then(|a| std::str::from_utf8(a.value()).ok().map(str::to_string))
}

/// What a service with `attributes` serves.
pub fn served(attributes: &AttributeSet) -> Result<Serves, Unidentified> {
    served_by(|key| value_of(attributes, key))
}

/// What a daemon serves, by the values `get` gives for the keys of the
/// table above: its service's attributes ([`served`]), or the same pairs
/// as the Zenoh bridge relays them (`docs/remote.md`).
pub fn served_by(get: impl Fn(&str) -> Option<String>) -> Result<Serves, Unidentified> {
    let serves = get(KEY_SERVES).ok_or_else(|| {
        Unidentified(format!(
            "its service has no `{KEY_SERVES}` attribute: an sgpd of another build, without the platform attributes"
        ))
    })?;
    match serves.as_str() {
        SERVES_ECHO => return Ok(Serves::Echo),
        SERVES_PHYSICS => {}
        other => {
            return Err(Unidentified(format!("its service says `{KEY_SERVES}` = `{other}`, unknown to this build")))
        }
    }
    match get(KEY_PLATFORM_SCHEME) {
        Some(s) if s == HASH_SCHEME => {}
        Some(s) => {
            return Err(Unidentified(format!(
                "its platform hash is of scheme `{s}`, this build knows `{HASH_SCHEME}` only"
            )))
        }
        None => return Err(Unidentified(format!("its service has no `{KEY_PLATFORM_SCHEME}` attribute"))),
    }
    let hash = get(KEY_PLATFORM_HASH)
        .ok_or_else(|| Unidentified(format!("its service has no `{KEY_PLATFORM_HASH}` attribute")))?;
    let hash: PlatformHash = hash
        .parse()
        .map_err(|_| Unidentified(format!("its `{KEY_PLATFORM_HASH}` attribute `{hash}` is not 64 hex digits")))?;
    Ok(Serves::Physics(PlatformId { name: get(KEY_PLATFORM_NAME).unwrap_or_default(), hash }))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_become_printable_ascii_of_at_most_256_bytes() {
        assert_eq!(attribute_name("desk6").as_deref(), Some("desk6"));
        assert_eq!(attribute_name("Stewart–Gough é").as_deref(), Some("Stewart?Gough ?"));
        assert_eq!(attribute_name("a\tb\0").as_deref(), Some("a?b?"));
        assert_eq!(attribute_name(""), None);
        assert_eq!(attribute_name(&"x".repeat(300)).map(|s| s.len()), Some(MAX_VALUE_LEN));
    }

    #[test]
    fn a_platform_is_shown_by_name_and_short_hash() {
        let p = PlatformId::of(&Platform::preset("tsai2000").unwrap());
        assert_eq!(p.to_string(), "tsai2000 (2a4bcacadc49)");
        assert_eq!(PlatformId::from_hash(p.hash).to_string(), "platform 2a4bcacadc49");
        assert_eq!(Serves::Echo.platform(), None);
    }

    #[test]
    fn the_pairs_of_each_kind_of_daemon() {
        let p = PlatformId::of(&Platform::preset("tsai2000").unwrap());
        let keys = |s: &Serves| pairs(s).into_iter().map(|(k, _)| k).collect::<Vec<_>>();
        assert_eq!(
            keys(&Serves::Physics(p.clone())),
            [KEY_WIRE_VERSION, KEY_SERVES, KEY_PLATFORM_SCHEME, KEY_PLATFORM_HASH, KEY_PLATFORM_NAME]
        );
        assert_eq!(keys(&Serves::Echo), [KEY_WIRE_VERSION, KEY_SERVES]);
        let unnamed = Serves::Physics(PlatformId::from_hash(p.hash));
        assert_eq!(keys(&unnamed).len(), 4, "no name attribute for an empty name");
        // Every pair is one iceoryx2 accepts.
        let _ = verifier(&Serves::Physics(p));
        let _ = verifier(&Serves::Echo);
    }

    #[test]
    fn docs_wire_md_lists_every_key() {
        let doc = include_str!("../../../docs/wire.md");
        for key in [KEY_WIRE_VERSION, KEY_SERVES, KEY_PLATFORM_SCHEME, KEY_PLATFORM_HASH, KEY_PLATFORM_NAME] {
            assert!(doc.contains(&format!("| `{key}` |")), "docs/wire.md lacks the attribute row of `{key}`");
        }
        assert!(doc.contains(&format!("| `{KEY_SERVES}` | `{SERVES_PHYSICS}`, or `{SERVES_ECHO}` for `sgpd --echo` |")));
        assert!(doc.contains(&format!("in decimal: `{WIRE_VERSION}` |")));
        assert!(doc.contains(&format!("| `{KEY_PLATFORM_SCHEME}` | `{HASH_SCHEME}` (physics only) |")));
        assert!(doc.contains(&format!("at most {MAX_VALUE_LEN} bytes")));
        assert!(doc.contains(&format!("first {SHORT_HASH_DIGITS} hex digits")));
    }
}
