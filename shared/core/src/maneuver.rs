//! Vehicle motion, the input of motion cueing ([`crate::cueing`]): one
//! [`VehicleSample`] per instant (the specific force at the driver's head and
//! the vehicle's angular velocity, both in the vehicle frame), the
//! vehicle-motion CSV `t,fx,fy,fz,wx,wy,wz` (read by [`crate::csv_columns`],
//! the one CSV reader) and the built-in maneuvers of `sgp cue --maneuver`.
//!
//! Frames and signs (`docs/platforms.md` "Conventions", `docs/cueing.md`): the vehicle
//! frame has x forward, y left, z up. The specific force is f = a - g_vec,
//! the acceleration of the head minus gravity (g_vec = -g e_z), so a vehicle
//! at rest reads f = [0, 0, +g]; braking gives fx < 0, a left turn fy > 0.
//! Angular velocity w (rad/s) is positive counter-clockwise about each axis
//! (a left turn has wz > 0).
//!
//! Every maneuver is generated from the constants documented on
//! [`Maneuver`]; the shapes are raised-cosine ramps (continuous in value and
//! slope) so that nothing but the cueing itself makes a jump.

use std::f64::consts::PI;
use std::path::Path;

use crate::csv_columns::{load_columns, read_columns, ColumnError, ColumnSpec, Table};

/// The columns of a vehicle-motion CSV, in order.
pub const VEHICLE_COLUMNS: [&str; 7] = ["t", "fx", "fy", "fz", "wx", "wy", "wz"];

const VEHICLE_SPEC: ColumnSpec = ColumnSpec { required: &VEHICLE_COLUMNS, optional: &[] };

/// Relative tolerance of a uniform time column: every step within
/// this * dt of the first step dt.
pub const UNIFORM_T_TOLERANCE: f64 = 1e-6;

/// The vehicle's motion at one instant, vehicle frame (x forward, y left, z up).
/// In C: `sgp_vehicle_sample` (`#[repr(C)]`; client/ffi/cbindgen.toml;
/// docs/cueing.md).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct VehicleSample {
    /// Time (s): each sample the cueing time step after the previous one.
    pub t: f64,
    /// Specific force at the driver's head, f = a - g_vec (m/s^2): [0, 0, +g] at rest.
    pub f: [f64; 3],
    /// Angular velocity (rad/s), vehicle frame.
    pub w: [f64; 3],
}

impl VehicleSample {
    /// The vehicle at rest at time `t` under gravity `g` (m/s^2).
    pub fn at_rest(t: f64, g: f64) -> Self {
        Self { t, f: [0.0, 0.0, g], w: [0.0; 3] }
    }

    /// The index (0..7, in [`VEHICLE_COLUMNS`] order) of the first NaN or
    /// infinite value, if any.
    pub fn first_non_finite(&self) -> Option<usize> {
        [self.t, self.f[0], self.f[1], self.f[2], self.w[0], self.w[1], self.w[2]].iter().position(|v| !v.is_finite())
    }
}

