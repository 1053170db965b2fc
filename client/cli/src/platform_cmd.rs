//! `sgp platform`: a platform's identity, its name and content hash
//! ([`sgp_core::identity`]), and a short summary of the model, as text or
//! as one JSON object.

use std::io::Write;

use clap::Args;
use serde::Serialize;
use sgp_core::identity::HASH_SCHEME;
use sgp_core::Platform;

use crate::exit::{Failure, OK};
use crate::output::OutputError;

/// Arguments of `sgp platform`.
#[derive(Debug, Clone, Args)]
pub struct PlatformArgs {
    #[command(flatten)]
    pub platform: crate::platform_arg::PlatformArg,
    /// Print one JSON object (name, scheme, hash, the summary's numbers)
    /// instead of the text.
    #[arg(long)]
    pub json: bool,
}

/// What `sgp platform` reports (the JSON object's keys).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PlatformReport {
    /// The platform's name (not hashed).
    pub name: String,
    /// The hashing scheme, [`HASH_SCHEME`].
    pub scheme: &'static str,
    /// The content hash, 64 lowercase hex digits.
    pub hash: String,
    /// Magnitude of gravity (m/s^2).
    pub gravity: f64,
    /// Mass of the moving platform (kg).
    pub mass: f64,
    /// Mass of each cylinder, link 1 (kg).
    pub cylinder_mass: f64,
    /// Mass of each piston, link 2 (kg).
    pub piston_mass: f64,
    /// max_i |b_i| (m).
    pub radius: f64,
    /// [d_min, d_max] (m), if the file gives a stroke.
    pub stroke: Option<[f64; 2]>,
    /// The home pose [x, y, z (m), phi_x, phi_y, phi_z (rad)], if any.
    pub home: Option<[f64; 6]>,
    /// The what-if payload of `sgp simulate` (kg, 0 without one; not hashed).
    pub payload_mass: f64,
}

impl PlatformReport {
    /// The report of `model`.
    pub fn new(model: &Platform) -> Self {
        let l = model.limb();
        Self {
            name: model.name().to_string(),
            scheme: HASH_SCHEME,
            hash: model.content_hash().to_string(),
            gravity: model.gravity(),
            mass: model.mass(),
            cylinder_mass: l.cylinder_mass,
            piston_mass: l.piston_mass,
            radius: model.radius(),
            stroke: model.stroke().map(|s| [s.min, s.max]),
            home: model.home(),
            payload_mass: model.payload_mass(),
        }
    }

    /// The human report, one `key: value` line each.
    pub fn text(&self) -> String {
        let list = |v: &[f64]| v.iter().map(|x| format!("{x:?}")).collect::<Vec<_>>().join(", ");
        let mut s = format!("name:    {}\nscheme:  {}\nhash:    {}\n", self.name, self.scheme, self.hash);
        s += &format!(
            "mass:    {:?} kg platform, 6 limbs of {:?} + {:?} kg (cylinder + piston), g = {:?} m/s^2\n",
            self.mass, self.cylinder_mass, self.piston_mass, self.gravity
        );
        s += &format!("radius:  {:.4} m (max |b_i|)\n", self.radius);
        s += &match self.stroke {
            Some(st) => format!("stroke:  [{}] m\n", list(&st)),
            None => "stroke:  none\n".to_string(),
        };
        s += &match self.home {
            Some(h) => format!("home:    [{}] (m, rad)\n", list(&h)),
            None => "home:    none (forward kinematics starts from its default)\n".to_string(),
        };
        if self.payload_mass > 0.0 {
            s += &format!("payload: {:?} kg (sgp simulate's what-if, not hashed)\n", self.payload_mass);
        }
        s
    }
}

/// `sgp platform`: loads the platform (exit 2 if it is no preset and no
/// valid file) and prints its report on stdout.
pub fn run(a: &PlatformArgs) -> Result<u8, Failure> {
    let model = a.platform.load().map_err(Failure::input)?;
    let report = PlatformReport::new(&model);
    let text = if a.json {
        let mut j = serde_json::to_string(&report).map_err(|e| Failure::runtime(format!("the JSON report: {e}")))?;
        j.push('\n');
        j
    } else {
        report.text()
    };
    let mut out = std::io::stdout().lock();
    out.write_all(text.as_bytes()).and_then(|()| out.flush()).map_err(|e| Failure::from(OutputError::Write(e)))?;
    Ok(OK)
}
