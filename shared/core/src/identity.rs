//! The platform's identity: a content hash of the validated model, so that a
//! client can tell whether a daemon serves the platform it means, whatever
//! the file's name, layout, comments or number spelling.
//!
//! The hash covers every number of the validated [`Platform`] that changes
//! an answer (inverse dynamics, forward dynamics, forward kinematics, the
//! limits' warnings, motion cueing) and
//! nothing else: not the name, not the `format` key, not the what-if payload
//! ([`Platform::payload_mass`], which only `sgp simulate`'s plant carries).
//! Numbers derived from others (the radius, the limb terms) are not hashed:
//! the numbers they derive from are.
//!
//! # Scheme `sgp-platform-sha256-v1`
//!
//! The hash is SHA-256 of this byte string (`f64`: IEEE 754 binary64,
//! little-endian, 8 bytes, the value's bits as they are: `-0.0` and `0.0`
//! differ; a byte `0x00` for absent, `0x01` for present):
//!
//! | # | bytes | content |
//! |---|---|---|
//! | 1 | 23 | the ASCII scheme name `sgp-platform-sha256-v1`, then one `0x00` byte |
//! | 2 | 8 | `gravity` (m/s^2) |
//! | 3 | 8 | `platform.mass` (kg) |
//! | 4 | 72 | `platform.inertia`, 9 `f64` row-major, **as validated**: entry `[r][c]` is `0.5 * (m[r][c] + m[c][r])` of the file's matrix m, in binary64 |
//! | 5 | 80 | 10 `f64`: `limb.cylinder_mass`, `limb.cylinder_com`, `limb.cylinder_inertia[0..3]`, `limb.piston_mass`, `limb.piston_com`, `limb.piston_inertia[0..3]` |
//! | 6 | 1 or 17 | `limb.stroke`: `0x00`; or `0x01`, then d_min, d_max |
//! | 7 | 144 | `joints.base`: the 6 joints in file order, x, y, z each (18 `f64`) |
//! | 8 | 144 | `joints.platform`: the same (18 `f64`) |
//! | 9 | 1 or 49 | `home.pose`: `0x00`; or `0x01`, then x, y, z, phi_x, phi_y, phi_z (6 `f64`) |
//! | 10 | 0, or 54 to 102 | `[limits]`, **only when the file has one** (nothing at all without): `0x01`, then as validated: force `0x00`, or `0x01` and min, max (`force_max = F` is `[-F, F]`); speed_max, universal_joint_max, spherical_joint_max each `0x00`, or `0x01` and the value; universal_axis, spherical_axis (3 `f64` each, always: the default [0, 0, 1] when absent, else v / sqrt(v0^2 + v1^2 + v2^2), computed in that order); limb_distance_min `0x00`, or `0x01` and the value |
//! | 11 | 0, or 211 or 259 | `[cueing]`, **only when the file has one** (even an empty one; nothing at all without): `0x01`, then as validated, every absent key at its default: algorithm `0x00` (`sgp`) or `0x01` (`classical`); neutral `0x00`, or `0x01` and 6 `f64` (`cueing.neutral`, else `home.pose`); then 16 `f64`: head (3), gain, translation_omega, translation_zeta, translation_break, tilt_omega, tilt_zeta, tilt_rate_max, tilt_max, rotation_omega, rotation_zeta, horizon, horizon_points (the integer as an `f64`), margin; then 7 `f64`: reach, slow_time, reference_time, washout_position, washout_velocity, accel_weight, tilt_accel_weight; then 1 `f64`: preview; then 2 `f64`: slope_time, slope_filter. `governor_rounds` is accepted and ignored, and not hashed |
//!
//! 481 bytes without a stroke and a home, 545 with both (and no limits).
//! Rows 10 and 11 are absent without `[limits]` and `[cueing]`, so that
//! every platform file without them keeps the hash it had before they
//! existed; they are hashed when present because they change the daemon's
//! answers (the limits' warning flags; the `cue` kind's motion). A TOML integer is
//! the `f64` nearest to it (`mass = 3` hashes as `mass = 3.0`). The home is
//! hashed because it is where forward kinematics starts cold, which can
//! change the assembly mode it finds.
//!
//! The hash is printed as 64 lowercase hex digits ([`PlatformHash`]'s
//! `Display`), always next to the scheme's name ([`HASH_SCHEME`]): a future
//! scheme gets a new name, and since the name is the first bytes hashed, its
//! hashes cannot collide with these. `docs/wire.md` ("Platform identity")
//! documents the same layout for client authors; `client/python/sgp/identity.py`
//! implements it, and a test compares the two.

use std::fmt;
use std::str::FromStr;

use sha2::{Digest, Sha256};

use crate::cueing::Algorithm;
use crate::platform::{Platform, LIMBS};

/// The name of the hashing scheme, hashed first and shown with every hash.
pub const HASH_SCHEME: &str = "sgp-platform-sha256-v1";

/// A platform's content hash (SHA-256 under [`HASH_SCHEME`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct PlatformHash(pub [u8; 32]);

