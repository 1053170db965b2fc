//! The platform's content hash (`sgp_core::identity`): the documented byte
//! layout, pinned values, and that every number of the model that changes an
//! answer changes the hash while the name and the payload do not.

mod common;

use std::collections::HashSet;

use common::{data_dir, platform};
use sgp_core::identity::{canonical_bytes, content_hash, PlatformHash, HASH_SCHEME};
use sgp_core::platform_file::parse_platform;
use sgp_core::{Platform, PlatformSpec};

/// The pinned hashes of the reference platforms under `sgp-platform-sha256-v1`.
/// A change here is a change of scheme: give it a new name.
const TSAI2000_HASH: &str = "2a4bcacadc4927a48836732d9568dc3ec1d0d6ded4f49487d0023b5e10d0a27d";
const DESK6_HASH: &str = "fd5b9b67bd4cc3d94014b1a059c01b945ad8231be8b1f578fdf25bd88da9dcd6";
/// desk6 with `stroke = [0.12, 0.3]` and `home = [0.001, -0.002, 0.2, 0.01, -0.02, 0.03]`.
const DESK6_STROKE_HOME_HASH: &str = "5d9cc2d19386548a89ab1298f915a69fe665691804980d5080fc25bef9cd145f";

/// A stroke and a home pose each reference platform accepts.
fn stroke_and_home(name: &str) -> ([f64; 2], [f64; 6]) {
    match name {
        "tsai2000" => ([0.8, 2.0], [-1.5, 0.0, 1.0, 0.0, 0.0, 0.0]),
        _ => ([0.12, 0.3], [0.001, -0.002, 0.2, 0.01, -0.02, 0.03]),
    }
}

/// The spec of reference platform `name` with its stroke and home set (so
/// that every optional number is present).
fn full_spec(name: &str) -> PlatformSpec {
    let mut spec = platform(name).spec();
    let (stroke, home) = stroke_and_home(name);
    spec.stroke = Some(stroke);
    spec.home = Some(home);
    spec
}

fn hash_of(spec: &PlatformSpec) -> PlatformHash {
    content_hash(&Platform::new(spec).unwrap())
}

/// The byte string of the documented layout, written out from the spec
/// independently of the module (docs/wire.md, "Platform identity").
fn documented_bytes(spec: &PlatformSpec) -> Vec<u8> {
    let mut out = b"sgp-platform-sha256-v1\0".to_vec();
    let put = |out: &mut Vec<u8>, v: f64| out.extend_from_slice(&v.to_le_bytes());
    put(&mut out, spec.gravity);
    put(&mut out, spec.platform_mass);
    let m = spec.platform_inertia;
    for r in 0..3 {
        for c in 0..3 {
            put(&mut out, 0.5 * (m[r][c] + m[c][r]));
        }
    }
    for v in [spec.cylinder_mass, spec.cylinder_com] {
        put(&mut out, v);
    }
    spec.cylinder_inertia.iter().for_each(|v| put(&mut out, *v));
    for v in [spec.piston_mass, spec.piston_com] {
        put(&mut out, v);
    }
    spec.piston_inertia.iter().for_each(|v| put(&mut out, *v));
    match spec.stroke {
        None => out.push(0),
        Some([lo, hi]) => {
            out.push(1);
            put(&mut out, lo);
            put(&mut out, hi);
        }
    }
    for j in spec.base.iter().chain(&spec.platform) {
        j.iter().for_each(|v| put(&mut out, *v));
    }
    match spec.home {
        None => out.push(0),
        Some(x) => {
            out.push(1);
            x.iter().for_each(|v| put(&mut out, *v));
        }
    }
    out
}

