//! Loading platforms: the presets, the reference files, and every validation
//! failure with the key and line it names.

mod common;

use common::data_dir;
use sgp_core::platform::InvalidPlatform;
use sgp_core::platform_file::{load_platform, parse_platform, PlatformError};
use sgp_core::Platform;

fn desk6_text() -> String {
    std::fs::read_to_string(data_dir().join("desk6.toml")).unwrap()
}

/// Parses `text` (a broken desk6.toml) and returns the error and its message.
fn broken(text: &str) -> (PlatformError, String) {
    let e = parse_platform(text, "broken.toml").expect_err("accepted a broken file");
    let msg = e.to_string();
    (e, msg)
}

fn line_of(text: &str, needle: &str) -> usize {
    text.lines().position(|l| l.contains(needle)).unwrap_or_else(|| panic!("no {needle}")) + 1
}

fn last_line_of(text: &str, needle: &str) -> usize {
    text.lines().collect::<Vec<_>>().iter().rposition(|l| l.contains(needle)).unwrap_or_else(|| panic!("no {needle}"))
        + 1
}

/// Replaces `from` by `to` in desk6.toml, expects an `Invalid` error naming
/// `key` at the line where `to` now stands (its last occurrence).
fn invalid(from: &str, to: &str, key: &str) -> InvalidPlatform {
    let text = desk6_text().replacen(from, to, 1);
    assert_ne!(text, desk6_text(), "{from} not found");
    let (e, msg) = broken(&text);
    match e {
        PlatformError::Invalid { line, source, .. } => {
            assert_eq!(source.key(), key, "{msg}");
            let last = to.lines().last().unwrap();
            assert_eq!(line, last_line_of(&text, last), "{msg}");
            assert!(msg.starts_with(&format!("broken.toml:{line}: `{key}`")), "{msg}");
            source
        }
        other => panic!("expected Invalid, got {other}"),
    }
}

#[test]
fn the_preset_is_the_reference_file() {
    let preset = Platform::preset("tsai2000").unwrap();
    let file = load_platform(data_dir().join("tsai2000.toml").to_str().unwrap()).unwrap();
    assert_eq!(preset, file);
    assert_eq!(preset.base_joint(5).y, 0.15, "a_6 is corrected to [0, 0.15, 0]");
    let desk = load_platform(data_dir().join("desk6.toml").to_str().unwrap()).unwrap();
    assert_eq!(desk.name(), "desk6");
    assert_eq!(desk.gravity(), 9.81);
}

#[test]
fn spec_round_trips() {
    let desk = load_platform(data_dir().join("desk6.toml").to_str().unwrap()).unwrap();
    assert_eq!(Platform::new(&desk.spec()).unwrap(), desk);
}

/// Whether an error is the one a case expects.
type IsError = fn(&InvalidPlatform) -> bool;

/// Each case: what the file has, what it gets instead, the key the error
/// names, and the error.
#[test]
fn validation_failures_name_key_and_line() {
    #[rustfmt::skip]
    let cases: [(&str, &str, &str, IsError); 13] = [
        ("mass = 3.0", "mass = 0.0", "platform.mass", |e| matches!(e, InvalidPlatform::NonPositiveMass { .. })),
        ("cylinder_mass = 0.3", "cylinder_mass = -0.3", "limb.cylinder_mass", |e| matches!(e, InvalidPlatform::NonPositiveMass { .. })),
        ("gravity = 9.81", "gravity = nan", "gravity", |e| matches!(e, InvalidPlatform::NonFinite { .. })),
        ("gravity = 9.81", "gravity = -9.81", "gravity", |e| matches!(e, InvalidPlatform::NegativeGravity { .. })),
        ("[0.001, 0.014, -0.0007]", "[0.002, 0.014, -0.0007]", "platform.inertia", |e| matches!(e, InvalidPlatform::InertiaNotSymmetric { row: 0, col: 1, .. })),
        ("[[0.012, 0.001, 0.0005]", "[[-0.012, 0.001, 0.0005]", "platform.inertia", |e| matches!(e, InvalidPlatform::InertiaNotPositiveDefinite { .. })),
        ("cylinder_inertia = [0.0004, 0.0003, 2e-05]", "cylinder_inertia = [0.0004, -0.0003, 2e-05]", "limb.cylinder_inertia[1]", |e| matches!(e, InvalidPlatform::NegativeMoment { .. })),
        ("piston_inertia = [0.0002, 0.00025, 1e-05]", "piston_inertia = [0.0002, 0.00025, inf]", "limb.piston_inertia[2]", |e| matches!(e, InvalidPlatform::NonFinite { .. })),
        ("cylinder_com = 0.06", "cylinder_com = -0.06", "limb.cylinder_com", |e| matches!(e, InvalidPlatform::NegativeOffset { .. })),
        ("piston_com = 0.05", "piston_com = -0.05", "limb.piston_com", |e| matches!(e, InvalidPlatform::NegativeOffset { .. })),
        ("piston_com = 0.05", "piston_com = 0.05\nstroke = [0.3, 0.2]", "limb.stroke", |e| matches!(e, InvalidPlatform::BadStroke { .. })),
        // Joint 2 of the platform list moved onto joint 1.
        ("[0.07219983600624985, 0.06713537016191705, -0.03]", "[0.07219983600624985, -0.07913537016191706, -0.03]", "joints.platform[1]", |e| matches!(e, InvalidPlatform::CoincidentJoints { first: 1, second: 2, .. })),
        ("[0.14815325108927066, 0.023465169756034628, 0.0]", "[0.14815325108927066, nan, 0.0]", "joints.base[1][1]", |e| matches!(e, InvalidPlatform::NonFinite { .. })),
    ];
    for (from, to, key, expected) in cases {
        let e = invalid(from, to, key);
        assert!(expected(&e), "{key}: {e:?}");
    }
}

