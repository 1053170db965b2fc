//! Malformed platform files and trajectory CSVs, through the real `sgp`
//! binary: each gives its clear error (file, line, field) and exit code 2;
//! huge files too, without running out of memory or time.

use std::path::PathBuf;
use std::time::{Duration, Instant};

use sgp_tests::{data, sgp, watchdog};

fn corpus() -> Vec<(PathBuf, String)> {
    let text = std::fs::read_to_string(data("malformed/EXPECTED.tsv")).unwrap();
    text.lines()
        .map(|l| {
            let (file, want) = l.split_once('\t').expect("file<TAB>message");
            (data(&format!("malformed/{file}")), want.to_string())
        })
        .collect()
}

#[test]
fn every_broken_file_gets_its_clear_error_and_exit_2() {
    let _watchdog = watchdog("malformed", 120);
    let files = corpus();
    assert!(files.len() >= 25, "corpus too small: {}", files.len());
    for (path, want) in files {
        let p = path.to_str().unwrap();
        let args: Vec<&str> = if p.ends_with(".toml") {
            vec!["solve", "--platform", p, "--case", "1"]
        } else {
            vec!["solve", "--trajectory", p]
        };
        let out = sgp(&args);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{p}: {stderr}");
        assert!(out.stdout.is_empty(), "{p}: wrote output");
        let expected = format!("error: {p}{want}");
        assert!(stderr.starts_with(&expected), "{p}:\n  got  {stderr}\n  want {expected}");
    }
    // Every file in the directory is in the manifest.
    let listed = std::fs::read_to_string(data("malformed/EXPECTED.tsv")).unwrap();
    for entry in std::fs::read_dir(data("malformed")).unwrap() {
        let name = entry.unwrap().file_name().into_string().unwrap();
        if name.ends_with(".toml") || name.ends_with(".csv") {
            assert!(listed.contains(&format!("{name}\t")), "{name} is not in EXPECTED.tsv");
        }
    }
}

#[test]
fn huge_files_fail_quickly_with_a_short_message() {
    let _watchdog = watchdog("huge", 120);
    let dir = std::env::temp_dir().join(format!("sgp-huge-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    // A 20 MB field in the second line (20 M digits would parse, as inf, and
    // get the sample a `non_finite_input` status; letters do not parse).
    let csv = dir.join("huge-field.csv");
    let header = std::fs::read_to_string(data("case1.csv")).unwrap().lines().next().unwrap().to_string();
    std::fs::write(&csv, format!("{header}\n{}{}\n", "x".repeat(20_000_000), ",0".repeat(18))).unwrap();
    // A platform listing 200,000 base joints.
    let toml = dir.join("huge-joints.toml");
    let desk = std::fs::read_to_string(data("desk6.toml")).unwrap();
    let many = "  [0.1, 0.2, 0.0],\n".repeat(200_000);
    std::fs::write(&toml, desk.replacen("base = [\n", &format!("base = [\n{many}"), 1)).unwrap();
    for (args, want) in [
        (
            vec!["solve", "--trajectory", csv.to_str().unwrap()],
            ":2: field `t` = `xxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxx` is not a number",
        ),
        (
            vec!["solve", "--platform", toml.to_str().unwrap(), "--case", "1"],
            "`joints.base` must list exactly 6 joints, found 200006",
        ),
    ] {
        let started = Instant::now();
        let out = sgp(&args);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{stderr}");
        assert!(stderr.contains(want), "{stderr}");
        assert!(stderr.len() < 400, "the message quotes too much: {} bytes", stderr.len());
        assert!(started.elapsed() < Duration::from_secs(30));
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn crlf_line_endings_and_blank_lines_are_accepted() {
    let text = std::fs::read_to_string(data("case2.csv")).unwrap().replace('\n', "\r\n") + "\r\n";
    let path = std::env::temp_dir().join(format!("sgp-crlf-{}.csv", std::process::id()));
    std::fs::write(&path, text).unwrap();
    let out = sgp(&["solve", "--trajectory", path.to_str().unwrap()]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let reference = sgp(&["solve", "--trajectory", data("case2.csv").to_str().unwrap()]);
    assert_eq!(out.stdout, reference.stdout);
    let _ = std::fs::remove_file(&path);
}
