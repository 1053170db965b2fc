//! `sgp solve` end to end, with the real binary: output against the
//! reference, exit codes, error messages, plots.

use std::path::PathBuf;
use std::process::Command;

mod common;
use common::{data, parse_bytes, sgp, tmp};

/// Compares an `sgp solve` output with a reference `*_out.csv`: same
/// columns plus `status`, every row ok, <= 1e-9 relative per column.
fn check_against_reference(out: &[u8], reference: &str) {
    let (header, rows) = parse_bytes(out);
    let (ref_header, ref_rows) = parse_bytes(&std::fs::read(data(reference)).unwrap());
    assert_eq!(header[..header.len() - 1], ref_header[..]);
    assert_eq!(header.last().unwrap(), "status");
    assert_eq!(rows.len(), ref_rows.len());
    for c in 0..ref_header.len() {
        let scale = ref_rows.iter().map(|r| r[c].parse::<f64>().unwrap().abs()).fold(1e-300, f64::max);
        for (got, want) in rows.iter().zip(&ref_rows) {
            assert_eq!(got.last().unwrap(), "ok");
            let (g, w) = (got[c].parse::<f64>().unwrap(), want[c].parse::<f64>().unwrap());
            assert!((g - w).abs() <= 1e-9 * scale, "{reference} column {}: {g} vs {w}", ref_header[c]);
        }
    }
}

#[test]
fn built_in_cases_match_the_reference() {
    for case in 1..=7 {
        for solver in ["substructure", "dense"] {
            let out = sgp(&["solve", "--case", &case.to_string(), "--solver", solver]);
            assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
            check_against_reference(&out.stdout, &format!("case{case}_out.csv"));
        }
    }
}

