//! The reachable workspace: every pose of a grid classified by what the
//! solver and the design limits say of the platform standing still there
//! (x' = x'' = 0, gravity only), and the condition number of its 6x6 system.
//!
//! [`classify`] is the one classification (`sgp workspace` runs it on every
//! grid point, the tests compare it with single solves); [`classify_all`]
//! runs it over many poses on several threads, one [`Workspace`] each.
//!
//! Classes, the first that applies:
//! 1. the solve fails: `out_of_stroke`; `near_singular` for `singular_pose`;
//!    `infeasible` for every other status (a limb of zero length or
//!    vertical, pitch at +-90 deg, ...);
//! 2. `near_singular`: solved, but the condition number is above the map's
//!    threshold;
//! 3. `joint_limit`: a universal or spherical joint bends past its limit;
//! 4. `collision`: neighbouring limb axes closer than `limb_distance_min`;
//! 5. `force_limit`: the static load needs a tau_i outside the force limit;
//! 6. `reachable`.
//!
//! Speed limits say nothing of a pose at rest and are not part of the map.

use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

use crate::limits::{self, LimitKind};
use crate::platform::Platform;
use crate::status::{SolveError, MAX_CONDITION};
use crate::substructure;
use crate::trajectory::Sample;
use crate::workspace::Workspace;

/// The default condition threshold of a map: past it a pose counts as
/// near-singular (1e3: rounding alone already moves the answers by 1e-13
/// relative, and a small pose error moves the forces a lot).
pub const DEFAULT_MAX_CONDITION: f64 = 1e3;

/// What a pose of the map is (see the module docs for the precedence).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Reach {
    /// Solved, within every limit, the condition number at most the threshold.
    Reachable,
    /// A limb length outside the stroke.
    OutOfStroke,
    /// Singular, or the condition number above the threshold.
    NearSingular,
    /// A universal or spherical joint bent past its limit.
    JointLimit,
    /// Neighbouring limbs closer than the collision limit.
    Collision,
    /// The static load needs a force outside the force limit.
    ForceLimit,
    /// Any other reason the pose cannot be solved.
    Infeasible,
}

/// cbindgen:ignore
impl Reach {
    /// Every class, in the order of the maps' legends.
    pub const ALL: [Reach; 7] = [
        Reach::Reachable,
        Reach::OutOfStroke,
        Reach::NearSingular,
        Reach::JointLimit,
        Reach::Collision,
        Reach::ForceLimit,
        Reach::Infeasible,
    ];

    /// The name in CSV output.
    pub fn name(self) -> &'static str {
        match self {
            Reach::Reachable => "reachable",
            Reach::OutOfStroke => "out_of_stroke",
            Reach::NearSingular => "near_singular",
            Reach::JointLimit => "joint_limit",
            Reach::Collision => "collision",
            Reach::ForceLimit => "force_limit",
            Reach::Infeasible => "infeasible",
        }
    }

    /// The class named `name`.
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|r| r.name() == name)
    }
}

/// One classified pose: its class and the condition number of its 6x6
/// system (NaN when the solve stopped before computing it; the value
/// reported by `singular_pose` otherwise).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Cell {
    /// The class.
    pub reach: Reach,
    /// The 1-norm condition number (see [`crate::status::MAX_CONDITION`]).
    pub condition: f64,
}

/// Classifies pose `x` [x, y, z (m), phi_x, phi_y, phi_z (rad)] of `model`
/// at rest, with condition threshold `max_condition` (values above
/// [`MAX_CONDITION`] act as it: the solver refuses those poses anyway).
/// Allocation-free.
pub fn classify(model: &Platform, ws: &mut Workspace, x: &[f64; 6], max_condition: f64) -> Cell {
    let sample = Sample::at_rest(0.0, *x);
    match substructure::solve(model, ws, &sample) {
        Err(e) => {
            let reach = match e {
                SolveError::OutOfStroke { .. } => Reach::OutOfStroke,
                SolveError::SingularPose { .. } => Reach::NearSingular,
                _ => Reach::Infeasible,
            };
            Cell { reach, condition: e.condition() }
        }
        Ok(()) => {
            let sol = ws.solution();
            let condition = sol.condition;
            let check = limits::check(model, x, sol);
            let has = |k: LimitKind| check.flags & k.bit() != 0;
            let reach = if condition > max_condition.min(MAX_CONDITION) {
                Reach::NearSingular
            } else if has(LimitKind::UniversalJoint) || has(LimitKind::SphericalJoint) {
                Reach::JointLimit
            } else if has(LimitKind::Collision) {
                Reach::Collision
            } else if has(LimitKind::Force) {
                Reach::ForceLimit
            } else {
                Reach::Reachable
            };
            Cell { reach, condition }
        }
    }
}

/// Poses per block of [`classify_all`]: small enough that threads finish
/// together (the cost of a pose varies: a pose out of stroke stops in the
/// kinematics), large enough that taking a block costs nothing.
pub const BLOCK: usize = 256;

/// A block of poses and the cells they classify into.
type Block<'a> = (&'a [[f64; 6]], &'a mut [Cell]);

/// [`classify`] of every pose, on `threads` threads (at least 1), each
/// with its own workspace, taking blocks of [`BLOCK`] poses from a shared
/// counter until none is left. The answer is the same whatever the number
/// of threads.
pub fn classify_all(model: &Platform, poses: &[[f64; 6]], max_condition: f64, threads: usize) -> Vec<Cell> {
    let mut out = vec![Cell { reach: Reach::Infeasible, condition: f64::NAN }; poses.len()];
    let blocks: Vec<Mutex<Block<'_>>> = poses.chunks(BLOCK).zip(out.chunks_mut(BLOCK)).map(Mutex::new).collect();
    let threads = threads.max(1).min(blocks.len().max(1));
    let next = AtomicUsize::new(0);
    std::thread::scope(|scope| {
        for _ in 0..threads {
            scope.spawn(|| {
                let mut ws = Workspace::new(model);
                loop {
                    let k = next.fetch_add(1, Ordering::Relaxed);
                    let Some(block) = blocks.get(k) else { break };
                    // Each block is taken exactly once: the lock is never contended.
                    let mut guard = block.lock().unwrap_or_else(|e| e.into_inner());
                    let (ins, outs) = &mut *guard;
                    for (x, o) in ins.iter().zip(outs.iter_mut()) {
                        *o = classify(model, &mut ws, x, max_condition);
                    }
                }
            });
        }
    });
    out
}

/// `n` evenly spaced values from `lo` to `hi` (both included; `lo` alone
/// when `n` is 1), each computed as lo + (hi - lo) k / (n - 1).
pub fn axis(lo: f64, hi: f64, n: usize) -> Vec<f64> {
    match n {
        0 => Vec::new(),
        1 => vec![lo],
        _ => (0..n).map(|k| if k == n - 1 { hi } else { lo + (hi - lo) * k as f64 / (n - 1) as f64 }).collect(),
    }
}
