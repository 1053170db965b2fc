//! The design limits of a platform (its file's optional `[limits]` table)
//! and the checks of a solved sample against them.
//!
//! A limit is a warning, not a failure: a sample that breaks one is still
//! solved (its forces are valid), and its answer carries the broken limits
//! beside an `ok` status ([`LimitCheck`]). The stroke is not here: it is a
//! failure of the inverse kinematics (`out_of_stroke`, `[limb] stroke`).
//!
//! What is measured, at pose x (world frame; limb i from A_i = a_i to
//! B_i = p + A_P b_i, axis u_i = (B_i - A_i) / d_i):
//! - force: tau_i (N) against [min, max];
//! - speed: |d_i'| (m/s) against its maximum;
//! - universal-joint bend: the angle (rad) between u_i and the universal
//!   joints' neutral axis n_U (world frame, default the base normal +z);
//! - spherical-joint bend: the angle (rad) between u_i and the spherical
//!   joints' neutral axis A_P n_S (n_S in the platform frame, default the
//!   platform normal +z);
//! - limb collision: the distance (m) between the axis segments A_i B_i and
//!   A_j B_j of neighbouring limbs, j = i + 1 (limb 6's neighbour is limb
//!   1), against its minimum.
//!
//! Everything here is allocation-free: the daemon runs [`check`] on its
//! request path.

use nalgebra::Vector3;

use crate::platform::{InvalidPlatform, Platform, LIMBS};
use crate::rotation::RpyTrig;
use crate::workspace::Solution;

/// The `[limits]` table as written: plain values, not yet checked
/// ([`Limits::new`] validates them). Every entry is optional.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LimitsSpec {
    /// `force_max`: |tau_i| <= this (N, > 0); the same as `force = [-F, F]`.
    pub force_max: Option<f64>,
    /// `force = [min, max]`: min <= tau_i <= max (N, min < max).
    pub force: Option<[f64; 2]>,
    /// `speed_max`: |d_i'| <= this (m/s, > 0).
    pub speed_max: Option<f64>,
    /// `universal_joint_max`: the universal joints' largest bend (rad, in (0, pi]).
    pub universal_joint_max: Option<f64>,
    /// `spherical_joint_max`: the spherical joints' largest bend (rad, in (0, pi]).
    pub spherical_joint_max: Option<f64>,
    /// `universal_axis`: the universal joints' neutral axis, world frame
    /// (any length > 0; default [0, 0, 1], the base normal).
    pub universal_axis: Option<[f64; 3]>,
    /// `spherical_axis`: the spherical joints' neutral axis, platform frame
    /// (any length > 0; default [0, 0, 1], the platform normal).
    pub spherical_axis: Option<[f64; 3]>,
    /// `limb_distance_min`: neighbouring limb axes at least this far apart (m, > 0).
    pub limb_distance_min: Option<f64>,
}

/// Validated limits (see the module docs). Angles in rad, axes unit length.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limits {
    /// [min, max] of tau_i (N), if limited.
    pub force: Option<[f64; 2]>,
    /// Largest |d_i'| (m/s), if limited.
    pub speed: Option<f64>,
    /// Largest universal-joint bend (rad), if limited.
    pub universal_joint: Option<f64>,
    /// Largest spherical-joint bend (rad), if limited.
    pub spherical_joint: Option<f64>,
    /// The universal joints' neutral axis n_U, world frame, unit length.
    pub universal_axis: [f64; 3],
    /// The spherical joints' neutral axis n_S, platform frame, unit length.
    pub spherical_axis: [f64; 3],
    /// Smallest distance between neighbouring limb axes (m), if limited.
    pub limb_distance: Option<f64>,
}

/// The default neutral axis of both joint kinds (the base normal for the
/// universal joints, the platform normal for the spherical ones).
pub const DEFAULT_AXIS: [f64; 3] = [0.0, 0.0, 1.0];

