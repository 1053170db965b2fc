//! Platform trajectories: one [`Sample`] per instant (pose, velocity,
//! acceleration), the paper's seven built-in cases with exact analytic
//! derivatives, and trajectory CSV files in the reference format.

use std::f64::consts::PI;
use std::path::Path;

use crate::csv_columns::RowError;

/// Coordinates of a sample, in CSV column order after `t`.
pub const POSE_NAMES: [&str; 6] = ["x", "y", "z", "phi_x", "phi_y", "phi_z"];

/// The trajectory CSV header (reference format).
pub const TRAJECTORY_HEADER: [&str; 19] = [
    "t", "x", "y", "z", "phi_x", "phi_y", "phi_z", "vx", "vy", "vz", "dphi_x", "dphi_y", "dphi_z", "ax", "ay", "az",
    "ddphi_x", "ddphi_y", "ddphi_z",
];

/// The desired motion of the platform at one instant.
/// x = [x_P, y_P, z_P (m), phi_x, phi_y, phi_z (rad, A_P = Rz Ry Rx)];
/// xd, xdd: their first and second time derivatives (m/s, rad/s; m/s^2, rad/s^2).
/// In C: `sgp_motion_sample` (`#[repr(C)]`; client/ffi/cbindgen.toml).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Sample {
    /// Time (s).
    pub t: f64,
    /// Pose.
    pub x: [f64; 6],
    /// Velocity: d/dt of the pose (the angle entries are RPY rates, not angular velocity).
    pub xd: [f64; 6],
    /// Acceleration: d^2/dt^2 of the pose.
    pub xdd: [f64; 6],
}

impl Sample {
    /// A sample at rest at pose `x`.
    pub fn at_rest(t: f64, x: [f64; 6]) -> Self {
        Self { t, x, xd: [0.0; 6], xdd: [0.0; 6] }
    }

    /// The 19 numbers in CSV column order.
    pub fn to_row(&self) -> [f64; 19] {
        let mut row = [0.0; 19];
        row[0] = self.t;
        row[1..7].copy_from_slice(&self.x);
        row[7..13].copy_from_slice(&self.xd);
        row[13..19].copy_from_slice(&self.xdd);
        row
    }

    /// A sample from 19 numbers in CSV column order.
    pub fn from_row(row: &[f64; 19]) -> Self {
        let mut s = Sample { t: row[0], ..Default::default() };
        s.x.copy_from_slice(&row[1..7]);
        s.xd.copy_from_slice(&row[7..13]);
        s.xdd.copy_from_slice(&row[13..19]);
        s
    }

    /// Whether `other` has this sample's x, x', x'' to the bit (t aside:
    /// the solve does not read it): the same solution, signed zeros and
    /// NaNs included, where `==` would take -0 for 0.
    pub fn same_motion_bits(&self, other: &Sample) -> bool {
        let bits = |s: &Sample| (s.x.map(f64::to_bits), s.xd.map(f64::to_bits), s.xdd.map(f64::to_bits));
        bits(self) == bits(other)
    }
}

/// One coordinate moving as offset + a_sin sin(w t) + a_cos cos(w t) + ramp w t.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Harmonic {
    /// Constant part (m or rad).
    pub offset: f64,
    /// Amplitude of sin(w t).
    pub a_sin: f64,
    /// Amplitude of cos(w t).
    pub a_cos: f64,
    /// Coefficient of w t (a ramp).
    pub ramp: f64,
    /// Angular frequency w (rad/s).
    pub omega: f64,
}

impl Harmonic {
    /// A coordinate that stays at `v`.
    pub const fn constant(v: f64) -> Self {
        Self { offset: v, a_sin: 0.0, a_cos: 0.0, ramp: 0.0, omega: 0.0 }
    }

    /// Value, first and second derivative at time t.
    pub fn eval(&self, t: f64) -> (f64, f64, f64) {
        let w = self.omega;
        let (s, c) = (w * t).sin_cos();
        (
            self.offset + self.a_sin * s + self.a_cos * c + self.ramp * w * t,
            w * (self.a_sin * c - self.a_cos * s + self.ramp),
            -w * w * (self.a_sin * s + self.a_cos * c),
        )
    }
}