/// Why a vehicle-motion table is not valid input. Every variant names the
/// file; those about a row name its physical line and the column.
#[derive(Debug, thiserror::Error)]
pub enum VehicleError {
    /// The CSV itself (columns, numbers): see [`ColumnError`].
    #[error(transparent)]
    Csv(#[from] ColumnError),
    /// A value is NaN or infinite.
    #[error("{path}:{line}: `{column}` is not a finite number")]
    NonFinite {
        /// File path.
        path: String,
        /// 1-based line.
        line: u64,
        /// The column.
        column: &'static str,
    },
    /// Fewer than two rows: no time step.
    #[error("{path}: at least two rows are needed (the time step is their difference)")]
    TooShort {
        /// File path.
        path: String,
    },
    /// t does not increase.
    #[error("{path}:{line}: t = {t} does not increase (the row before has t = {previous})")]
    NotIncreasing {
        /// File path.
        path: String,
        /// 1-based line.
        line: u64,
        /// This row's t (s).
        t: f64,
        /// The previous row's t (s).
        previous: f64,
    },
    /// t is not uniform.
    #[error("{path}:{line}: the time step {step} s differs from the first, {dt} s (t must be uniform)")]
    NonUniform {
        /// File path.
        path: String,
        /// 1-based line.
        line: u64,
        /// This row's step (s).
        step: f64,
        /// The first step (s).
        dt: f64,
    },
}

/// A uniform vehicle-motion table: the samples and their time step.
#[derive(Debug, Clone, PartialEq)]
pub struct VehicleMotion {
    /// The samples, t increasing by `dt`.
    pub samples: Vec<VehicleSample>,
    /// The time step (s).
    pub dt: f64,
}

fn from_table(table: Table, origin: &str) -> Result<VehicleMotion, VehicleError> {
    let path = || origin.to_string();
    let mut samples = Vec::with_capacity(table.rows.len());
    let mut lines = Vec::with_capacity(table.rows.len());
    for (line, v) in &table.rows {
        let s = VehicleSample { t: v[0], f: [v[1], v[2], v[3]], w: [v[4], v[5], v[6]] };
        if let Some(k) = s.first_non_finite() {
            return Err(VehicleError::NonFinite { path: path(), line: *line, column: VEHICLE_COLUMNS[k] });
        }
        samples.push(s);
        lines.push(*line);
    }
    if samples.len() < 2 {
        return Err(VehicleError::TooShort { path: path() });
    }
    let dt = samples[1].t - samples[0].t;
    for k in 1..samples.len() {
        let (t, previous) = (samples[k].t, samples[k - 1].t);
        if t <= previous {
            return Err(VehicleError::NotIncreasing { path: path(), line: lines[k], t, previous });
        }
        let step = t - previous;
        if (step - dt).abs() > UNIFORM_T_TOLERANCE * dt {
            return Err(VehicleError::NonUniform { path: path(), line: lines[k], step, dt });
        }
    }
    Ok(VehicleMotion { samples, dt })
}

/// Reads a vehicle-motion CSV (`t,fx,fy,fz,wx,wy,wz` by name; other columns
/// are ignored) from any reader; `origin` names it in errors.
pub fn read_vehicle<R: std::io::Read>(reader: R, origin: &str) -> Result<VehicleMotion, VehicleError> {
    from_table(read_columns(reader, origin, &VEHICLE_SPEC)?, origin)
}

/// Reads a vehicle-motion CSV file.
pub fn load_vehicle(path: &Path) -> Result<VehicleMotion, VehicleError> {
    from_table(load_columns(path, &VEHICLE_SPEC)?, &path.display().to_string())
}

/// Writes vehicle samples as a vehicle-motion CSV (full precision).
pub fn write_vehicle<W: std::io::Write>(mut w: W, samples: &[VehicleSample]) -> std::io::Result<()> {
    writeln!(w, "{}", VEHICLE_COLUMNS.join(","))?;
    for s in samples {
        writeln!(w, "{:?},{:?},{:?},{:?},{:?},{:?},{:?}", s.t, s.f[0], s.f[1], s.f[2], s.w[0], s.w[1], s.w[2])?;
    }
    Ok(())
}

/// A built-in maneuver. Each starts at rest (f = [0, 0, g], w = 0) and
/// ends at rest but `acceleration`, which is sustained to its end,
/// and is made of raised-cosine ramps R(t; t0, T) = 0 before t0,
/// (1 - cos(pi (t - t0) / T)) / 2 during [t0, t0 + T], 1 after.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Maneuver {
    /// Braking: fx = -4 m/s^2 (R(t; 1, 0.5) - R(t; 5, 0.5)), 10 s.
    Braking,
    /// Lateral slalom: fy = 3 m/s^2 sin(2 pi 0.5 Hz (t - 1)) for t in [1, 9], wz = fy / 15 m/s, 10 s.
    Slalom,
    /// Lane change: fy = 3 m/s^2 sin(2 pi (t - 1) / 3 s) for t in [1, 4], wz = fy / 20 m/s, 8 s.
    LaneChange,
    /// Sustained acceleration: fx = 2 m/s^2 R(t; 1, 1), 12 s.
    Acceleration,
    /// Multi-sine: fx = E(t) sum_i a_i sin(2 pi f_i t + i), fy the same with phases i + 0.5 (rad),
    /// f = [0.1, 0.2, 0.5, 1, 2] Hz, a = [1, 0.8, 0.6, 0.4, 0.2] m/s^2,
    /// E(t) = R(t; 0, 2) - R(t; 18, 2), 20 s.
    Multisine,
    /// Yaw turn: wz = 0.3 rad/s (R(t; 1, 1) - R(t; 6, 1)), fy = 10 m/s wz, 10 s.
    YawTurn,
    /// Heave bumps: fz = g + 3 m/s^2 sin^2(pi (t - k) / 0.25 s) for t in [k, k + 0.25], k = 1..8, 10 s.
    HeaveBumps,
}

/// Raised-cosine ramp from 0 at t0 to 1 at t0 + len.
fn ramp(t: f64, t0: f64, len: f64) -> f64 {
    if t <= t0 {
        0.0
    } else if t >= t0 + len {
        1.0
    } else {
        0.5 * (1.0 - (PI * (t - t0) / len).cos())
    }
}

/// cbindgen:ignore
impl Maneuver {
    /// Every maneuver, in report order.
    pub const ALL: [Maneuver; 7] = [
        Maneuver::Braking,
        Maneuver::Slalom,
        Maneuver::LaneChange,
        Maneuver::Acceleration,
        Maneuver::Multisine,
        Maneuver::YawTurn,
        Maneuver::HeaveBumps,
    ];

