//! `sgp-core`: the model and the mathematics of sgp, without any IPC
//! (the wire protocol and the services are in `sgp-ipc`).
//!
//! - [`platform`], [`platform_file`]: the constant, validated [`Platform`] model and its TOML format.
//! - [`identity`]: the platform's content hash ([`identity::content_hash`], scheme [`identity::HASH_SCHEME`]).
//! - [`reach`]: the reachable-workspace map: poses classified at rest (reachable, out of stroke, near-singular, joint limit, collision, force limit), on many threads.
//! - [`workspace`]: the preallocated [`Workspace`] every solve writes into.
//! - [`kinematics`]: Step 1, inverse kinematics.
//! - [`forward_dynamics`]: state and actuator forces to the acceleration and lambda.
//! - [`sincos`]: the sines and cosines of the three RPY angles at once (fdlibm's method, by lane).
//! - [`simulate`]: RK4 simulation under tables of forces or feed-forward (+ PD), with what-ifs.
//! - [`forward_kinematics`]: limb lengths (and rates) to the pose (and rates), by Newton.
//! - [`cueing`]: motion cueing, vehicle motion to platform motion (classical washout, and the force-aware `sgp` algorithm); [`maneuver`]: vehicle motion, its CSV and the built-in maneuvers.
//! - [`limits`]: the optional design limits (force, speed, joint bends, limb distance) and the checks of a solved sample against them.
//! - [`lanes`]: per-limb numbers stored by lane, for the SIMD-friendly solver loops.
//! - [`substructure`]: inverse dynamics by substructures (the fast path).
//! - [`inverse6`]: the 6x6 Gauss-Jordan inverse of the substructure route.
//! - [`window`]: a window of up to [`window::WINDOW_MAX`] samples solved at once, laid out by sample lane (bit for bit the substructure solve).
//! - [`dense`]: the paper's literal 24x24 route (cross-check and baseline).
//! - [`energy`]: kinetic and potential energy, for the energy balance.
//! - [`path`]: geometric paths x(s) (a case, a trajectory's rows, a spline through waypoints).
//! - [`retime`]: the time-optimal timing of a path under force and speed limits (TOPP-RA).
//! - [`trajectory`]: samples, the paper's seven cases, trajectory CSV.
//! - [`output`]: the solve output CSV.
//! - [`csv_columns`]: numeric CSV tables read by column name (one line reader for every CSV input).
//! - [`alloc_count`]: a counting allocator for the no-allocation proofs.
//! - [`status`]: why a sample has no answer.
//! - `glam_interop` (cargo feature `glam`): poses as `glam::DVec3` + `glam::DQuat` and back.
//!
//! Algorithms are functions of (model, workspace, input) that write into the
//! workspace and allocate nothing (Pinocchio's Model/Data split).

pub mod alloc_count;
pub mod csv_columns;
pub mod cue_backup;
pub mod cue_envelope;
pub mod cue_fidelity;
pub mod cue_filters;
pub mod cue_mpc;
pub mod cue_params;
pub mod cue_preview;
pub mod cue_qp;
pub mod cue_tail;
pub mod cueing;
pub mod dense;
pub mod energy;
pub mod forward_dynamics;
pub mod forward_kinematics;
#[cfg(feature = "glam")]
pub mod glam_interop;
pub mod identity;
pub mod inverse6;
pub mod kinematics;
pub mod lanes;
pub mod limits;
pub mod maneuver;
pub mod output;
pub mod path;
pub mod platform;
pub mod platform_file;
pub mod reach;
pub mod retime;
pub mod rotation;
pub mod simulate;
pub mod sincos;
pub mod status;
pub mod substructure;
pub mod trajectory;
pub mod window;
pub mod workspace;

pub use identity::{PlatformHash, HASH_SCHEME};
pub use platform::{Platform, PlatformSpec, LIMBS};
pub use status::{SolveError, Status};
pub use trajectory::{Case, Sample};
pub use workspace::{Solution, Workspace};

/// Which inverse-dynamics route to use.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Solver {
    /// Per-limb elimination and one 6x6 solve (fast path).
    #[default]
    Substructure,
    /// The paper's 24x24 route, equation (3.16).
    Dense,
}
