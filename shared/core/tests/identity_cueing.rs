//! The `[cueing]` table in the platform's content hash (row 11 of
//! `sgp_core::identity`, docs/wire.md "Platform identity"): absent without
//! the table, so that every other file keeps its hash; with it, the
//! validated parameters (defaults written out), so that two daemons whose
//! `cue` answers differ never share a hash, while the spelling of a default
//! does not change it.

mod common;

use std::collections::HashSet;

use common::data_dir;
use sgp_core::identity::{canonical_bytes, content_hash};
use sgp_core::platform_file::parse_platform;
use sgp_core::Platform;

const HOME: &str = "[home]\npose = [-1.5, 0.0, 1.0, 0.0, 0.0, 0.0]\n";

fn tsai_with(tables: &str) -> Platform {
    let text = std::fs::read_to_string(data_dir().join("tsai2000.toml")).unwrap();
    parse_platform(&format!("{text}\n{tables}"), "cue.toml").unwrap()
}

/// Row 11 written out by hand from docs/wire.md: the defaults as literals.
fn documented_row(classical: bool, neutral: Option<[f64; 6]>, gain: f64) -> Vec<u8> {
    let mut row = vec![1u8, classical as u8];
    let put = |row: &mut Vec<u8>, v: f64| row.extend_from_slice(&v.to_le_bytes());
    match neutral {
        None => row.push(0),
        Some(n) => {
            row.push(1);
            n.iter().for_each(|v| put(&mut row, *v));
        }
    }
    let pi = std::f64::consts::PI;
    // The rate limit and the tilt limit as the doc writes them: 3.0 * pi / 180.0, 20.0 * pi / 180.0.
    for v in
        [0.0, 0.0, 0.0, gain, 2.5, 1.0, 0.25, 2.5, 1.0, 3.0 * pi / 180.0, 20.0 * pi / 180.0, 1.0, 1.0, 4.0, 6.0, 0.05]
    {
        put(&mut row, v);
    }
    // The MPC's constants: reach, slow_time, reference_time, washout_position,
    // washout_velocity, accel_weight, tilt_accel_weight.
    for v in [2.0, 8.0, 1.0, 0.5, 0.5, 1e-3, 1e-2] {
        put(&mut row, v);
    }
    // The preview (s): the horizon, 4 s, since the session "cuefid" (0 before).
    put(&mut row, 4.0);
    // The causal prediction's slope term: slope_time, slope_filter (s; the session "cuefid").
    put(&mut row, 0.5);
    put(&mut row, 0.05);
    row
}

#[test]
fn the_table_is_appended_only_when_the_file_has_one() {
    let plain = tsai_with(HOME);
    let with = tsai_with(&format!("{HOME}[cueing]\n"));
    let (a, b) = (canonical_bytes(&plain), canonical_bytes(&with));
    assert_eq!(a.len(), 481 + 48, "tsai2000 with a home: no row 11");
    assert_eq!(&b[..a.len()], &a[..], "row 11 is appended, nothing before it changes");
    // An empty table: every default, the neutral pose from [home].
    assert_eq!(&b[a.len()..], &documented_row(false, Some([-1.5, 0.0, 1.0, 0.0, 0.0, 0.0]), 1.0)[..]);
    assert_eq!(b.len() - a.len(), 259);
    // Without a home and a neutral: 211 bytes.
    let bare = canonical_bytes(&tsai_with("[cueing]\nalgorithm = \"classical\"\ngain = 0.5\n"));
    assert_eq!(&bare[481..], &documented_row(true, None, 0.5)[..]);
    assert_eq!(bare.len() - 481, 211);
    // The file without [cueing] keeps its pinned hash.
    assert_eq!(
        content_hash(&tsai_with("")).to_string(),
        "2a4bcacadc4927a48836732d9568dc3ec1d0d6ded4f49487d0023b5e10d0a27d"
    );
}

