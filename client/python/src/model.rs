//! `sgp.Platform`: a validated platform model (`sgp_core::Platform`),
//! immutable, shared by every thread, and the workspaces its batches
//! reuse (made on first use, kept in pools, so that a call allocates no
//! workspace after the first).

use std::sync::Mutex;

use pyo3::prelude::*;
use pyo3::types::PyDict;
use sgp_core::forward_dynamics::FdWorkspace;
use sgp_core::forward_kinematics::FkWorkspace;
use sgp_core::platform_file::{load_platform, load_platform_file, parse_platform, preset, PlatformError, PRESETS};
use sgp_core::{Platform, Workspace};

use crate::errors::Error;

/// Workspaces of one kind, taken by a batch (or by one thread of it) and
/// given back after: as many as were ever used at once.
#[derive(Debug)]
pub struct Pool<T>(Mutex<Vec<T>>);

impl<T> Default for Pool<T> {
    fn default() -> Self {
        Self(Mutex::new(Vec::new()))
    }
}

impl<T> Pool<T> {
    /// Runs `f` on a workspace of the pool (a new one from `make` when
    /// every one is in use) and gives it back.
    pub fn with<R>(&self, make: impl FnOnce() -> T, f: impl FnOnce(&mut T) -> R) -> R {
        // A poisoned lock only means that a thread panicked while it held
        // it, which the two lines below never do: the list is intact.
        let taken = self.0.lock().unwrap_or_else(|e| e.into_inner()).pop();
        let mut ws = taken.unwrap_or_else(make);
        let r = f(&mut ws);
        self.0.lock().unwrap_or_else(|e| e.into_inner()).push(ws);
        r
    }
}

/// The workspaces of every kind of batch.
#[derive(Debug, Default)]
pub struct Pools {
    /// `inverse`, `limits.check`: the window solver.
    pub window: Pool<Box<crate::inverse::Window>>,
    /// `workspace.classify`: single solves.
    pub single: Pool<Workspace>,
    /// `forward`.
    pub fd: Pool<FdWorkspace>,
    /// `fk`.
    pub fk: Pool<FkWorkspace>,
}

/// A validated Stewart-Gough platform: from a preset (`Platform.preset`),
/// a TOML file (`Platform.from_toml`) or TOML text (`Platform.parse`).
/// Immutable; any number of threads may use one at once.
#[pyclass(name = "Platform", module = "sgp._sgp", frozen)]
#[derive(Debug)]
pub struct PyPlatform {
    /// The model.
    pub model: Platform,
    /// Its content hash, 64 hex digits.
    hash: String,
    /// The workspaces of its batches.
    pub pools: Pools,
}

impl PyPlatform {
    fn new(loaded: Result<Platform, PlatformError>) -> PyResult<Self> {
        let model = loaded.map_err(Error::Platform)?;
        Ok(Self { hash: model.content_hash().to_string(), model, pools: Pools::default() })
    }
}

#[pymethods]
impl PyPlatform {
    /// The built-in platform `name` (`tsai2000`, the paper's); another name
    /// raises `sgp.UnknownPlatform`.
    #[staticmethod]
    fn preset(name: &str) -> PyResult<Self> {
        Self::new(preset(name).ok_or_else(|| PlatformError::UnknownPreset {
            name: name.to_string(),
            known: PRESETS.iter().map(|(n, _)| *n).collect::<Vec<_>>().join(", "),
        }))
    }

    /// Reads and validates the platform TOML file at `path` (str or
    /// os.PathLike); a bad file raises the `sgp.PlatformError` of its kind,
    /// naming the file, the line and the key.
    #[staticmethod]
    fn from_toml(path: std::path::PathBuf) -> PyResult<Self> {
        Self::new(load_platform_file(&path))
    }

    /// Parses and validates TOML text; `origin` names it in messages.
    #[staticmethod]
    #[pyo3(signature = (text, origin = "<string>"))]
    fn parse(text: &str, origin: &str) -> PyResult<Self> {
        Self::new(parse_platform(text, origin))
    }

    /// As the command line's `--platform`: a preset name or a TOML file.
    #[staticmethod]
    fn load(arg: &str) -> PyResult<Self> {
        Self::new(load_platform(arg))
    }

    /// The platform's name.
    #[getter]
    fn name(&self) -> &str {
        self.model.name()
    }

    /// The content hash (64 hex digits): what `sgp platform` prints, what
    /// `sgpd` serves, and what `sgp.Client(require_platform=...)` takes.
    #[getter]
    fn hash(&self) -> &str {
        &self.hash
    }