/// `v / |v|`, |v| = sqrt(x^2 + y^2 + z^2) in this order of operations (the
/// platform hash and its Python twin normalize the same way).
pub fn unit(v: [f64; 3]) -> [f64; 3] {
    let n = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    [v[0] / n, v[1] / n, v[2] / n]
}

fn positive(key: &str, v: Option<f64>) -> Result<Option<f64>, InvalidPlatform> {
    match v {
        Some(v) if !v.is_finite() => Err(InvalidPlatform::NonFinite { key: key.into() }),
        Some(v) if v <= 0.0 => Err(InvalidPlatform::BadLimit { key: key.into(), found: v.to_string(), rule: "> 0" }),
        v => Ok(v),
    }
}

fn angle(key: &str, v: Option<f64>) -> Result<Option<f64>, InvalidPlatform> {
    match positive(key, v)? {
        Some(v) if v > std::f64::consts::PI => {
            Err(InvalidPlatform::BadLimit { key: key.into(), found: v.to_string(), rule: "an angle in (0, pi] rad" })
        }
        v => Ok(v),
    }
}

fn axis(key: &str, v: Option<[f64; 3]>) -> Result<[f64; 3], InvalidPlatform> {
    let Some(v) = v else { return Ok(DEFAULT_AXIS) };
    for (k, x) in v.iter().enumerate() {
        if !x.is_finite() {
            return Err(InvalidPlatform::NonFinite { key: format!("{key}[{k}]") });
        }
    }
    let u = unit(v);
    if !u.iter().all(|x| x.is_finite()) || v == [0.0; 3] {
        return Err(InvalidPlatform::BadLimit {
            key: key.into(),
            found: format!("{v:?}"),
            rule: "a vector of length > 0",
        });
    }
    Ok(u)
}

impl Limits {
    /// Validates `spec`. Errors name the key (`limits.speed_max`).
    pub fn new(spec: &LimitsSpec) -> Result<Self, InvalidPlatform> {
        let force = match (spec.force_max, spec.force) {
            (Some(_), Some(_)) => {
                return Err(InvalidPlatform::BadLimit {
                    key: "limits.force".into(),
                    found: "both `force` and `force_max`".into(),
                    rule: "given once (either `force_max` or `force`)",
                })
            }
            (Some(f), None) => positive("limits.force_max", Some(f))?.map(|f| [-f, f]),
            (None, Some([lo, hi])) => {
                for (k, v) in [lo, hi].iter().enumerate() {
                    if !v.is_finite() {
                        return Err(InvalidPlatform::NonFinite { key: format!("limits.force[{k}]") });
                    }
                }
                if lo >= hi {
                    return Err(InvalidPlatform::BadLimit {
                        key: "limits.force".into(),
                        found: format!("[{lo}, {hi}]"),
                        rule: "[min, max] with min < max (N)",
                    });
                }
                Some([lo, hi])
            }
            (None, None) => None,
        };
        Ok(Self {
            force,
            speed: positive("limits.speed_max", spec.speed_max)?,
            universal_joint: angle("limits.universal_joint_max", spec.universal_joint_max)?,
            spherical_joint: angle("limits.spherical_joint_max", spec.spherical_joint_max)?,
            universal_axis: axis("limits.universal_axis", spec.universal_axis)?,
            spherical_axis: axis("limits.spherical_axis", spec.spherical_axis)?,
            limb_distance: positive("limits.limb_distance_min", spec.limb_distance_min)?,
        })
    }

    /// The spec that gives these limits back (force as `force = [min, max]`,
    /// axes of unit length).
    pub fn spec(&self) -> LimitsSpec {
        LimitsSpec {
            force_max: None,
            force: self.force,
            speed_max: self.speed,
            universal_joint_max: self.universal_joint,
            spherical_joint_max: self.spherical_joint,
            universal_axis: Some(self.universal_axis),
            spherical_axis: Some(self.spherical_axis),
            limb_distance_min: self.limb_distance,
        }
    }