#[test]
fn joint_lists_must_hold_six() {
    let text = desk6_text().replacen("  [-0.05375519243179511, -0.14003706397458024, 0.0]\n", "", 1).replacen(
        "  [-0.09439805865747568, -0.11657189421854558, 0.0],\n",
        "  [-0.09439805865747568, -0.11657189421854558, 0.0]\n",
        1,
    );
    let (e, msg) = broken(&text);
    assert!(matches!(e, PlatformError::Invalid { source: InvalidPlatform::JointCount { found: 5, .. }, .. }), "{msg}");
    assert!(
        msg.contains(&format!(
            "broken.toml:{}: `joints.base` must list exactly 6 joints, found 5",
            line_of(&text, "base = [")
        )),
        "{msg}"
    );
}

#[test]
fn syntax_errors_missing_and_unknown_keys_name_the_line() {
    let text = desk6_text().replacen("mass = 3.0", "mass = ", 1);
    let (e, msg) = broken(&text);
    assert!(matches!(e, PlatformError::Syntax { line, .. } if line == line_of(&text, "mass = ")), "{msg}");

    let text = desk6_text().replacen("piston_mass = 0.15\n", "", 1);
    let (e, msg) = broken(&text);
    assert!(matches!(e, PlatformError::Syntax { .. }), "{msg}");
    assert!(msg.contains("piston_mass"), "{msg}");

    let text = desk6_text().replacen("piston_mass = 0.15", "piston_mass = 0.15\npiston_colour = 3", 1);
    let (_, msg) = broken(&text);
    assert!(msg.contains(&format!("broken.toml:{}:", line_of(&text, "piston_colour"))), "{msg}");
    assert!(msg.contains("piston_colour"), "{msg}");

    let text = desk6_text().replacen("mass = 3.0", "mass = \"three\"", 1);
    let (_, msg) = broken(&text);
    assert!(msg.contains(&format!("broken.toml:{}:", line_of(&text, "three"))), "{msg}");

    let text =
        desk6_text().replacen("cylinder_inertia = [0.0004, 0.0003, 2e-05]", "cylinder_inertia = [0.0004, 0.0003]", 1);
    let (_, msg) = broken(&text);
    assert!(msg.contains(&format!("broken.toml:{}:", line_of(&text, "cylinder_inertia"))), "{msg}");

    let (e, msg) = broken("format = 2\n");
    assert!(matches!(e, PlatformError::Syntax { .. } | PlatformError::UnsupportedFormat { .. }), "{msg}");
    let text = format!("format = 2\n{}", desk6_text());
    let (e, msg) = broken(&text);
    assert!(matches!(e, PlatformError::UnsupportedFormat { line: 1, found: 2, .. }), "{msg}");
}

#[test]
fn unknown_presets_and_missing_files() {
    let e = load_platform("tsai2001").unwrap_err();
    assert!(e.to_string().contains("tsai2000"), "{e}");
    let e = load_platform("/nonexistent/p.toml").unwrap_err();
    assert!(matches!(e, PlatformError::Read { .. }), "{e}");
}

/// desk6.toml with `extra` appended (new tables go at the end).
fn desk6_with(extra: &str) -> String {
    format!("{}\n{extra}", desk6_text())
}

