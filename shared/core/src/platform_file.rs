//! Reading a [`Platform`] from the TOML format of `../shared/reference/README.md`
//! (format version 1), and the built-in presets. Every error names the file,
//! the line and the key.
//!
//! Two optional tables beyond the reference format:
//! - `[home] pose = [x, y, z, phi_x, phi_y, phi_z]` (m, rad): forward
//!   kinematics' cold start instead of its derived default; it must be a
//!   pose the inverse kinematics accepts.
//! - `[payload] mass = KG` (>= 0): a point mass at the platform's centre of
//!   mass that `sgp simulate`'s plant carries and its feed-forward does not
//!   know (`--payload-mass` overrides it); no other answer depends on it.
//! - `[limits]`: design limits that add warnings to solved samples
//!   ([`crate::limits`]): `force_max = N` or `force = [min, max]` (N),
//!   `speed_max` (m/s), `universal_joint_max`, `spherical_joint_max` (rad),
//!   `universal_axis` (world frame), `spherical_axis` (platform frame; both
//!   default [0, 0, 1]), `limb_distance_min` (m). Every key is optional.
//! - `[cueing]`: motion-cueing parameters ([`crate::cueing::CueingSpec`],
//!   `docs/cueing.md` lists every key with its default and unit). Every key
//!   is optional; a bad value is named with its line.

use std::ops::Range;
use std::path::Path;

use serde::Deserialize;
use toml::Spanned;

use crate::cueing::CueingSpec;
use crate::limits::LimitsSpec;
use crate::platform::{InvalidPlatform, Platform, PlatformSpec};

/// The presets embedded in the binary: (name, TOML text).
pub const PRESETS: &[(&str, &str)] = &[("tsai2000", include_str!("presets/tsai2000.toml"))];

/// The only file format version this build reads.
pub const FORMAT_VERSION: i64 = 1;

