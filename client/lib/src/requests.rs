//! The request samples of each kind for a trajectory: what `sgp load` and
//! `sgp bench` send (and what a test rig would), made from the trajectory
//! by the offline physics.

use sgp_core::cueing::delivered;
use sgp_core::forward_kinematics::LimbInput;
use sgp_core::kinematics::inverse_kinematics;
use sgp_core::maneuver::VehicleSample;
use sgp_core::{substructure, Platform, Sample, Workspace};
use sgp_ipc::wire::{Kind, SampleIn};

/// The request sample of `kind` for each trajectory sample: the sample
/// itself (inverse); its state and the forces of its inverse solve
/// (forward; zero forces where it has none); its limb lengths, rates and
/// accelerations from the inverse kinematics (fk; zero lengths where it has
/// none, which the daemon refuses as `limb_too_short`); the vehicle motion
/// that the sample itself delivers at the platform's reference point
/// (cue: f and w = `cueing::delivered` of the sample, platform frame, so
/// the vehicle is the platform; the daemon's `--cue-rate` must match the
/// samples' time step).
pub fn request_inputs(kind: Kind, model: &Platform, samples: &[Sample]) -> Vec<SampleIn> {
    let mut ws = Workspace::new(model);
    samples
        .iter()
        .map(|s| match kind {
            Kind::Inverse => SampleIn::inverse(s),
            Kind::Forward => {
                let tau = match substructure::solve(model, &mut ws, s) {
                    Ok(()) => ws.solution().tau,
                    Err(_) => [0.0; 6],
                };
                SampleIn::forward(s, &tau)
            }
            Kind::Fk => {
                let input = match inverse_kinematics(model, &mut ws, s) {
                    Ok(()) => LimbInput { d: ws.limbs.d, d_dot: ws.limbs.q_dot.z, d_ddot: ws.limbs.q_ddot.z },
                    Err(_) => LimbInput::default(),
                };
                SampleIn::fk(s.t, &input)
            }
            Kind::Cue => {
                let felt = delivered(model.gravity(), &[0.0; 3], s);
                SampleIn::cue(&VehicleSample { t: s.t, f: felt.f, w: felt.omega })
            }
        })
        .collect()
}
