//! `sgp platform` end to end, with the real binary: the name, scheme and
//! content hash as text and as JSON, the summary, the exit code of a bad
//! platform.

use sgp_core::identity::HASH_SCHEME;
use sgp_core::platform_file::load_platform;

mod common;
use common::{data, sgp, stderr, stdout};

/// The pinned hashes (also in shared/core/tests/identity.rs).
const TSAI2000_HASH: &str = "2a4bcacadc4927a48836732d9568dc3ec1d0d6ded4f49487d0023b5e10d0a27d";
const DESK6_HASH: &str = "fd5b9b67bd4cc3d94014b1a059c01b945ad8231be8b1f578fdf25bd88da9dcd6";

/// The JSON object `sgp args` prints, and its text.
fn json_text(args: &[&str]) -> (serde_json::Value, String) {
    let out = sgp(args);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let text = stdout(&out);
    assert_eq!(text.lines().count(), 1, "one JSON object on one line: {text}");
    (serde_json::from_str(&text).unwrap_or_else(|e| panic!("{e}: {text}")), text)
}

fn json(args: &[&str]) -> serde_json::Value {
    json_text(args).0
}

#[test]
fn the_text_report_names_the_platform_and_its_hash() {
    let out = sgp(&["platform"]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let text = stdout(&out);
    let line = |key: &str| {
        text.lines()
            .find_map(|l| l.strip_prefix(&format!("{key}:")).map(str::trim))
            .unwrap_or_else(|| panic!("no {key}: line in\n{text}"))
            .to_string()
    };
    assert_eq!(line("name"), "tsai2000");
    assert_eq!(line("scheme"), HASH_SCHEME);
    assert_eq!(line("hash"), TSAI2000_HASH);
    assert_eq!(line("mass"), "1.5 kg platform, 6 limbs of 0.1 + 0.1 kg (cylinder + piston), g = 9.8 m/s^2");
    assert!(line("radius").ends_with("m (max |b_i|)"), "{text}");
    assert_eq!(line("stroke"), "none");
    assert!(line("home").starts_with("none"), "{text}");
    assert!(!text.contains("payload:"), "{text}");
    // The preset and its file are one platform.
    let file = sgp(&["platform", "--platform", data("tsai2000.toml").to_str().unwrap()]);
    assert_eq!(stdout(&file), text);
}

#[test]
fn the_json_report_holds_name_scheme_hash_and_the_summary() {
    let path = data("desk6.toml");
    let (j, text) = json_text(&["platform", "--platform", path.to_str().unwrap(), "--json"]);
    assert_eq!(j["name"], "desk6");
    assert_eq!(j["scheme"], HASH_SCHEME);
    assert_eq!(j["hash"], DESK6_HASH);
    let model = load_platform(path.to_str().unwrap()).unwrap();
    assert_eq!(j["hash"], model.content_hash().to_string());
    assert_eq!(j["mass"], 3.0);
    assert_eq!(j["cylinder_mass"], 0.3);
    assert_eq!(j["piston_mass"], 0.15);
    // Full precision (serde_json's reader may be 1 ulp off: compare the text).
    assert!(text.contains(&format!("\"radius\":{:?},", model.radius())), "{text}");
    assert_eq!(j["gravity"], 9.81);
    assert!(j["stroke"].is_null() && j["home"].is_null(), "{j}");
    assert_eq!(j["payload_mass"], 0.0);
    assert_eq!(json(&["platform", "--json"])["hash"], TSAI2000_HASH);
}

#[test]
fn a_stroke_and_a_home_change_the_hash_and_a_payload_does_not() {
    let text = std::fs::read_to_string(data("desk6.toml")).unwrap();
    let dir = std::env::temp_dir().join(format!("sgp-cli-platform-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let write = |name: &str, text: &str| {
        let p = dir.join(name);
        std::fs::write(&p, text).unwrap();
        p.to_str().unwrap().to_string()
    };
    let stroked = text.replacen("[joints]", "stroke = [0.12, 0.3]\n\n[joints]", 1);
    let full = format!("{stroked}\n[home]\npose = [0.001, -0.002, 0.2, 0.01, -0.02, 0.03]\n");
    let loaded = format!("{full}\n[payload]\nmass = 0.6\n");
    let [full, loaded] = [("full.toml", &full), ("loaded.toml", &loaded)].map(|(n, t)| write(n, t));
    let j = json(&["platform", "--platform", &full, "--json"]);
    assert_eq!(j["hash"], "5d9cc2d19386548a89ab1298f915a69fe665691804980d5080fc25bef9cd145f");
    assert_eq!(j["stroke"], serde_json::json!([0.12, 0.3]));
    assert_eq!(j["home"], serde_json::json!([0.001, -0.002, 0.2, 0.01, -0.02, 0.03]));
    let l = json(&["platform", "--platform", &loaded, "--json"]);
    assert_eq!(l["hash"], j["hash"]);
    assert_eq!(l["payload_mass"], 0.6);
    let out = sgp(&["platform", "--platform", &loaded]);
    let report = stdout(&out);
    assert!(report.contains("stroke:  [0.12, 0.3] m\n"), "{report}");
    assert!(report.contains("home:    [0.001, -0.002, 0.2, 0.01, -0.02, 0.03] (m, rad)\n"), "{report}");
    assert!(report.contains("payload: 0.6 kg (sgp simulate's what-if, not hashed)\n"), "{report}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_bad_platform_is_bad_input() {
    for (arg, needle) in [
        ("nosuch", "neither a built-in platform"),
        ("/nonexistent/p.toml", "cannot read"),
        (data("malformed").join("bad_stroke.toml").to_str().unwrap(), ":15: `limb.stroke` must satisfy"),
        (data("malformed").join("empty.toml").to_str().unwrap(), "missing field `name`"),
    ] {
        let out = sgp(&["platform", "--platform", arg, "--json"]);
        assert_eq!(out.status.code(), Some(i32::from(sgp_ipc::exit::BAD_INPUT)), "{arg}: {}", stderr(&out));
        assert!(out.stdout.is_empty());
        assert!(stderr(&out).contains(needle), "{arg}: {}", stderr(&out));
    }
    let text = std::fs::read_to_string(data("desk6.toml")).unwrap().replacen("mass = 3.0", "mass = -3.0", 1);
    let path = std::env::temp_dir().join(format!("sgp-cli-platform-bad-{}.toml", std::process::id()));
    std::fs::write(&path, text).unwrap();
    let out = sgp(&["platform", "--platform", path.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    assert!(stderr(&out).contains("`platform.mass` must be > 0 kg"), "{}", stderr(&out));
    let _ = std::fs::remove_file(&path);
}