    /// The limb stroke (d_min, d_max) in m, or None.
    #[getter]
    fn stroke(&self) -> Option<(f64, f64)> {
        self.model.stroke().map(|s| (s.min, s.max))
    }

    /// The home pose (x, y, z (m), phi_x, phi_y, phi_z (rad)), or None.
    #[getter]
    fn home(&self) -> Option<[f64; 6]> {
        self.model.home()
    }

    /// The what-if payload of `simulate` (kg; 0 without `[payload]`).
    #[getter]
    fn payload_mass(&self) -> f64 {
        self.model.payload_mass()
    }

    /// The validated design limits (`[limits]`) as a dict, or None:
    /// `force` (min, max) N, `speed` m/s, `universal_joint` and
    /// `spherical_joint` rad, `limb_distance` m (each None when not
    /// limited), `universal_axis` (world frame) and `spherical_axis`
    /// (platform frame), unit vectors.
    #[getter]
    fn limits<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyDict>>> {
        let Some(l) = self.model.limits() else { return Ok(None) };
        Ok(Some(
            fields_dict!(py, l; force, speed, universal_joint, spherical_joint, limb_distance, universal_axis, spherical_axis),
        ))
    }

    /// The model's parameters as the tables of its TOML file (a dict:
    /// `name`, `gravity`, `platform` {`mass`, `inertia`}, `limb`
    /// {`cylinder_mass`, `cylinder_com`, `cylinder_inertia`, `piston_mass`,
    /// `piston_com`, `piston_inertia`, and `stroke` when set}, `joints`
    /// {`base`, `platform`}, and `home` {`pose`}, `payload` {`mass`},
    /// `limits` {the keys given} when the file has them), every number as
    /// the model holds it: TOML written from it (`sgp.sweep` does) parses
    /// back into an equal model. `[cueing]` is not included.
    #[getter]
    fn spec<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let s = self.model.spec();
        let d = PyDict::new(py);
        d.set_item("name", &s.name)?;
        d.set_item("gravity", s.gravity)?;
        let platform = PyDict::new(py);
        platform.set_item("mass", s.platform_mass)?;
        platform.set_item("inertia", s.platform_inertia)?;
        d.set_item("platform", platform)?;
        let limb =
            fields_dict!(py, s; cylinder_mass, cylinder_com, cylinder_inertia, piston_mass, piston_com, piston_inertia);
        if let Some(stroke) = s.stroke {
            limb.set_item("stroke", stroke)?;
        }
        d.set_item("limb", limb)?;
        let joints = PyDict::new(py);
        joints.set_item("base", &s.base)?;
        joints.set_item("platform", &s.platform)?;
        d.set_item("joints", joints)?;
        if let Some(pose) = s.home {
            let home = PyDict::new(py);
            home.set_item("pose", pose)?;
            d.set_item("home", home)?;
        }
        if let Some(mass) = s.payload_mass {
            let payload = PyDict::new(py);
            payload.set_item("mass", mass)?;
            d.set_item("payload", payload)?;
        }
        if let Some(l) = s.limits {
            let limits = PyDict::new(py);
            let keys: [(&str, Option<Vec<f64>>); 8] = [
                ("force_max", l.force_max.map(|v| vec![v])),
                ("force", l.force.map(|v| v.to_vec())),
                ("speed_max", l.speed_max.map(|v| vec![v])),
                ("universal_joint_max", l.universal_joint_max.map(|v| vec![v])),
                ("spherical_joint_max", l.spherical_joint_max.map(|v| vec![v])),
                ("universal_axis", l.universal_axis.map(|v| v.to_vec())),
                ("spherical_axis", l.spherical_axis.map(|v| v.to_vec())),
                ("limb_distance_min", l.limb_distance_min.map(|v| vec![v])),
            ];
            for (key, value) in keys {
                match value.as_deref() {
                    Some([one]) => limits.set_item(key, *one)?,
                    Some(many) => limits.set_item(key, many)?,
                    None => {}
                }
            }
            d.set_item("limits", limits)?;
        }
        Ok(d)
    }

    /// Equal platforms have equal hashes (the name aside).
    fn __eq__(&self, other: &Self) -> bool {
        self.hash == other.hash
    }

    fn __hash__(&self) -> u64 {
        u64::from_str_radix(&self.hash[..16], 16).unwrap_or(0)
    }

    fn __repr__(&self) -> String {
        format!("Platform({:?}, hash={})", self.model.name(), &self.hash[..12])
    }
}