/// Every number of a spec, by its TOML path, for editing one at a time. The
/// platform inertia's off-diagonal entries come as pairs ([r][c] and [c][r]
/// together): changing one alone by one ulp is (correctly) rounded away by
/// the symmetrization when the entry is 0.
fn numbers(spec: &mut PlatformSpec) -> Vec<(String, Vec<&mut f64>)> {
    let mut out: Vec<(String, Vec<&mut f64>)> = Vec::new();
    out.push(("gravity".into(), vec![&mut spec.gravity]));
    out.push(("platform.mass".into(), vec![&mut spec.platform_mass]));
    let [r0, r1, r2] = &mut spec.platform_inertia;
    let [m00, m01, m02] = r0;
    let [m10, m11, m12] = r1;
    let [m20, m21, m22] = r2;
    out.push(("platform.inertia[0][0]".into(), vec![m00]));
    out.push(("platform.inertia[1][1]".into(), vec![m11]));
    out.push(("platform.inertia[2][2]".into(), vec![m22]));
    out.push(("platform.inertia[0][1]".into(), vec![m01, m10]));
    out.push(("platform.inertia[0][2]".into(), vec![m02, m20]));
    out.push(("platform.inertia[1][2]".into(), vec![m12, m21]));
    out.push(("limb.cylinder_mass".into(), vec![&mut spec.cylinder_mass]));
    out.push(("limb.cylinder_com".into(), vec![&mut spec.cylinder_com]));
    for (k, v) in spec.cylinder_inertia.iter_mut().enumerate() {
        out.push((format!("limb.cylinder_inertia[{k}]"), vec![v]));
    }
    out.push(("limb.piston_mass".into(), vec![&mut spec.piston_mass]));
    out.push(("limb.piston_com".into(), vec![&mut spec.piston_com]));
    for (k, v) in spec.piston_inertia.iter_mut().enumerate() {
        out.push((format!("limb.piston_inertia[{k}]"), vec![v]));
    }
    if let Some(s) = &mut spec.stroke {
        for (k, v) in s.iter_mut().enumerate() {
            out.push((format!("limb.stroke[{k}]"), vec![v]));
        }
    }
    for (list, joints) in [("base", &mut spec.base), ("platform", &mut spec.platform)] {
        for (i, j) in joints.iter_mut().enumerate() {
            for (k, v) in j.iter_mut().enumerate() {
                out.push((format!("joints.{list}[{i}][{k}]"), vec![v]));
            }
        }
    }
    if let Some(h) = &mut spec.home {
        for (k, v) in h.iter_mut().enumerate() {
            out.push((format!("home.pose[{k}]"), vec![v]));
        }
    }
    out
}

/// How many numbers [`numbers`] lists for a spec with a stroke and a home:
/// 2 + 6 inertia groups + 10 limb + 2 stroke + 36 joints + 6 home.
const NUMBERS: usize = 62;

#[test]
fn the_preset_and_its_file_have_one_hash() {
    let preset = Platform::preset("tsai2000").unwrap();
    assert_eq!(content_hash(&preset), content_hash(&platform("tsai2000")));
    assert_eq!(preset.content_hash(), content_hash(&preset));
}

#[test]
fn the_pinned_hashes_hold() {
    assert_eq!(HASH_SCHEME, "sgp-platform-sha256-v1");
    assert_eq!(platform("tsai2000").content_hash().to_string(), TSAI2000_HASH);
    assert_eq!(platform("desk6").content_hash().to_string(), DESK6_HASH);
    assert_eq!(hash_of(&full_spec("desk6")).to_string(), DESK6_STROKE_HOME_HASH);
}

#[test]
fn docs_wire_md_documents_the_scheme_and_the_pinned_hashes() {
    let doc = include_str!("../../../docs/wire.md");
    let section = doc.split("## Platform identity").nth(1).expect("docs/wire.md lacks `## Platform identity`");
    assert!(section.contains(&format!("Scheme `{HASH_SCHEME}`")));
    for h in [TSAI2000_HASH, DESK6_HASH, DESK6_STROKE_HOME_HASH] {
        assert!(section.contains(&format!("`{h}`")), "docs/wire.md lacks the pinned hash {h}");
    }
    assert!(section.contains("481 bytes without a stroke and a home, 545 with both"));
}

#[test]
fn the_bytes_are_the_documented_layout() {
    for name in ["tsai2000", "desk6"] {
        let plain = platform(name);
        let bytes = canonical_bytes(&plain);
        assert_eq!(bytes.len(), 481, "{name}");
        assert_eq!(bytes, documented_bytes(&plain.spec()), "{name}");
        let full = Platform::new(&full_spec(name)).unwrap();
        let bytes = canonical_bytes(&full);
        assert_eq!(bytes.len(), 545, "{name}");
        assert_eq!(bytes, documented_bytes(&full_spec(name)), "{name}");
        assert!(bytes.starts_with(HASH_SCHEME.as_bytes()));
    }
}