    /// The name of `--maneuver`.
    pub fn name(self) -> &'static str {
        match self {
            Maneuver::Braking => "braking",
            Maneuver::Slalom => "slalom",
            Maneuver::LaneChange => "lane_change",
            Maneuver::Acceleration => "acceleration",
            Maneuver::Multisine => "multisine",
            Maneuver::YawTurn => "yaw_turn",
            Maneuver::HeaveBumps => "heave_bumps",
        }
    }

    /// The maneuver called `name`.
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|m| m.name() == name)
    }

    /// Every name, comma separated (for error messages).
    pub fn names() -> String {
        Self::ALL.map(Maneuver::name).join(", ")
    }

    /// Its duration (s).
    pub fn duration(self) -> f64 {
        match self {
            Maneuver::Braking | Maneuver::Slalom | Maneuver::YawTurn | Maneuver::HeaveBumps => 10.0,
            Maneuver::LaneChange => 8.0,
            Maneuver::Acceleration => 12.0,
            Maneuver::Multisine => 20.0,
        }
    }

    /// The vehicle's motion at time `t` (s) under gravity `g` (m/s^2).
    pub fn at(self, t: f64, g: f64) -> VehicleSample {
        let mut s = VehicleSample::at_rest(t, g);
        match self {
            Maneuver::Braking => s.f[0] = -4.0 * (ramp(t, 1.0, 0.5) - ramp(t, 5.0, 0.5)),
            Maneuver::Slalom => {
                if (1.0..=9.0).contains(&t) {
                    s.f[1] = 3.0 * (2.0 * PI * 0.5 * (t - 1.0)).sin();
                    s.w[2] = s.f[1] / 15.0;
                }
            }
            Maneuver::LaneChange => {
                if (1.0..=4.0).contains(&t) {
                    s.f[1] = 3.0 * (2.0 * PI * (t - 1.0) / 3.0).sin();
                    s.w[2] = s.f[1] / 20.0;
                }
            }
            Maneuver::Acceleration => s.f[0] = 2.0 * ramp(t, 1.0, 1.0),
            Maneuver::Multisine => {
                const F: [f64; 5] = [0.1, 0.2, 0.5, 1.0, 2.0];
                const A: [f64; 5] = [1.0, 0.8, 0.6, 0.4, 0.2];
                let e = ramp(t, 0.0, 2.0) - ramp(t, 18.0, 2.0);
                for i in 0..5 {
                    let arg = 2.0 * PI * F[i] * t + i as f64;
                    s.f[0] += e * A[i] * arg.sin();
                    s.f[1] += e * A[i] * (arg + 0.5).sin();
                }
            }
            Maneuver::YawTurn => {
                s.w[2] = 0.3 * (ramp(t, 1.0, 1.0) - ramp(t, 6.0, 1.0));
                s.f[1] = 10.0 * s.w[2];
            }
            Maneuver::HeaveBumps => {
                for k in 1..=8 {
                    let tau = t - k as f64;
                    if (0.0..=0.25).contains(&tau) {
                        s.f[2] += 3.0 * (PI * tau / 0.25).sin().powi(2);
                    }
                }
            }
        }
        s
    }

    /// The maneuver sampled every `dt` seconds from t = 0 to its duration.
    pub fn samples(self, g: f64, dt: f64) -> VehicleMotion {
        let n = (self.duration() / dt).round() as usize + 1;
        VehicleMotion { samples: (0..n).map(|k| self.at(k as f64 * dt, g)).collect(), dt }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_maneuver_starts_at_rest_and_all_but_one_end_there() {
        for m in Maneuver::ALL {
            assert_eq!(Maneuver::from_name(m.name()), Some(m));
            let v = m.samples(9.81, 0.01);
            assert_eq!(v.samples.last().unwrap().t, m.duration());
            let ends = if m == Maneuver::Acceleration {
                vec![v.samples[0]]
            } else {
                vec![v.samples[0], *v.samples.last().unwrap()]
            };
            for s in ends {
                for (got, want) in s.f.iter().chain(&s.w).zip([0.0, 0.0, 9.81, 0.0, 0.0, 0.0]) {
                    assert!((got - want).abs() < 1e-12, "{}: {s:?}", m.name());
                }
            }
        }
        assert_eq!(Maneuver::from_name("drift"), None);
    }

    #[test]
    fn ramps_are_continuous() {
        assert_eq!(ramp(1.0, 1.0, 0.5), 0.0);
        assert!((ramp(1.25, 1.0, 0.5) - 0.5).abs() < 1e-15);
        assert_eq!(ramp(1.5, 1.0, 0.5), 1.0);
    }
}