/// A trajectory whose six coordinates are [`Harmonic`]s: exact derivatives at any t.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HarmonicTrajectory {
    /// The six coordinates, in pose order.
    pub axes: [Harmonic; 6],
}

impl HarmonicTrajectory {
    /// The sample at time t (s).
    pub fn sample(&self, t: f64) -> Sample {
        let mut s = Sample { t, ..Default::default() };
        for (k, h) in self.axes.iter().enumerate() {
            (s.x[k], s.xd[k], s.xdd[k]) = h.eval(t);
        }
        s
    }
}

/// omega of the paper's Table 1 (rad/s).
pub const CASE_OMEGA: f64 = 3.0;
/// Duration of each case: one period, t in [0, 2 pi / omega] (s).
pub const CASE_DURATION: f64 = 2.0 * PI / CASE_OMEGA;
/// Samples per case in the reference data (and the default of `sgp solve`).
pub const CASE_SAMPLES: usize = 201;

/// The paper's seven trajectories (Table 1), 1-based.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Case(u8);

impl Case {
    /// All seven cases.
    pub fn all() -> impl Iterator<Item = Case> {
        (1..=7).map(Case)
    }

    /// Case `n` (1..=7).
    pub fn new(n: u8) -> Option<Case> {
        (1..=7).contains(&n).then_some(Case(n))
    }

    /// Its number, 1..=7.
    pub fn number(self) -> u8 {
        self.0
    }

    /// Its title in Table 1.
    pub fn title(self) -> &'static str {
        match self.0 {
            1 => "linear motion",
            2 => "rotation about the z0 axis",
            3 => "a circle parallel to the plane Oxy",
            4 => "a circle parallel to the plane Oxz",
            5 => "a circle parallel to the plane Oyz",
            6 => "an ellipse",
            _ => "a part of a spiral",
        }
    }

    /// The case as a harmonic trajectory (omega = 3 rad/s).
    pub fn trajectory(self) -> HarmonicTrajectory {
        let w = CASE_OMEGA;
        let c = Harmonic::constant;
        let h = |offset, a_sin, a_cos, ramp| Harmonic { offset, a_sin, a_cos, ramp, omega: w };
        let zero = c(0.0);
        let axes = match self.0 {
            1 => [h(-1.5, 0.2, 0.0, 0.0), h(0.0, 0.2, 0.0, 0.0), h(1.0, 0.2, 0.0, 0.0), zero, zero, zero],
            2 => [c(-1.5), c(0.0), c(1.0), zero, zero, h(0.0, 0.35, 0.0, 0.0)],
            3 => [h(-1.5, 0.2, 0.0, 0.0), h(0.2, 0.0, -0.2, 0.0), c(1.0), zero, zero, zero],
            4 => [h(-1.5, 0.2, 0.0, 0.0), c(0.0), h(0.8, 0.0, 0.2, 0.0), zero, zero, zero],
            5 => [c(-1.5), h(0.0, 0.2, 0.0, 0.0), h(0.8, 0.0, 0.2, 0.0), zero, zero, zero],
            6 => [h(-1.5, 0.2, 0.0, 0.0), h(0.2, 0.0, -0.2, 0.0), h(0.8, 0.0, 0.2, 0.0), zero, zero, zero],
            _ => [h(-1.5, 0.2, 0.0, 0.0), h(0.2, 0.0, -0.2, 0.0), h(1.0, 0.0, 0.0, 0.2), zero, zero, zero],
        };
        HarmonicTrajectory { axes }
    }

    /// `n` samples evenly spaced over [0, 2 pi / omega], both ends included.
    pub fn samples(self, n: usize) -> Vec<Sample> {
        self.sample_iter(n).collect()
    }

    /// [`Case::samples`] one at a time, computed as they are taken
    /// (constant memory, whatever `n`).
    pub fn sample_iter(self, n: usize) -> impl Iterator<Item = Sample> {
        let traj = self.trajectory();
        let step = if n > 1 { CASE_DURATION / (n - 1) as f64 } else { 0.0 };
        (0..n).map(move |k| traj.sample(k as f64 * step))
    }
}