#[test]
fn every_cueing_parameter_changes_the_hash_and_the_spelling_of_a_default_does_not() {
    let base = content_hash(&tsai_with(&format!("{HOME}[cueing]\n")));
    let defaults = "[cueing]\nalgorithm = \"sgp\"\nhead = [0.0, 0.0, 0.0]\ngain = 1\ntranslation_omega = 2.5\n\
                    translation_zeta = 1.0\ntranslation_break = 0.25\ntilt_omega = 2.5\ntilt_zeta = 1\n\
                    tilt_max = 0.3490658503988659\nrotation_omega = 1.0\nrotation_zeta = 1.0\nhorizon = 4\n\
                    horizon_points = 6\nmargin = 0.05\nneutral = [-1.5, 0.0, 1.0, 0.0, 0.0, 0.0]\ngovernor_rounds = 12\n\
                    reach = 2\nslow_time = 8.0\nreference_time = 1\nwashout_position = 0.5\n\
                    washout_velocity = 0.5\naccel_weight = 0.001\ntilt_accel_weight = 0.01\npreview = 4\nslope_time = 0.5\nslope_filter = 0.05\n";
    assert_eq!(content_hash(&tsai_with(&format!("{HOME}{defaults}"))), base, "every default written out");
    let variants = [
        "algorithm = \"classical\"",
        "neutral = [-1.5, 0.0, 1.01, 0.0, 0.0, 0.0]",
        "head = [0.0, 0.0, 0.5]",
        "head = [0.1, 0.0, 0.0]",
        "gain = 0.9",
        "translation_omega = 2.0",
        "translation_zeta = 0.7",
        "translation_break = 0.3",
        "tilt_omega = 2.0",
        "tilt_zeta = 0.8",
        "tilt_rate_max = 0.06",
        "tilt_max = 0.3",
        "rotation_omega = 1.1",
        "rotation_zeta = 0.9",
        "horizon = 3.0",
        "horizon_points = 8",
        "margin = 0.1",
        "reach = 1.5",
        "slow_time = 4.0",
        "reference_time = 0.5",
        "washout_position = 0.4",
        "washout_velocity = 0.6",
        "accel_weight = 0.002",
        "tilt_accel_weight = 0.02",
        "preview = 0.0",
        "preview = 2.0",
        "slope_time = 0.0",
        "slope_time = 0.75",
        "slope_filter = 0.1",
    ];
    let mut seen = HashSet::from([base, content_hash(&tsai_with(HOME))]);
    assert_eq!(seen.len(), 2, "an empty [cueing] table is hashed");
    for v in variants {
        let model = tsai_with(&format!("{HOME}[cueing]\n{v}\n"));
        assert!(seen.insert(content_hash(&model)), "{v} left the hash unchanged");
    }
    // A different home moves the default neutral pose, and the hash (row 9 too).
    assert!(seen.insert(content_hash(&tsai_with("[home]\npose = [-1.5, 0.0, 1.1, 0.0, 0.0, 0.0]\n[cueing]\n"))));
}

#[test]
fn the_cueing_platform_of_the_tests_has_its_pinned_hash() {
    // Also pinned in client/python/tests/test_identity.py (sgp.platform_hash).
    let text = std::fs::read_to_string(data_dir().join("tsai2000_cue.toml")).unwrap();
    let model = parse_platform(&text, "tsai2000_cue.toml").unwrap();
    assert_eq!(content_hash(&model).to_string(), PINNED_CUE);
}

// Row 11 gained the MPC keys on 2026-12-24 (was ec6e0cac...c9bb0f), then
// the preview (was 14b8f3f2...83309d), then the preview's default of 4 s
// (the session "cuefid"; was 81652956...7ac536), then the slope keys
// (the same session; was eb481c58...79efc990).
const PINNED_CUE: &str = "20e6261bcdb1fcf4435f984e8d7ef00786b70e7b1529d893dabc7f14947cb64b";