#[test]
fn the_inertia_is_hashed_as_validated() {
    // An asymmetry within the tolerance: the model (and so the hash) holds
    // 0.5 * (a + b), the same whichever entry carries it.
    let mut spec = platform("desk6").spec();
    let a = spec.platform_inertia[0][1];
    let b = a.next_up().next_up().next_up();
    spec.platform_inertia[0][1] = b;
    let one = Platform::new(&spec).unwrap();
    spec.platform_inertia[0][1] = a;
    spec.platform_inertia[1][0] = b;
    let other = Platform::new(&spec).unwrap();
    assert_eq!(content_hash(&one), content_hash(&other));
    assert_ne!(content_hash(&one), platform("desk6").content_hash());
    assert_eq!(one.inertia()[(0, 1)], 0.5 * (a + b));
    assert_eq!(canonical_bytes(&one), documented_bytes(&spec));
}

#[test]
fn every_number_changed_by_one_ulp_changes_the_hash() {
    for name in ["tsai2000", "desk6"] {
        let base = full_spec(name);
        let base_hash = hash_of(&base);
        let mut seen = HashSet::from([base_hash]);
        let count = numbers(&mut base.clone()).len();
        assert_eq!(count, NUMBERS, "{name}");
        for k in 0..count {
            let mut spec = base.clone();
            let (key, values) = numbers(&mut spec).swap_remove(k);
            for v in values {
                *v = v.next_up();
            }
            let model = Platform::new(&spec).unwrap_or_else(|e| panic!("{name}: {key} one ulp up: {e}"));
            assert_ne!(model, Platform::new(&base).unwrap(), "{name}: {key}: the model did not change");
            let h = content_hash(&model);
            assert_ne!(h, base_hash, "{name}: {key} changed by one ulp leaves the hash");
            assert!(seen.insert(h), "{name}: {key}: the hash of another edit");
        }
    }
}

#[test]
fn the_name_and_the_payload_do_not_change_it() {
    for name in ["tsai2000", "desk6"] {
        let spec = full_spec(name);
        let want = hash_of(&spec);
        let mut other = spec.clone();
        other.name = "something else".into();
        assert_eq!(hash_of(&other), want, "{name}: the name");
        other.payload_mass = Some(0.6);
        let model = Platform::new(&other).unwrap();
        assert_eq!(model.payload_mass(), 0.6);
        assert_eq!(content_hash(&model), want, "{name}: the payload");
    }
}

#[test]
fn the_spelling_of_the_file_does_not_change_it() {
    let text = std::fs::read_to_string(data_dir().join("desk6.toml")).unwrap();
    let want = platform("desk6").content_hash();
    let respelled = text
        .replacen("name = \"desk6\"", "format = 1\nname = \"renamed\"  # a comment", 1)
        .replacen("mass = 3.0", "mass = 3", 1)
        .replacen("gravity = 9.81", "gravity = 981e-2", 1)
        .replace("\n  [", "\n[");
    assert_ne!(respelled, text);
    let model = parse_platform(&format!("{respelled}\n[payload]\nmass = 0.5\n"), "respelled.toml").unwrap();
    assert_eq!(model.content_hash(), want);
}

#[test]
fn adding_a_stroke_or_a_home_changes_it() {
    for name in ["tsai2000", "desk6"] {
        let (stroke, home) = stroke_and_home(name);
        let plain = platform(name).spec();
        let mut with_stroke = plain.clone();
        with_stroke.stroke = Some(stroke);
        let mut with_home = plain.clone();
        with_home.home = Some(home);
        let hashes = [&plain, &with_stroke, &with_home, &full_spec(name)].map(hash_of);
        assert_eq!(HashSet::from(hashes).len(), 4, "{name}: {hashes:?}");
    }
}

#[test]
fn the_hash_prints_as_lowercase_hex_and_parses_back() {
    let h = platform("desk6").content_hash();
    let text = h.to_string();
    assert_eq!(text.len(), 64);
    assert!(text.bytes().all(|c| c.is_ascii_digit() || (b'a'..=b'f').contains(&c)), "{text}");
    assert_eq!(text.parse::<PlatformHash>(), Ok(h));
    assert_eq!(text.to_uppercase().parse::<PlatformHash>(), Ok(h));
    for bad in ["", &text[1..], &format!("{text}0"), &text.replacen(&text[..1], "g", 1), &format!("+{}", &text[1..])] {
        assert!(bad.parse::<PlatformHash>().is_err(), "{bad:?}");
    }
}