/// Why a trajectory CSV could not be read. Every variant names the file and
/// the 1-based line; field errors name the column.
#[derive(Debug, thiserror::Error)]
pub enum TrajectoryError {
    /// The file could not be opened or read.
    #[error("{path}: cannot read: {source}")]
    Read {
        /// File path.
        path: String,
        /// The operating system's reason.
        source: std::io::Error,
    },
    /// The file has no header line.
    #[error("{path}:1: empty file: expected the header `{}`", TRAJECTORY_HEADER.join(","))]
    Empty {
        /// File path.
        path: String,
    },
    /// The header is not the reference header.
    #[error("{path}:1: column {column} is `{found}`, expected `{expected}` (header must be `{}`)", TRAJECTORY_HEADER.join(","))]
    Header {
        /// File path.
        path: String,
        /// 1-based column.
        column: usize,
        /// What the header has there (empty when missing).
        found: String,
        /// What it should have.
        expected: &'static str,
    },
    /// A row's field count (the header's: 19, or more with extra columns
    /// after them) or a field.
    #[error(transparent)]
    Row(#[from] RowError),
    /// The text is not a CSV of numbers (invalid UTF-8).
    #[error("{path}:{line}: malformed CSV: {message}")]
    Malformed {
        /// File path.
        path: String,
        /// 1-based line.
        line: u64,
        /// What the CSV reader said.
        message: String,
    },
    /// The file has a header but no samples.
    #[error("{path}: no samples after the header")]
    NoSamples {
        /// File path.
        path: String,
    },
}

/// Reads a trajectory in the reference CSV format from any reader (the 19
/// columns first; columns after them are allowed and not read). `origin`
/// names it in errors, which give the physical line (1-based; blank lines
/// and CRLF endings count as they stand in the file). Non-finite numbers
/// (`nan`, `inf`) are read as such: the solver gives those samples a status
/// rather than the reader refusing the file. Fields are plain numbers (the
/// reference format has no quoting).
pub fn read_trajectory<R: std::io::Read>(reader: R, origin: &str) -> Result<Vec<Sample>, TrajectoryError> {
    use crate::csv_columns::{number, CsvLines, LineError};
    let path = || origin.to_string();
    let mut lines = CsvLines::new(reader);
    let mut next_line = || match lines.next_line() {
        Ok(l) => Ok(l),
        Err(LineError::InvalidUtf8(line)) => {
            Err(TrajectoryError::Malformed { path: path(), line, message: "invalid UTF-8".into() })
        }
        Err(LineError::Io(source)) => Err(TrajectoryError::Read { path: path(), source }),
    };
    let Some((_, header)) = next_line()? else {
        return Err(TrajectoryError::Empty { path: path() });
    };
    let fields: Vec<&str> = header.split(',').map(str::trim).collect();
    for (i, expected) in TRAJECTORY_HEADER.iter().enumerate() {
        let found = fields.get(i).copied().unwrap_or("");
        if found != *expected {
            return Err(TrajectoryError::Header { path: path(), column: i + 1, found: found.to_string(), expected });
        }
    }
    // Columns after the 19 (a retimed trajectory's `binding`, say) are
    // carried by every row and not read.
    let width = fields.len();
    let mut samples = Vec::new();
    let mut row = [0.0; 19];
    while let Some((line, text)) = next_line()? {
        if text.trim().is_empty() {
            continue;
        }
        let mut count = 0;
        for (k, field) in text.split(',').enumerate() {
            count += 1;
            if k >= 19 {
                continue;
            }
            row[k] = number(field.trim(), path, line, TRAJECTORY_HEADER[k])?;
        }
        if count != width {
            return Err(RowError::FieldCount { path: path(), line, expected: width, found: count }.into());
        }
        samples.push(Sample::from_row(&row));
    }
    if samples.is_empty() {
        return Err(TrajectoryError::NoSamples { path: path() });
    }
    Ok(samples)
}

/// Reads a trajectory CSV file.
pub fn load_trajectory(path: &Path) -> Result<Vec<Sample>, TrajectoryError> {
    let origin = path.display().to_string();
    let file = std::fs::File::open(path).map_err(|source| TrajectoryError::Read { path: origin.clone(), source })?;
    read_trajectory(std::io::BufReader::new(file), &origin)
}

/// Writes samples as a trajectory CSV (full precision).
pub fn write_trajectory<W: std::io::Write>(mut w: W, samples: &[Sample]) -> std::io::Result<()> {
    writeln!(w, "{}", TRAJECTORY_HEADER.join(","))?;
    for s in samples {
        let row = s.to_row();
        for (k, v) in row.iter().enumerate() {
            if k > 0 {
                w.write_all(b",")?;
            }
            write!(w, "{v:?}")?;
        }
        w.write_all(b"\n")?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn harmonic_derivatives_match_finite_differences() {
        let h = Harmonic { offset: 0.3, a_sin: 0.2, a_cos: -0.1, ramp: 0.05, omega: 3.0 };
        let (t, e) = (0.7, 1e-5);
        let (_, v, a) = h.eval(t);
        let fd_v = (h.eval(t + e).0 - h.eval(t - e).0) / (2.0 * e);
        let fd_a = (h.eval(t + e).1 - h.eval(t - e).1) / (2.0 * e);
        assert!((v - fd_v).abs() < 1e-9 && (a - fd_a).abs() < 1e-9);
    }

    #[test]
    fn csv_round_trips() {
        let samples = Case::new(7).unwrap().samples(5);
        let mut buf = Vec::new();
        write_trajectory(&mut buf, &samples).unwrap();
        let back = read_trajectory(&buf[..], "mem").unwrap();
        assert_eq!(back, samples);
    }

    #[test]
    fn errors_name_the_physical_line_with_blank_lines_and_crlf() {
        let good = ["0"; 19].join(",");
        let mut bad = vec!["0"; 19];
        bad[2] = "y?";
        for eol in ["\n", "\r\n"] {
            let text =
                [TRAJECTORY_HEADER.join(","), good.clone(), String::new(), good.clone(), bad.join(",")].join(eol) + eol;
            let e = read_trajectory(text.as_bytes(), "f.csv").unwrap_err();
            assert!(
                matches!(e, TrajectoryError::Row(RowError::NotANumber { line: 5, field: "y", .. })),
                "{eol:?}: {e}"
            );
        }
    }

    #[test]
    fn columns_after_the_nineteen_are_ignored() {
        let samples = Case::new(2).unwrap().samples(3);
        let mut buf = Vec::new();
        write_trajectory(&mut buf, &samples).unwrap();
        let text = String::from_utf8(buf).unwrap();
        let wider: String =
            text.lines().enumerate().map(|(i, l)| format!("{l},{}\n", if i == 0 { "status" } else { "ok" })).collect();
        assert_eq!(read_trajectory(wider.as_bytes(), "mem").unwrap(), samples);
        let short = wider.replacen(",ok\n", "\n", 1);
        let e = read_trajectory(short.as_bytes(), "f.csv").unwrap_err();
        assert!(
            matches!(e, TrajectoryError::Row(RowError::FieldCount { line: 2, expected: 20, found: 19, .. })),
            "{e}"
        );
    }

    #[test]
    fn csv_errors_name_line_and_field() {
        let mut text = TRAJECTORY_HEADER.join(",") + "\n";
        text += &["0"; 19].join(",");
        text += "\n";
        let mut bad = vec!["0"; 19];
        bad[5] = "abc";
        text += &bad.join(",");
        text += "\n";
        let e = read_trajectory(text.as_bytes(), "f.csv").unwrap_err();
        assert!(matches!(e, TrajectoryError::Row(RowError::NotANumber { line: 3, field: "phi_y", .. })), "{e}");
        assert_eq!(e.to_string(), "f.csv:3: field `phi_y` = `abc` is not a number");
    }
}
