//! Forward-kinematics chains asked of a daemon, through a local or a
//! remote client ([`Calls`]), against the offline chain bit for bit: the
//! tests of a daemon restarted between two requests (`tests/daemon.rs`,
//! `tests/zenoh_bridge.rs`).

use std::time::Duration;

use sgp_client::calls::Calls;
use sgp_client::client::FkStart;
use sgp_core::forward_kinematics::{forward_kinematics, FkWorkspace, Guess};
use sgp_core::{Case, Platform, Sample};
use sgp_ipc::wire::{Kind, SampleIn};

/// How long each call may take.
const TIMEOUT: Duration = Duration::from_secs(5);

/// The offline chain and its inputs: the workspace after the samples
/// asked so far, case 3's twelve samples and their fk inputs.
pub type Chain = (FkWorkspace, Vec<Sample>, Vec<SampleIn>);

/// Case 3's first twelve samples as fk inputs, the first five asked of `c`
/// (the first cold, then each from the previous answer), each checked
/// against the offline chain bit for bit.
pub fn fk_warm_start(c: &mut impl Calls, model: &Platform) -> Chain {
    let samples = Case::new(3).unwrap().samples(12);
    let inputs = sgp_client::requests::request_inputs(Kind::Fk, model, &samples);
    let mut fws = FkWorkspace::new(model);
    for k in 0..5 {
        let guess = if k == 0 { Guess::Default } else { Guess::Previous };
        forward_kinematics(model, &mut fws, &inputs[k].limb_input(), guess).unwrap();
        let start = if k == 0 { FkStart::Cold } else { FkStart::Previous };
        let got = c.fk(samples[k].t, &inputs[k].limb_input(), start, TIMEOUT).unwrap();
        assert_eq!(got, *fws.solution(), "sample {k}");
    }
    (fws, samples, inputs)
}

/// After [`fk_warm_start`] and a daemon restarted with nothing in flight:
/// samples 5 to 8, each asked from the previous answer, are the offline
/// chain started cold at sample 5 bit for bit (the new daemon had no warm
/// start for this client) and not the warm chain's, and `changes(c)` (the
/// client's `server_changes`) is 1 after each.
pub fn assert_restarted_chain<C: Calls>(c: &mut C, changes: impl Fn(&C) -> u64, model: &Platform, chain: Chain) {
    let (mut warm, samples, inputs) = chain;
    let input = |k: usize| inputs[k].limb_input();
    let mut fresh = FkWorkspace::new(model);
    for k in 5..9 {
        forward_kinematics(model, &mut warm, &input(k), Guess::Previous).unwrap();
        forward_kinematics(model, &mut fresh, &input(k), Guess::Previous).unwrap();
        let got = c.fk(samples[k].t, &input(k), FkStart::Previous, TIMEOUT).unwrap();
        assert_eq!(got, *fresh.solution(), "sample {k}");
        assert_ne!(got, *warm.solution(), "sample {k}: the fresh answer differs from the warm chain's");
        assert_eq!(changes(c), 1, "sample {k}");
    }
}