    /// `tau` (N) clamped to the force limit [min, max], unchanged without one
    /// (the actuator's saturation, `sgp simulate`).
    pub fn saturate(&self, tau: f64) -> f64 {
        match self.force {
            Some([lo, hi]) => tau.clamp(lo, hi),
            None => tau,
        }
    }
}

/// Which limit a sample breaks. The bit values are part of the wire
/// protocol (`SampleOut.warnings`, `docs/wire.md`): never renumber, only
/// append.
#[repr(u32)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum LimitKind {
    /// tau_i outside [min, max] of `force_max` / `force` (value: tau_i, N).
    Force = 1 << 0,
    /// |d_i'| above `speed_max` (value: d_i', m/s).
    Speed = 1 << 1,
    /// A universal joint bends past `universal_joint_max` (value: the bend, rad).
    UniversalJoint = 1 << 2,
    /// A spherical joint bends past `spherical_joint_max` (value: the bend, rad).
    SphericalJoint = 1 << 3,
    /// Limbs i and i + 1 closer than `limb_distance_min` (value: the distance, m).
    Collision = 1 << 4,
}

/// cbindgen:ignore
impl LimitKind {
    /// Every kind, in check order (the order in which [`LimitCheck::first`] is chosen).
    pub const ALL: [LimitKind; 5] = [
        LimitKind::Force,
        LimitKind::Speed,
        LimitKind::UniversalJoint,
        LimitKind::SphericalJoint,
        LimitKind::Collision,
    ];

    /// Its wire bit.
    pub fn bit(self) -> u32 {
        self as u32
    }

    /// The name in CSV output and reports.
    pub fn name(self) -> &'static str {
        match self {
            LimitKind::Force => "force_limit",
            LimitKind::Speed => "speed_limit",
            LimitKind::UniversalJoint => "universal_joint_limit",
            LimitKind::SphericalJoint => "spherical_joint_limit",
            LimitKind::Collision => "limb_collision",
        }
    }

    /// The kind named `name`.
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|k| k.name() == name)
    }

    /// The unit of its value.
    pub fn unit(self) -> &'static str {
        match self {
            LimitKind::Force => "N",
            LimitKind::Speed => "m/s",
            LimitKind::UniversalJoint | LimitKind::SphericalJoint => "rad",
            LimitKind::Collision => "m",
        }
    }

    /// The kinds whose bits are set in `flags`, in check order.
    pub fn in_flags(flags: u32) -> impl Iterator<Item = LimitKind> {
        Self::ALL.into_iter().filter(move |k| flags & k.bit() != 0)
    }
}

/// One broken limit: the kind, the limb and the value.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Breach {
    /// Which limit.
    pub kind: LimitKind,
    /// 1-based limb (for a collision: the first of the pair i, i + 1).
    pub limb: u8,
    /// The value that breaks it, in [`LimitKind::unit`].
    pub value: f64,
}

/// The limits a solved sample breaks: every kind as a bit, and the first
/// breach (kinds in [`LimitKind::ALL`] order, limbs in order).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LimitCheck {
    /// [`LimitKind`] bits, 0 when the sample is within every limit.
    pub flags: u32,
    /// The first breach, if any.
    pub first: Option<Breach>,
}

impl LimitCheck {
    /// True when no limit is broken.
    pub fn is_clear(&self) -> bool {
        self.flags == 0
    }

    fn add(&mut self, kind: LimitKind, limb: usize, value: f64) {
        if self.first.is_none() {
            self.first = Some(Breach { kind, limb: (limb + 1) as u8, value });
        }
        self.flags |= kind.bit();
    }
}