#[test]
fn trajectory_files_on_a_platform_file_match_the_reference() {
    let out = sgp(&[
        "solve",
        "--platform",
        data("desk6.toml").to_str().unwrap(),
        "--trajectory",
        data("p1.csv").to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    check_against_reference(&out.stdout, "p1_out.csv");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("samples: 401 (401 ok, 0 failed)"), "{stderr}");
    assert!(stderr.contains("limb 6:"), "{stderr}");
}

#[test]
fn samples_and_out_file() {
    let path = tmp("c3.csv");
    let out = sgp(&["solve", "--case", "3", "--samples", "11", "--out", path.to_str().unwrap()]);
    assert!(out.status.success());
    assert!(out.stdout.is_empty());
    let (_, rows) = parse_bytes(&std::fs::read(&path).unwrap());
    assert_eq!(rows.len(), 11);
    let last_t: f64 = rows[10][0].parse().unwrap();
    assert!((last_t - 2.0 * std::f64::consts::PI / 3.0).abs() < 1e-15);
}

#[test]
fn infeasible_samples_are_written_with_their_status_and_exit_1() {
    let mut text = std::fs::read_to_string(data("static.csv")).unwrap();
    // A sample with NaN, and one with every limb horizontal (singular).
    text += "5.0,nan,0,1,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0\n";
    text += "6.0,-1.5,0,0.4,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0\n";
    let path = tmp("bad-samples.csv");
    std::fs::write(&path, text).unwrap();
    let out = sgp(&["solve", "--trajectory", path.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(1), "{}", String::from_utf8_lossy(&out.stderr));
    let (_, rows) = parse_bytes(&out.stdout);
    assert_eq!(rows.len(), 7);
    assert_eq!(rows[5].last().unwrap(), "non_finite_input");
    assert_eq!(rows[6].last().unwrap(), "singular_pose");
    assert!(rows[5][1..25].iter().all(String::is_empty));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("non_finite_input: 1") && stderr.contains("singular_pose: 1"), "{stderr}");
}

#[test]
fn malformed_csv_names_file_line_and_field_and_exits_2() {
    let mut text = std::fs::read_to_string(data("case1.csv")).unwrap();
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    let mut fields: Vec<&str> = lines[3].split(',').collect();
    fields[4] = "zero"; // the `phi_x` column
    lines[3] = fields.join(",");
    text = lines.join("\n");
    let path = tmp("malformed.csv");
    std::fs::write(&path, text).unwrap();
    let out = sgp(&["solve", "--trajectory", path.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&out.stderr);
    let want = format!("{}:4: field `phi_x` = `zero` is not a number", path.display());
    assert!(stderr.contains(&want), "{stderr}");
}

#[test]
fn malformed_toml_names_file_line_and_key_and_exits_2() {
    let text = std::fs::read_to_string(data("desk6.toml")).unwrap().replace("mass = 3.0", "mass = -3.0");
    let path = tmp("bad.toml");
    std::fs::write(&path, &text).unwrap();
    let out = sgp(&["solve", "--platform", path.to_str().unwrap(), "--case", "1"]);
    assert_eq!(out.status.code(), Some(2));
    let line = text.lines().position(|l| l.starts_with("mass = -3.0")).unwrap() + 1;
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains(&format!("{}:{line}: `platform.mass` must be > 0 kg", path.display())), "{stderr}");
}

#[test]
fn unknown_platform_and_bad_usage_exit_2() {
    assert_eq!(sgp(&["solve", "--platform", "nope", "--case", "1"]).status.code(), Some(2));
    assert_eq!(sgp(&["solve", "--case", "8"]).status.code(), Some(2));
    assert_eq!(sgp(&["solve"]).status.code(), Some(2));
    assert_eq!(sgp(&["solve", "--case", "1", "--plot", "x.pdf"]).status.code(), Some(2));
}

#[test]
fn plots_are_written_as_svg_and_png() {
    let svg = tmp("case2.svg");
    let png = tmp("case2.png");
    for p in [&svg, &png] {
        let out =
            sgp(&["solve", "--case", "2", "--out", tmp("c2.csv").to_str().unwrap(), "--plot", p.to_str().unwrap()]);
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    }
    let text = std::fs::read_to_string(&svg).unwrap();
    assert!(text.starts_with("<svg"));
    for label in ["time t (s)", "input force tau_i (N)", "|lambda_i| = |F_i on the platform| (N)", "tau6"] {
        assert!(text.contains(label), "svg lacks {label}");
    }
    let bytes = std::fs::read(&png).unwrap();
    assert_eq!(&bytes[1..4], b"PNG");
    assert!(bytes.len() > 20_000, "png too small to hold the curves: {}", bytes.len());
}

#[test]
fn a_missing_input_file_exits_2_and_a_missing_output_directory_4() {
    let out = sgp(&["solve", "--trajectory", "nope-no-such-file.csv"]);
    assert_eq!(out.status.code(), Some(2), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(String::from_utf8_lossy(&out.stderr).contains("nope-no-such-file.csv"));
    let out = sgp(&["solve", "--platform", "nope-no-such-file.toml", "--case", "1"]);
    assert_eq!(out.status.code(), Some(2), "{}", String::from_utf8_lossy(&out.stderr));
    let out = sgp(&["solve", "--case", "1", "--out", "/nonexistent-sgp-dir/x.csv"]);
    assert_eq!(out.status.code(), Some(4), "{}", String::from_utf8_lossy(&out.stderr));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("--out /nonexistent-sgp-dir/x.csv: cannot create the output file: the directory /nonexistent-sgp-dir does not exist"),
        "{stderr}"
    );
}

#[test]
fn a_plot_in_a_missing_directory_fails_before_solving_with_exit_4() {
    let csv = tmp("plot-dir.csv");
    let _ = std::fs::remove_file(&csv);
    let out = sgp(&["solve", "--case", "1", "--out", csv.to_str().unwrap(), "--plot", "/nonexistent-sgp-dir/x.png"]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(4), "{stderr}");
    assert!(!csv.exists(), "the CSV was written before the plot's directory was checked");
    assert!(stderr.contains("/nonexistent-sgp-dir/x.png") && stderr.contains("does not exist"), "{stderr}");
    assert!(!stderr.contains("Os {") && !stderr.contains("limb 1"), "{stderr}");
}

#[test]
fn the_timeout_covers_the_connect_to_a_missing_daemon() {
    let service = format!("sgp-cli-test/no-daemon-{}", std::process::id());
    let started = std::time::Instant::now();
    let out = sgp(&["solve", "--case", "1", "--remote", "--service", &service, "--timeout-ms", "100"]);
    let took = started.elapsed();
    assert_eq!(out.status.code(), Some(4), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(took < std::time::Duration::from_millis(1500), "took {took:?} to give up");
}

#[test]
fn every_help_shows_the_exit_code_table() {
    for cmd in ["solve", "demo", "load", "wire", "bench"] {
        let out = sgp(&[cmd, "--help"]);
        let text = String::from_utf8_lossy(&out.stdout);
        assert!(out.status.success() && text.contains("Exit codes (sgp and sgpd):"), "sgp {cmd} --help:\n{text}");
        assert!(text.contains("5  an answer lost"), "sgp {cmd} --help lacks code 5");
    }
}

/// tsai2000.toml with `table` appended, written to a temporary file.
fn tsai_with(name: &str, table: &str) -> PathBuf {
    let text = std::fs::read_to_string(data("tsai2000.toml")).unwrap();
    let path = tmp(name);
    std::fs::write(&path, format!("{text}\n{table}")).unwrap();
    path
}

/// Every new status: a platform whose `[limits]` case 1 breaks gets the
/// limit's name, limb and value in the three extra columns beside an `ok`
/// row whose numbers are the plain platform's, byte for byte; the exit code
/// stays 0; without a broken limit the columns are empty.
#[test]
fn each_limit_is_a_warning_beside_an_ok_row() {
    let plain = sgp(&["solve", "--case", "1"]);
    assert!(plain.status.success());
    let plain = String::from_utf8(plain.stdout).unwrap();
    let cases = [
        ("force", "force = [-12.0, 14.0]", "force_limit", 14.0, true),
        ("speed", "speed_max = 0.9", "speed_limit", 0.9, true),
        ("ujoint", "universal_joint_max = 1.2", "universal_joint_limit", 1.2, true),
        ("sjoint", "spherical_joint_max = 1.2", "spherical_joint_limit", 1.2, true),
        ("collision", "limb_distance_min = 0.31", "limb_collision", 0.31, false),
        ("loose", "force_max = 100.0\nlimb_distance_min = 0.01", "", 0.0, false),
    ];
    for (name, table, kind, bound, above) in cases {
        let plat = tsai_with(&format!("{name}.toml"), &format!("[limits]\n{table}\n"));
        let out = sgp(&["solve", "--case", "1", "--platform", plat.to_str().unwrap()]);
        assert_eq!(out.status.code(), Some(0), "{name}: {}", String::from_utf8_lossy(&out.stderr));
        let text = String::from_utf8(out.stdout).unwrap();
        let mut flagged = 0;
        for (got, want) in text.lines().zip(plain.lines()) {
            let (head, tail) = got.split_at(want.len());
            assert_eq!(head, want, "{name}: the numbers differ from the platform without limits");
            let extra: Vec<&str> = tail.strip_prefix(',').unwrap_or(tail).split(',').collect();
            if want.starts_with("t,") {
                assert_eq!(extra, ["limit", "limit_limb", "limit_value"]);
                continue;
            }
            assert_eq!(extra.len(), 3, "{name}: {got}");
            if extra[0].is_empty() {
                assert_eq!(extra, ["", "", ""]);
                continue;
            }
            flagged += 1;
            assert_eq!(extra[0], kind, "{name}: {got}");
            let limb: usize = extra[1].parse().unwrap();
            let value: f64 = extra[2].parse().unwrap();
            assert!((1..=6).contains(&limb));
            // The value is past the bound, on the side the limit names.
            assert!(if above { value.abs() > bound } else { value < bound }, "{name}: {value} vs {bound}");
            if name == "force" {
                let tau: f64 = want.split(',').nth(limb).unwrap().parse().unwrap();
                assert_eq!(tau, value, "the force limit's value is the row's tau");
            }
        }
        assert_eq!(flagged > 0, !kind.is_empty(), "{name}: {flagged} rows flagged");
        if name == "collision" {
            assert_eq!(flagged, 201, "limbs 1 and 2 are 0.3 m apart all along");
        }
        let summary = String::from_utf8_lossy(&out.stderr);
        let expect =
            if kind.is_empty() { "limits: none broken".to_string() } else { format!("  {kind}: {flagged} (first at") };
        assert!(summary.contains(&expect), "{name}: {summary}");
    }
}

/// A platform without `[limits]`: no extra column, no limits line in the summary.
#[test]
fn without_limits_the_output_has_no_limit_columns() {
    let out = sgp(&["solve", "--case", "6", "--platform", data("desk6.toml").to_str().unwrap()]);
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(text.lines().next().unwrap().ends_with(",fz6,status"));
    assert!(!String::from_utf8_lossy(&out.stderr).contains("limits"));
}

/// The documented maximum `--samples 100000000` streams its rows: under a
/// 2 GB address-space limit (the samples alone would need 15 GB) the first
/// rows arrive, and the run ends quietly when the reader goes away.
#[test]
fn the_most_samples_stream_in_constant_memory() {
    use std::io::{BufRead, BufReader};
    let sgp = env!("CARGO_BIN_EXE_sgp");
    let mut child = Command::new("sh")
        .args(["-c", "ulimit -v 2000000 && exec \"$0\" solve --case 1 --samples 100000000", sgp])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let mut lines = BufReader::new(child.stdout.take().unwrap()).lines();
    let header = lines.next().expect("a header").unwrap();
    assert!(header.starts_with("t,tau1,"), "{header}");
    for k in 0..3 {
        let row = lines.next().unwrap_or_else(|| panic!("row {k} missing")).unwrap();
        assert!(row.ends_with(",ok"), "{row}");
    }
    drop(lines);
    let out = child.wait_with_output().unwrap();
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
    // A plot of that many samples is refused before anything is solved.
    let o = Command::new(sgp)
        .args(["solve", "--case", "1", "--samples", "100000000", "--plot", "/tmp/x.svg", "--out", "/dev/null"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--plot draws at most 1000000 samples"));
}

#[test]
fn a_bad_zenoh_endpoint_is_a_usage_error_naming_its_option() {
    // Refused by the value parser before anything connects: exit 2 (the
    // exit table's usage), for the remote commands, the bridge and the bench.
    for args in [
        &["solve", "--case", "1", "--remote", "--zenoh", "tcp/"][..],
        &["fk", "--lengths", "x.csv", "--remote", "--zenoh", "127.0.0.1:7447"],
        &["bridge", "zenoh", "--listen", "nowhere"],
        &["bridge", "zenoh", "--connect", "tcp/"],
        &["bench", "--zenoh", "udp"],
    ] {
        let out = sgp(args);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains("is not a Zenoh endpoint (for instance tcp/127.0.0.1:7447)"), "{args:?}: {err}");
        assert!(err.contains("<ENDPOINT>'"), "{args:?} names no option: {err}");
    }
}

/// The summary's limits against the library: case 6 on tsai2000 with
/// limits breaks three kinds; each line counts the samples of its kind
/// (the output's `limit` column), starts at the first of them, and names a
/// limb and value only where that sample's first breach is of its kind
/// (`sgp_core::limits::check`). One breaching sample alone is "broken" too.
#[test]
fn the_summary_lists_each_limit_broken_as_the_library_finds_it() {
    let plat = data("tsai2000_limits.toml");
    let model = sgp_core::platform_file::load_platform(plat.to_str().unwrap()).unwrap();
    let samples = sgp_core::Case::new(6).unwrap().samples(201);
    let out = sgp(&["solve", "--platform", plat.to_str().unwrap(), "--case", "6"]);
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    let (header, rows) = parse_bytes(&out.stdout);
    let limit = header.iter().position(|h| h == "limit").unwrap();
    assert!(err.contains("limits: broken (samples, first)"), "{err}");
    let mut ws = sgp_core::Workspace::new(&model);
    let mut kinds = 0;
    for kind in sgp_core::limits::LimitKind::ALL {
        let breaking: Vec<usize> =
            (0..rows.len()).filter(|&k| rows[k][limit].split('+').any(|n| n == kind.name())).collect();
        let Some(&first) = breaking.first() else { continue };
        kinds += 1;
        let s = &samples[first];
        sgp_core::substructure::solve(&model, &mut ws, s).unwrap();
        let check = sgp_core::limits::check(&model, &s.x, ws.solution());
        let at = match check.first.filter(|b| b.kind == kind) {
            Some(b) => format!(", limb {}: {} {}", b.limb, b.value, kind.unit()),
            None => String::new(),
        };
        let line = format!("  {}: {} (first at t = {} s{at})\n", kind.name(), breaking.len(), s.t);
        assert!(err.contains(&line), "want {line:?} in {err}");
    }
    assert!(kinds >= 2, "case 6 breaks {kinds} kinds: the check above says little");
    assert!(err.lines().filter(|l| l.contains("(first at t = ") && !l.contains(", limb ")).count() > 0, "{err}");
    // The first force breach alone, between two samples within every limit.
    let force = rows.iter().position(|r| r[limit] == "force_limit").expect("a sample breaking the force limit only");
    let file = tmp("one-breach.csv");
    let mut text = Vec::new();
    sgp_core::trajectory::write_trajectory(&mut text, &[samples[0], samples[force], samples[1]]).unwrap();
    std::fs::write(&file, text).unwrap();
    let out = sgp(&["solve", "--platform", plat.to_str().unwrap(), "--trajectory", file.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("limits: broken (samples, first)") && err.contains("  force_limit: 1 (first at t = "),
        "{err}"
    );
}

/// Failed samples: counted, by status, and the first one named with its t.
#[test]
fn the_summary_counts_the_failures_and_names_the_first() {
    let mut samples = sgp_core::Case::new(1).unwrap().samples(21);
    samples[5].x[2] = f64::NAN;
    samples[9].x[4] = std::f64::consts::FRAC_PI_2;
    samples[14].xd[0] = f64::INFINITY;
    let file = tmp("three-failures.csv");
    let mut text = Vec::new();
    sgp_core::trajectory::write_trajectory(&mut text, &samples).unwrap();
    std::fs::write(&file, text).unwrap();
    let out = sgp(&["solve", "--trajectory", file.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("samples: 21 (18 ok, 3 failed)"), "{err}");
    assert!(err.contains("  non_finite_input: 2\n") && err.contains("  pitch_singular: 1\n"), "{err}");
    assert!(err.contains(&format!("  first failure at t = {} s: ", samples[5].t)), "{err}");
}