/// Why a platform could not be loaded.
#[derive(Debug, thiserror::Error)]
pub enum PlatformError {
    /// The file could not be read.
    #[error("{path}: cannot read: {source}")]
    Read {
        /// The path given.
        path: String,
        /// The operating system's reason.
        source: std::io::Error,
    },
    /// The text is not TOML, or a key is missing, unknown or of the wrong type.
    #[error("{origin}:{line}:{column}: {}{message}", key.as_ref().map(|k| format!("`{k}`: ")).unwrap_or_default())]
    Syntax {
        /// File path (or preset name).
        origin: String,
        /// 1-based line.
        line: usize,
        /// 1-based column.
        column: usize,
        /// What the TOML reader said.
        message: String,
        /// The key whose value is wrong (`gravity`, `limb.piston_mass`), when
        /// the message does not name it already.
        key: Option<String>,
    },
    /// The file parsed, but its values do not make a valid platform.
    #[error("{origin}:{line}: {source}")]
    Invalid {
        /// File path (or preset name).
        origin: String,
        /// 1-based line of the offending key.
        line: usize,
        /// What is wrong, naming the key.
        source: InvalidPlatform,
    },
    /// `format` is present but not a version this build reads.
    #[error("{origin}:{line}: `format` = {found} is not supported (this build reads format {FORMAT_VERSION})")]
    UnsupportedFormat {
        /// File path.
        origin: String,
        /// 1-based line.
        line: usize,
        /// The version found.
        found: i64,
    },
    /// Neither a preset name nor a `.toml` file.
    #[error("`{name}` is neither a built-in platform ({known}) nor a readable .toml file")]
    UnknownPreset {
        /// What was asked for.
        name: String,
        /// The known preset names, comma separated.
        known: String,
    },
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawFile {
    format: Option<Spanned<i64>>,
    name: Spanned<String>,
    gravity: Spanned<f64>,
    platform: RawPlatform,
    limb: RawLimb,
    joints: RawJoints,
    home: Option<RawHome>,
    payload: Option<RawPayload>,
    limits: Option<RawLimits>,
    cueing: Option<RawCueing>,
}

/// Declares `RawCueing` (the `[cueing]` table with every value's span) from
/// one list of (key, type): its fields, the span of a key, and the
/// [`CueingSpec`] it gives.
macro_rules! raw_cueing {
    ($($key:ident: $ty:ty),* $(,)?) => {
        #[derive(Deserialize)]
        #[serde(deny_unknown_fields)]
        struct RawCueing {
            $($key: Option<Spanned<$ty>>,)*
        }

        impl RawCueing {
            /// Where the value of `cueing.<name>` starts (0..0 when absent).
            fn span_of(&self, name: &str) -> Range<usize> {
                match name {
                    $(stringify!($key) => self.$key.as_ref().map_or(0..0, |s| s.span()),)*
                    _ => 0..0,
                }
            }

            fn spec(&self) -> CueingSpec {
                CueingSpec { $($key: self.$key.as_ref().map(|s| s.get_ref().clone()),)* }
            }
        }
    };
}

raw_cueing! {
    algorithm: String,
    neutral: [f64; 6],
    head: [f64; 3],
    gain: f64,
    translation_omega: f64,
    translation_zeta: f64,
    translation_break: f64,
    tilt_omega: f64,
    tilt_zeta: f64,
    tilt_rate_max: f64,
    tilt_max: f64,
    rotation_omega: f64,
    rotation_zeta: f64,
    horizon: f64,
    horizon_points: i64,
    margin: f64,
    governor_rounds: i64,
    reach: f64,
    slow_time: f64,
    reference_time: f64,
    washout_position: f64,
    washout_velocity: f64,
    accel_weight: f64,
    tilt_accel_weight: f64,
    preview: f64,
    slope_time: f64,
    slope_filter: f64,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawLimits {
    force_max: Option<Spanned<f64>>,
    force: Option<Spanned<[f64; 2]>>,
    speed_max: Option<Spanned<f64>>,
    universal_joint_max: Option<Spanned<f64>>,
    spherical_joint_max: Option<Spanned<f64>>,
    universal_axis: Option<Spanned<[f64; 3]>>,
    spherical_axis: Option<Spanned<[f64; 3]>>,
    limb_distance_min: Option<Spanned<f64>>,
}

impl RawLimits {
    /// Where the value of `limits.<name>` starts (0..0 when absent).
    fn span_of(&self, name: &str) -> Range<usize> {
        fn at<T>(v: &Option<Spanned<T>>) -> Range<usize> {
            v.as_ref().map_or(0..0, |s| s.span())
        }
        match name {
            "force_max" => at(&self.force_max),
            // `force`, or (both given) the later of `force` and `force_max`.
            "force" => [at(&self.force), at(&self.force_max)].into_iter().max_by_key(|r| r.start).unwrap_or(0..0),
            "speed_max" => at(&self.speed_max),
            "universal_joint_max" => at(&self.universal_joint_max),
            "spherical_joint_max" => at(&self.spherical_joint_max),
            "universal_axis" => at(&self.universal_axis),
            "spherical_axis" => at(&self.spherical_axis),
            "limb_distance_min" => at(&self.limb_distance_min),
            _ => 0..0,
        }
    }

    fn spec(&self) -> LimitsSpec {
        fn get<T: Copy>(v: &Option<Spanned<T>>) -> Option<T> {
            v.as_ref().map(|s| *s.get_ref())
        }
        LimitsSpec {
            force_max: get(&self.force_max),
            force: get(&self.force),
            speed_max: get(&self.speed_max),
            universal_joint_max: get(&self.universal_joint_max),
            spherical_joint_max: get(&self.spherical_joint_max),
            universal_axis: get(&self.universal_axis),
            spherical_axis: get(&self.spherical_axis),
            limb_distance_min: get(&self.limb_distance_min),
        }
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawHome {
    pose: Spanned<[f64; 6]>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawPayload {
    mass: Spanned<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawPlatform {
    mass: Spanned<f64>,
    inertia: Spanned<[Spanned<[f64; 3]>; 3]>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawLimb {
    cylinder_mass: Spanned<f64>,
    cylinder_com: Spanned<f64>,
    cylinder_inertia: Spanned<[f64; 3]>,
    piston_mass: Spanned<f64>,
    piston_com: Spanned<f64>,
    piston_inertia: Spanned<[f64; 3]>,
    stroke: Option<Spanned<[f64; 2]>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawJoints {
    base: Spanned<Vec<Spanned<[f64; 3]>>>,
    platform: Spanned<Vec<Spanned<[f64; 3]>>>,
}

/// 1-based line and column of a byte offset.
fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let before = &text[..offset.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let column = before.rfind('\n').map_or(before.len(), |p| before.len() - p - 1) + 1;
    (line, column)
}

/// The dotted key (`limb.piston_mass`) whose value holds byte `offset`: the
/// nearest `key = ...` line at or above it (a value may span lines), under
/// the nearest `[table]` header. None at a header line or before any key.
fn key_at(text: &str, offset: usize) -> Option<String> {
    let before = &text[..offset.min(text.len())];
    let this_line_end = text[before.len()..].find('\n').map_or(text.len(), |n| before.len() + n);
    let mut key = None;
    for line in text[..this_line_end].lines().rev() {
        let line = line.split('#').next().unwrap_or("").trim();
        let is_key = |t: &str| !t.is_empty() && t.chars().all(|c| c.is_ascii_alphanumeric() || "_-. ".contains(c));
        if let Some(table) = line.strip_prefix('[').and_then(|l| l.strip_suffix(']')).filter(|t| is_key(t)) {
            return key.map(|k| format!("{}.{k}", table.trim()));
        }
        if key.is_none() {
            if let Some((k, _)) = line.split_once('=') {
                let k = k.trim();
                if is_key(k) {
                    key = Some(k.to_string());
                }
            }
        }
    }
    key
}

/// The first index in a key such as `joints.base[2][1]`.
fn first_index(key: &str) -> Option<usize> {
    let open = key.find('[')?;
    let close = key[open..].find(']')? + open;
    key[open + 1..close].parse().ok()
}

impl RawFile {
    /// Where in the file the value of `key` (a TOML path) starts.
    fn span_of(&self, key: &str) -> Range<usize> {
        let base = key.split('[').next().unwrap_or(key);
        let idx = first_index(key);
        let indexed = |v: &Spanned<Vec<Spanned<[f64; 3]>>>| match idx.and_then(|i| v.get_ref().get(i)) {
            Some(e) => e.span(),
            None => v.span(),
        };
        match base {
            "gravity" => self.gravity.span(),
            "platform.mass" => self.platform.mass.span(),
            "platform.inertia" => match idx.and_then(|i| self.platform.inertia.get_ref().get(i)) {
                Some(row) => row.span(),
                None => self.platform.inertia.span(),
            },
            "limb.cylinder_mass" => self.limb.cylinder_mass.span(),
            "limb.cylinder_com" => self.limb.cylinder_com.span(),
            "limb.cylinder_inertia" => self.limb.cylinder_inertia.span(),
            "limb.piston_mass" => self.limb.piston_mass.span(),
            "limb.piston_com" => self.limb.piston_com.span(),
            "limb.piston_inertia" => self.limb.piston_inertia.span(),
            "limb.stroke" => self.limb.stroke.as_ref().map_or(0..0, |s| s.span()),
            "joints.base" => indexed(&self.joints.base),
            "joints.platform" => indexed(&self.joints.platform),
            "home.pose" => self.home.as_ref().map_or(0..0, |h| h.pose.span()),
            "payload.mass" => self.payload.as_ref().map_or(0..0, |p| p.mass.span()),
            _ if base.starts_with("limits.") => {
                self.limits.as_ref().map_or(0..0, |l| l.span_of(&base["limits.".len()..]))
            }
            _ if base.starts_with("cueing.") => {
                self.cueing.as_ref().map_or(0..0, |c| c.span_of(&base["cueing.".len()..]))
            }
            _ => self.name.span(),
        }
    }

    fn spec(&self) -> PlatformSpec {
        let l = &self.limb;
        PlatformSpec {
            name: self.name.get_ref().clone(),
            gravity: *self.gravity.get_ref(),
            platform_mass: *self.platform.mass.get_ref(),
            platform_inertia: self.platform.inertia.get_ref().each_ref().map(|r| *r.get_ref()),
            cylinder_mass: *l.cylinder_mass.get_ref(),
            cylinder_com: *l.cylinder_com.get_ref(),
            cylinder_inertia: *l.cylinder_inertia.get_ref(),
            piston_mass: *l.piston_mass.get_ref(),
            piston_com: *l.piston_com.get_ref(),
            piston_inertia: *l.piston_inertia.get_ref(),
            stroke: l.stroke.as_ref().map(|s| *s.get_ref()),
            base: self.joints.base.get_ref().iter().map(|j| *j.get_ref()).collect(),
            platform: self.joints.platform.get_ref().iter().map(|j| *j.get_ref()).collect(),
            home: self.home.as_ref().map(|h| *h.pose.get_ref()),
            payload_mass: self.payload.as_ref().map(|p| *p.mass.get_ref()),
            limits: self.limits.as_ref().map(RawLimits::spec),
            cueing: self.cueing.as_ref().map(RawCueing::spec),
        }
    }
}

/// Parses and validates a platform from TOML text. `origin` names the source
/// (a path) in error messages.
pub fn parse_platform(text: &str, origin: &str) -> Result<Platform, PlatformError> {
    let raw: RawFile = toml::from_str(text).map_err(|e| {
        let (line, column) = line_col(text, e.span().map_or(0, |s| s.start));
        let offset = e.span().map_or(0, |s| s.start);
        let message = e.message().trim().to_string();
        let key =
            key_at(text, offset).filter(|k| !message.contains(&format!("`{}`", k.rsplit('.').next().unwrap_or(k))));
        PlatformError::Syntax { origin: origin.to_string(), line, column, message, key }
    })?;
    if let Some(f) = &raw.format {
        if *f.get_ref() != FORMAT_VERSION {
            return Err(PlatformError::UnsupportedFormat {
                origin: origin.to_string(),
                line: line_col(text, f.span().start).0,
                found: *f.get_ref(),
            });
        }
    }
    Platform::new(&raw.spec()).map_err(|source| PlatformError::Invalid {
        origin: origin.to_string(),
        line: line_col(text, raw.span_of(source.key()).start).0,
        source,
    })
}

/// Reads and validates a platform file.
pub fn load_platform_file(path: &Path) -> Result<Platform, PlatformError> {
    let origin = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|source| PlatformError::Read { path: origin.clone(), source })?;
    parse_platform(&text, &origin)
}

/// A built-in platform by name.
pub fn preset(name: &str) -> Option<Platform> {
    let (_, text) = PRESETS.iter().find(|(n, _)| *n == name)?;
    // The presets are checked by the tests; a broken one is a build defect.
    parse_platform(text, name).ok()
}

/// Resolves a `--platform` argument: a preset name, or a path to a TOML file.
pub fn load_platform(arg: &str) -> Result<Platform, PlatformError> {
    if let Some(p) = preset(arg) {
        return Ok(p);
    }
    let path = Path::new(arg);
    if path.exists() || arg.ends_with(".toml") {
        return load_platform_file(path);
    }
    Err(PlatformError::UnknownPreset {
        name: arg.to_string(),
        known: PRESETS.iter().map(|(n, _)| *n).collect::<Vec<_>>().join(", "),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_value_of_the_wrong_type_names_its_key() {
        let text = PRESETS[0].1.replacen("gravity = 9.8\n", "gravity = \"9.8\"\n", 1);
        assert_ne!(text, PRESETS[0].1, "the preset has no `gravity = 9.8` line");
        let e = parse_platform(&text, "p.toml").unwrap_err();
        assert!(matches!(&e, PlatformError::Syntax { key: Some(k), .. } if k == "gravity"), "{e}");
        assert!(e.to_string().contains("`gravity`: invalid type"), "{e}");
        assert_eq!(key_at("[limb]\npiston_mass = \"x\"\n", 20).as_deref(), Some("limb.piston_mass"));
        assert_eq!(key_at("[joints]\nbase = [\n  [1, 2],\n]\n", 22).as_deref(), Some("joints.base"));
        assert_eq!(key_at("[limb]\n", 0), None);
    }

    #[test]
    fn line_and_column_are_one_based() {
        assert_eq!(line_col("a\nbc\nd", 0), (1, 1));
        assert_eq!(line_col("a\nbc\nd", 3), (2, 2));
        assert_eq!(line_col("a\nbc\nd", 5), (3, 1));
    }

    #[test]
    fn every_preset_parses() {
        for (name, text) in PRESETS {
            parse_platform(text, name).unwrap();
            assert!(preset(name).is_some());
        }
    }
}
