//! The 5-second version of `scripts/soak.sh` (the full one is 8 clients x
//! 1 kHz x 60 s, or an hour): the script itself, on the binaries of this
//! build, with mixed kinds and windows (inverse x 1, forward x 8, fk x 32,
//! inverse x 64).

use std::process::Command;

use sgp_tests::{bin, Scope, ROOT_ENV};

#[test]
fn a_five_second_soak_loses_nothing() {
    // The script's daemon and clients inherit the root.
    let scope = Scope::new("soak").serial(120);
    let bin_dir = bin("sgpd").parent().unwrap().to_path_buf();
    let script = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../scripts/soak.sh");
    let out = Command::new("bash")
        .arg(script)
        .args(["--clients", "4", "--rate", "500", "--duration", "5", "--mixed"])
        .env("SGP_BIN_DIR", &bin_dir)
        .env(ROOT_ENV, scope.root())
        .output()
        .expect("run scripts/soak.sh");
    let report = String::from_utf8_lossy(&out.stdout).into_owned();
    println!("{report}");
    assert!(out.status.success(), "{report}\n{}", String::from_utf8_lossy(&out.stderr));
    let line = |key: &str| -> u64 {
        let l = report.lines().find(|l| l.starts_with(key)).unwrap_or_else(|| panic!("no `{key}` in the report"));
        l[key.len()..].split_whitespace().next().unwrap().parse().unwrap()
    };
    // Paced by absolute deadlines for 5 s: 2500 requests per client, give
    // or take the last cycle, of 1 + 8 + 32 + 64 samples.
    let requests = line("requests");
    assert!((4 * 2490..=4 * 2501).contains(&requests), "requests {requests}");
    assert!((2490 * 105..=2501 * 105).contains(&line("sent")), "sent {}", line("sent"));
    assert_eq!(line("answered"), line("sent"));
    for want in ["inverse x  1", "forward x  8", "     fk x 32", "inverse x 64"] {
        assert!(report.contains(want), "no client `{want}` in the report");
    }
    for key in ["lost", "duplicated", "mis-routed", "wrong"] {
        assert_eq!(line(key), 0, "{key}");
    }
    assert!(report.contains("daemon RSS  start") && report.contains("daemon shm  start"));
}