/// The geometric measures of a pose that the limits bound.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PoseMeasures {
    /// Limb i's universal-joint bend (rad): the angle between u_i and n_U.
    pub universal_bend: [f64; LIMBS],
    /// Limb i's spherical-joint bend (rad): the angle between u_i and A_P n_S.
    pub spherical_bend: [f64; LIMBS],
    /// Entry i: the distance (m) between the axes of limbs i and i + 1
    /// (entry 5: limbs 6 and 1).
    pub neighbour_distance: [f64; LIMBS],
}

/// The angle (rad, in [0, pi]) between `a` and `b` (any lengths > 0), by
/// atan2(|a x b|, a . b): accurate near 0 and pi alike.
pub fn angle_between(a: &Vector3<f64>, b: &Vector3<f64>) -> f64 {
    a.cross(b).norm().atan2(a.dot(b))
}

/// The shortest distance (m) between the segments p0 p1 and q0 q1
/// (Ericson, Real-Time Collision Detection, 5.1.9).
pub fn segment_distance(p0: &Vector3<f64>, p1: &Vector3<f64>, q0: &Vector3<f64>, q1: &Vector3<f64>) -> f64 {
    let d1 = p1 - p0;
    let d2 = q1 - q0;
    let r = p0 - q0;
    let a = d1.dot(&d1);
    let e = d2.dot(&d2);
    let f = d2.dot(&r);
    let (s, t);
    if a <= f64::EPSILON && e <= f64::EPSILON {
        return r.norm();
    }
    if a <= f64::EPSILON {
        s = 0.0;
        t = (f / e).clamp(0.0, 1.0);
    } else {
        let c = d1.dot(&r);
        if e <= f64::EPSILON {
            t = 0.0;
            s = (-c / a).clamp(0.0, 1.0);
        } else {
            let b = d1.dot(&d2);
            let denom = a * e - b * b;
            let s0 = if denom > 0.0 { ((b * f - c * e) / denom).clamp(0.0, 1.0) } else { 0.0 };
            let t0 = (b * s0 + f) / e;
            if t0 < 0.0 {
                t = 0.0;
                s = (-c / a).clamp(0.0, 1.0);
            } else if t0 > 1.0 {
                t = 1.0;
                s = ((b - c) / a).clamp(0.0, 1.0);
            } else {
                t = t0;
                s = s0;
            }
        }
    }
    ((p0 + d1 * s) - (q0 + d2 * t)).norm()
}

/// The joint bends and limb distances of `model` at pose `x` (m, rad),
/// with the neutral axes of `limits` (the defaults without). Meaningful at a
/// pose the inverse kinematics accepts. Allocation-free.
pub fn measure(model: &Platform, limits: Option<&Limits>, x: &[f64; 6]) -> PoseMeasures {
    let rot = RpyTrig::new(&Vector3::new(x[3], x[4], x[5])).matrix();
    let p = Vector3::new(x[0], x[1], x[2]);
    let (nu, ns) = limits.map_or((DEFAULT_AXIS, DEFAULT_AXIS), |l| (l.universal_axis, l.spherical_axis));
    let nu = Vector3::from(nu);
    let ns = rot * Vector3::from(ns);
    let a: [Vector3<f64>; LIMBS] = std::array::from_fn(|i| *model.base_joint(i));
    let b: [Vector3<f64>; LIMBS] = std::array::from_fn(|i| p + rot * model.platform_joint(i));
    let mut m = PoseMeasures::default();
    for i in 0..LIMBS {
        let u = b[i] - a[i];
        m.universal_bend[i] = angle_between(&u, &nu);
        m.spherical_bend[i] = angle_between(&u, &ns);
        let j = (i + 1) % LIMBS;
        m.neighbour_distance[i] = segment_distance(&a[i], &b[i], &a[j], &b[j]);
    }
    m
}