impl PlatformHash {
    /// The 32 bytes.
    pub fn as_bytes(&self) -> &[u8; 32] {
        &self.0
    }
}

impl fmt::Display for PlatformHash {
    /// 64 lowercase hex digits.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for b in self.0 {
            write!(f, "{b:02x}")?;
        }
        Ok(())
    }
}

/// Why a text is not a [`PlatformHash`].
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("`{text}` is not a platform hash (64 hex digits)")]
pub struct BadHash {
    /// The text given.
    pub text: String,
}

impl FromStr for PlatformHash {
    type Err = BadHash;

    /// 64 hex digits, either case.
    fn from_str(s: &str) -> Result<Self, BadHash> {
        let bad = || BadHash { text: s.to_string() };
        let digits = s.as_bytes();
        if digits.len() != 64 {
            return Err(bad());
        }
        let mut out = [0u8; 32];
        for (k, pair) in digits.chunks_exact(2).enumerate() {
            let hex = std::str::from_utf8(pair).map_err(|_| bad())?;
            if !hex.bytes().all(|c| c.is_ascii_hexdigit()) {
                return Err(bad());
            }
            out[k] = u8::from_str_radix(hex, 16).map_err(|_| bad())?;
        }
        Ok(Self(out))
    }
}

/// Feeds the canonical byte string of `model` (the table of the module docs)
/// to `sink`, piece by piece.
fn feed(model: &Platform, sink: &mut impl FnMut(&[u8])) {
    let nums = |vs: &[f64], sink: &mut dyn FnMut(&[u8])| vs.iter().for_each(|v| sink(&v.to_le_bytes()));
    sink(HASH_SCHEME.as_bytes());
    sink(&[0]);
    nums(&[model.gravity(), model.mass()], sink);
    let inertia = model.inertia();
    for r in 0..3 {
        nums(&[inertia[(r, 0)], inertia[(r, 1)], inertia[(r, 2)]], sink);
    }
    let l = model.limb();
    nums(&[l.cylinder_mass, l.cylinder_com], sink);
    nums(l.cylinder_inertia.as_slice(), sink);
    nums(&[l.piston_mass, l.piston_com], sink);
    nums(l.piston_inertia.as_slice(), sink);
    match model.stroke() {
        None => sink(&[0]),
        Some(s) => {
            sink(&[1]);
            nums(&[s.min, s.max], sink);
        }
    }
    for i in 0..LIMBS {
        nums(model.base_joint(i).as_slice(), sink);
    }
    for i in 0..LIMBS {
        nums(model.platform_joint(i).as_slice(), sink);
    }
    match model.home() {
        None => sink(&[0]),
        Some(pose) => {
            sink(&[1]);
            nums(&pose, sink);
        }
    }
    if let Some(l) = model.limits() {
        sink(&[1]);
        let opt = |v: Option<&[f64]>, sink: &mut dyn FnMut(&[u8])| match v {
            None => sink(&[0]),
            Some(v) => {
                sink(&[1]);
                nums(v, sink);
            }
        };
        opt(l.force.as_ref().map(|f| &f[..]), sink);
        for v in [l.speed, l.universal_joint, l.spherical_joint] {
            opt(v.as_ref().map(std::slice::from_ref), sink);
        }
        nums(&l.universal_axis, sink);
        nums(&l.spherical_axis, sink);
        opt(l.limb_distance.as_ref().map(std::slice::from_ref), sink);
    }
    if model.has_cueing_table() {
        let c = model.cueing();
        let algorithm = match c.algorithm {
            Algorithm::Sgp => 0,
            Algorithm::Classical => 1,
        };
        sink(&[1, algorithm]);
        match c.neutral {
            None => sink(&[0]),
            Some(n) => {
                sink(&[1]);
                nums(&n, sink);
            }
        }
        nums(&c.head, sink);
        nums(&[c.gain], sink);
        nums(&c.translation, sink);
        nums(&c.tilt, sink);
        nums(&[c.tilt_rate_max, c.tilt_max], sink);
        nums(&c.rotation, sink);
        nums(&[c.horizon, c.horizon_points as f64, c.margin], sink);
        nums(&[c.reach, c.slow_time, c.reference_time], sink);
        nums(&c.washout, sink);
        nums(&c.effort, sink);
        nums(&[c.preview], sink);
        nums(&c.slope, sink);
    }
}

/// The byte string that [`content_hash`] hashes (see the module docs).
pub fn canonical_bytes(model: &Platform) -> Vec<u8> {
    let mut out = Vec::with_capacity(545);
    feed(model, &mut |b: &[u8]| out.extend_from_slice(b));
    out
}

/// The content hash of `model` under [`HASH_SCHEME`]: SHA-256 of
/// [`canonical_bytes`].
pub fn content_hash(model: &Platform) -> PlatformHash {
    let mut h = Sha256::new();
    feed(model, &mut |b: &[u8]| h.update(b));
    PlatformHash(h.finalize().into())
}

impl Platform {
    /// The model's content hash under [`HASH_SCHEME`] (see [`crate::identity`]).
    pub fn content_hash(&self) -> PlatformHash {
        content_hash(self)
    }
}