#[test]
fn a_home_table_is_the_forward_kinematics_cold_start() {
    use sgp_core::forward_kinematics::{forward_kinematics, FkWorkspace, Guess, LimbInput};
    let home = [0.004, -0.002, 0.21, 0.03, -0.02, 0.05];
    let text = desk6_with(&format!("[home]\npose = {home:?}\n"));
    let model = parse_platform(&text, "home.toml").unwrap();
    assert_eq!(model.home(), Some(home));
    assert_eq!(Platform::new(&model.spec()).unwrap(), model, "the home round-trips through the spec");
    // Lengths of the home pose: a cold start from the home needs no step.
    let d: [f64; 6] = std::array::from_fn(|i| {
        let mut ws = sgp_core::Workspace::new(&model);
        let s = sgp_core::Sample { t: 0.0, x: home, xd: [0.0; 6], xdd: [0.0; 6] };
        sgp_core::substructure::solve(&model, &mut ws, &s).unwrap();
        ws.limbs.d[i]
    });
    let mut fk = FkWorkspace::new(&model);
    forward_kinematics(&model, &mut fk, &LimbInput::lengths(d), Guess::Default).unwrap();
    assert_eq!(fk.solution().iterations, 0, "started from the home pose");
    // Without the table the derived default is used, which is not the home.
    let plain = parse_platform(&desk6_text(), "desk6.toml").unwrap();
    assert_eq!(plain.home(), None);
    let mut fk = FkWorkspace::new(&plain);
    forward_kinematics(&plain, &mut fk, &LimbInput::lengths(d), Guess::Default).unwrap();
    assert!(fk.solution().iterations > 0);
    for k in 0..6 {
        assert!((fk.solution().x[k] - home[k]).abs() < 1e-12, "{:?}", fk.solution().x);
    }
}

#[test]
fn a_bad_home_names_its_line() {
    // The pitch singularity (a status of the inverse kinematics) and a
    // non-finite entry.
    for (pose, want) in [
        ("[0.0, 0.0, 0.2, 0.0, 1.5707963267948966, 0.0]", "home.pose"),
        ("[0.0, 0.0, nan, 0.0, 0.0, 0.0]", "home.pose[2]"),
    ] {
        let text = desk6_with(&format!("[home]\npose = {pose}\n"));
        let (e, msg) = broken(&text);
        match &e {
            PlatformError::Invalid { line, source, .. } => {
                assert_eq!(source.key(), want, "{msg}");
                assert_eq!(*line, last_line_of(&text, "pose ="), "{msg}");
                if want == "home.pose" {
                    assert!(matches!(source, InvalidPlatform::UnreachableHome { .. }), "{msg}");
                    assert!(msg.contains("is not a reachable pose"), "{msg}");
                }
            }
            other => panic!("expected Invalid, got {other}"),
        }
    }
    // A stroke that the home leaves: out_of_stroke, named.
    let text = desk6_text().replacen(
        "piston_inertia = [0.0002, 0.00025, 1e-05]\n",
        "piston_inertia = [0.0002, 0.00025, 1e-05]\nstroke = [0.15, 0.3]\n",
        1,
    );
    let text = format!("{text}\n[home]\npose = [0.0, 0.0, 0.5, 0.0, 0.0, 0.0]\n");
    let (_, msg) = broken(&text);
    assert!(msg.contains("`home.pose` is not a reachable pose") && msg.contains("stroke"), "{msg}");
    // Unknown keys and wrong lengths are syntax errors with a line.
    let (e, msg) = broken(&desk6_with("[home]\npose = [0.0, 0.0, 0.2]\n"));
    assert!(matches!(e, PlatformError::Syntax { .. }), "{msg}");
    let (e, msg) = broken(&desk6_with("[home]\nposition = [0.0, 0.0, 0.2, 0.0, 0.0, 0.0]\n"));
    assert!(matches!(e, PlatformError::Syntax { .. }) && msg.contains("position"), "{msg}");
}

#[test]
fn a_payload_table_is_a_what_if_only() {
    let text = desk6_with("[payload]\nmass = 0.6\n");
    let model = parse_platform(&text, "payload.toml").unwrap();
    assert_eq!(model.payload_mass(), 0.6);
    let plain = parse_platform(&desk6_text(), "desk6.toml").unwrap();
    assert_eq!(plain.payload_mass(), 0.0);
    assert_eq!(model.mass(), plain.mass(), "the model's own mass is unchanged");
    assert_eq!(Platform::new(&model.spec()).unwrap(), model);
    // The plant that carries it has it in its mass, and no what-if left.
    let plant = model.with_payload(model.payload_mass()).unwrap();
    assert_eq!(plant.mass(), 3.6);
    assert_eq!(plant.payload_mass(), 0.0);
    // A negative payload is named with its line.
    let text = desk6_with("[payload]\nmass = -0.5\n");
    let (e, msg) = broken(&text);
    match e {
        PlatformError::Invalid { line, source: InvalidPlatform::NegativePayload { key, value }, .. } => {
            assert_eq!(
                (key.as_str(), value, line),
                ("payload.mass", -0.5, last_line_of(&text, "mass = -0.5")),
                "{msg}"
            );
        }
        other => panic!("expected NegativePayload, got {other}"),
    }
}