/// The geometric limits (joints, collision) broken at pose `x`, added to `out`.
fn check_pose(model: &Platform, limits: &Limits, x: &[f64; 6], out: &mut LimitCheck) {
    if limits.universal_joint.is_none() && limits.spherical_joint.is_none() && limits.limb_distance.is_none() {
        return;
    }
    let m = measure(model, Some(limits), x);
    let checks = [
        (LimitKind::UniversalJoint, limits.universal_joint, &m.universal_bend),
        (LimitKind::SphericalJoint, limits.spherical_joint, &m.spherical_bend),
    ];
    for (kind, max, values) in checks {
        if let Some(max) = max {
            for (i, &v) in values.iter().enumerate() {
                if v > max {
                    out.add(kind, i, v);
                }
            }
        }
    }
    if let Some(min) = limits.limb_distance {
        for (i, &v) in m.neighbour_distance.iter().enumerate() {
            if v < min {
                out.add(LimitKind::Collision, i, v);
            }
        }
    }
}

/// The geometric limits (joint bends, limb distance) that pose `x` (m,
/// rad) breaks on `model`: the limits that no timing changes (none when the
/// model has no `[limits]`). Allocation-free.
pub fn check_geometry(model: &Platform, x: &[f64; 6]) -> LimitCheck {
    let mut out = LimitCheck::default();
    if let Some(limits) = model.limits() {
        check_pose(model, limits, x, &mut out);
    }
    out
}

/// The limits that the solved sample at pose `x` (m, rad) with solution
/// `sol` breaks on `model` (none when the model has no `[limits]`).
/// Allocation-free.
pub fn check(model: &Platform, x: &[f64; 6], sol: &Solution) -> LimitCheck {
    let mut out = LimitCheck::default();
    let Some(limits) = model.limits() else { return out };
    if let Some([lo, hi]) = limits.force {
        for (i, &tau) in sol.tau.iter().enumerate() {
            if !(lo..=hi).contains(&tau) {
                out.add(LimitKind::Force, i, tau);
            }
        }
    }
    if let Some(max) = limits.speed {
        for (i, &v) in sol.d_dot.iter().enumerate() {
            if v.abs() > max {
                out.add(LimitKind::Speed, i, v);
            }
        }
    }
    check_pose(model, limits, x, &mut out);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn segment_distance_of_known_pairs() {
        let v = |x, y, z| Vector3::new(x, y, z);
        // Crossing at right angles, 1 apart in z.
        assert_eq!(segment_distance(&v(-1., 0., 0.), &v(1., 0., 0.), &v(0., -1., 1.), &v(0., 1., 1.)), 1.0);
        // Parallel, overlapping: 2 apart.
        assert_eq!(segment_distance(&v(0., 0., 0.), &v(1., 0., 0.), &v(0.5, 2., 0.), &v(3., 2., 0.)), 2.0);
        // Collinear, end to end with a gap of 1.
        assert_eq!(segment_distance(&v(0., 0., 0.), &v(1., 0., 0.), &v(2., 0., 0.), &v(3., 0., 0.)), 1.0);
        // Skew, closest points at the ends: (1,0,0) to (1,1,0)-ish.
        let d = segment_distance(&v(0., 0., 0.), &v(1., 0., 0.), &v(2., 1., 0.), &v(2., 3., 0.));
        assert_eq!(d, 2f64.sqrt());
    }

    #[test]
    fn angles_between_axes() {
        let z = Vector3::z();
        assert_eq!(angle_between(&z, &z), 0.0);
        assert_eq!(angle_between(&Vector3::new(1.0, 0.0, 1.0), &z), std::f64::consts::FRAC_PI_4);
        assert_eq!(angle_between(&-z, &z), std::f64::consts::PI);
    }

    #[test]
    fn kinds_have_distinct_bits_and_names() {
        let mut all = 0;
        for k in LimitKind::ALL {
            assert_eq!(all & k.bit(), 0);
            all |= k.bit();
            assert_eq!(LimitKind::from_name(k.name()), Some(k));
        }
        assert_eq!(LimitKind::in_flags(all).count(), LimitKind::ALL.len());
    }
}
