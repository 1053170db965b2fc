//! `sgp retime` end to end, with the real binary: the retimed output, solved
//! again by `sgp solve` on a platform file with the same limits (and the
//! payload in its mass), within every limit; `--check`; infeasible paths and
//! malformed waypoints.

use std::path::PathBuf;

mod common;
use common::{data, sgp, stderr, tmp};

/// A platform file: `base` with `[limits]` appended and its platform mass
/// `mass` replaced by `heavier` (the payload carried in the mass, for
/// `sgp solve`, which has no payload option).
fn platform_file(name: &str, base: &str, limits: &str, mass: &str, heavier: &str) -> PathBuf {
    let mut t = std::fs::read_to_string(data(base)).unwrap();
    assert!(t.contains(mass), "{base} has no `{mass}`");
    t = t.replacen(mass, heavier, 1);
    if !limits.is_empty() {
        t = format!("{t}\n{limits}\n");
    }
    let p = tmp(name);
    std::fs::write(&p, t).unwrap();
    p
}

/// Runs `sgp solve` on the retimed file with `check` (a platform file
/// with limits): every sample ok, no limit broken, every |tau_i| <= force x (1 + 1e-6).
fn assert_solved_within(retimed: &std::path::Path, check: &std::path::Path, force: f64) -> usize {
    let out = sgp(&["solve", "--platform", check.to_str().unwrap(), "--trajectory", retimed.to_str().unwrap()]);
    assert!(out.status.success(), "{}", stderr(&out));
    let csv = String::from_utf8(out.stdout).unwrap();
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let (status, limit) = (col("status"), col("limit"));
    let mut rows = 0;
    for line in lines {
        let f: Vec<&str> = line.split(',').collect();
        assert_eq!(f[status], "ok", "{line}");
        assert_eq!(f[limit], "", "a limit broken: {line}");
        for i in 1..=6 {
            let tau: f64 = f[col(&format!("tau{i}"))].parse().unwrap();
            assert!(tau.abs() <= force * (1.0 + 1e-6), "tau{i} = {tau}");
        }
        rows += 1;
    }
    rows
}

#[test]
fn retimed_paths_solve_within_the_limits_on_both_platforms_with_and_without_payload() {
    let tsai_limits = "[limits]\nforce_max = 40.0\nspeed_max = 1.0";
    let desk_limits = ""; // desk6_limits.toml has its own: force = [-30, 40], speed_max = 0.6
    for (name, base, limits, mass, payload, heavier, force, sources) in [
        (
            "tsai",
            "tsai2000.toml",
            tsai_limits,
            "mass = 1.5",
            "0",
            "mass = 1.5",
            40.0,
            vec!["--case=1", "--case=4", "--trajectory=case7.csv"],
        ),
        (
            "tsai_heavy",
            "tsai2000.toml",
            tsai_limits,
            "mass = 1.5",
            "0.8",
            "mass = 2.3",
            40.0,
            vec!["--case=2", "--case=6"],
        ),
        (
            "desk",
            "desk6_limits.toml",
            desk_limits,
            "mass = 3.0",
            "0",
            "mass = 3.0",
            40.0,
            vec!["--trajectory=p1.csv", "--trajectory=p2.csv"],
        ),
        (
            "desk_heavy",
            "desk6_limits.toml",
            desk_limits,
            "mass = 3.0",
            "1.5",
            "mass = 4.5",
            40.0,
            vec!["--trajectory=p1.csv"],
        ),
    ] {
        let plain = platform_file(&format!("{name}_plain.toml"), base, limits, mass, mass);
        let check = platform_file(&format!("{name}_check.toml"), base, limits, mass, heavier);
        for source in sources {
            let source = match source.strip_prefix("--trajectory=") {
                Some(file) => format!("--trajectory={}", data(file).display()),
                None => source.to_string(),
            };
            let out_file = tmp(&format!("{name}_{}.csv", source.len()));
            #[rustfmt::skip]
            let out = sgp(&[
                "retime",
                "--platform", plain.to_str().unwrap(),
                &source,
                "--payload-mass", payload,
                "--out", out_file.to_str().unwrap(),
            ]);
            assert!(out.status.success(), "{name} {source}: {}", stderr(&out));
            let summary = stderr(&out);
            assert!(summary.contains("duration: "), "{summary}");
            let rows = assert_solved_within(&out_file, &check, force);
            assert!(rows > 100, "{name} {source}: {rows} rows");
            // The header is a trajectory's plus `binding`.
            let head = std::fs::read_to_string(&out_file).unwrap();
            assert!(head.lines().next().unwrap().ends_with(",ddphi_z,binding"));
            assert!(head.contains("force_limb") || head.contains("speed_limb"), "no binding constraint named");
        }
    }
}

#[test]
fn waypoints_are_retimed_and_malformed_ones_name_their_line() {
    let good = tmp("moves.csv");
    std::fs::write(
        &good,
        "t,x,y,z,phi_x,phi_y,phi_z\n0,-1.5,0,1,0,0,0\n1,-1.3,0.1,1.05,0.02,0,0.05\n2.5,-1.6,-0.1,0.95,0,0.03,0\n",
    )
    .unwrap();
    let out_file = tmp("moves_out.csv");
    let plot = tmp("moves.svg");
    #[rustfmt::skip]
    let out = sgp(&[
        "retime",
        "--waypoints", good.to_str().unwrap(),
        "--force-max", "40",
        "--speed-max", "0.5",
        "--out", out_file.to_str().unwrap(),
        "--plot", plot.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let check = platform_file(
        "w_check.toml",
        "tsai2000.toml",
        "[limits]\nforce_max = 40.0\nspeed_max = 0.5",
        "mass = 1.5",
        "mass = 1.5",
    );
    assert_solved_within(&out_file, &check, 40.0);
    let svg = std::fs::read_to_string(&plot).unwrap();
    assert!(svg.starts_with("<svg") && svg.contains("maximum-velocity curve"));
    for (name, body, want) in [
        ("one.csv", "t,x,y,z,phi_x,phi_y,phi_z\n0,-1.5,0,1,0,0,0\n", "at least two rows"),
        (
            "back.csv",
            "t,x,y,z,phi_x,phi_y,phi_z\n0,-1.5,0,1,0,0,0\n\n1,-1.4,0,1,0,0,0\n0.5,-1.3,0,1,0,0,0\n",
            ":5: row 3: t = 0.5 does not increase",
        ),
        (
            "nan.csv",
            "t,x,y,z,phi_x,phi_y,phi_z\n0,-1.5,0,1,0,0,0\n1,-1.4,nan,1,0,0,0\n",
            ":3: row 2: `y` is not a finite number",
        ),
        (
            "text.csv",
            "t,x,y,z,phi_x,phi_y,phi_z\n0,-1.5,0,1,0,0,0\n1,-1.4,abc,1,0,0,0\n",
            ":3: field `y` = `abc` is not a number",
        ),
    ] {
        let f = tmp(name);
        std::fs::write(&f, body).unwrap();
        let out = sgp(&["retime", "--waypoints", f.to_str().unwrap(), "--force-max", "40"]);
        assert_eq!(out.status.code(), Some(2), "{name}: {}", stderr(&out));
        assert!(stderr(&out).contains(want), "{name}: {}", stderr(&out));
        assert!(out.stdout.is_empty());
    }
}

#[test]
fn an_infeasible_path_exits_1_and_writes_no_rows() {
    let out_file = tmp("infeasible.csv");
    // Case 6 needs 25.5 N at rest on tsai2000.
    let out = sgp(&["retime", "--case", "6", "--force-max", "20", "--out", out_file.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(1), "{}", stderr(&out));
    assert!(stderr(&out).contains("infeasible: grid point"), "{}", stderr(&out));
    assert!(!out_file.exists(), "nothing that looks feasible is written");
    // Through a singular pose (tsai2000 at z = 0.4 m, the spline's midpoint:
    // grid point 500 of 1001; near it the forces grow past any limit).
    let line = tmp("singular.csv");
    std::fs::write(&line, "t,x,y,z,phi_x,phi_y,phi_z\n0,0,0,0.3,0,0,0\n1,0,0,0.5,0,0,0\n").unwrap();
    let out = sgp(&["retime", "--waypoints", line.to_str().unwrap(), "--force-max", "1e9", "--grid", "1001"]);
    assert_eq!(out.status.code(), Some(1), "{}", stderr(&out));
    assert!(
        stderr(&out).contains("grid point 500 (s = 0.5)") && stderr(&out).contains("singular_pose"),
        "{}",
        stderr(&out)
    );
    assert!(out.stdout.is_empty());
    // No limit at all.
    let out = sgp(&["retime", "--case", "1"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(stderr(&out).contains("no limit to retime against"), "{}", stderr(&out));
}

#[test]
fn check_reports_the_time_scale_and_the_first_breach() {
    let out = sgp(&["retime", "--case", "4", "--force-max", "22", "--check"]);
    assert_eq!(out.status.code(), Some(1), "{}", stderr(&out));
    let report = String::from_utf8(out.stdout).unwrap();
    assert!(report.contains("time_scale_max: 0.83"), "{report}");
    assert!(report.contains("first_breach: sample ") && report.contains("force_limb"), "{report}");
    let out = sgp(&["retime", "--case", "4", "--force-max", "30", "--check"]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let report = String::from_utf8(out.stdout).unwrap();
    assert!(report.contains("executable: 100.00 %") && report.contains("first_breach: none"), "{report}");
}

/// The summary's figures: the limits in the title as applied (a symmetric
/// `--force-max`), the duration's ratio to the input's, and each limb's
/// share of the time at the speed limit when only that limit is given.
#[test]
fn the_summary_says_the_limits_the_ratio_and_the_shares() {
    let out = sgp(&["retime", "--case", "1", "--force-max", "40", "--speed-max", "0.5", "--out", "/dev/null"]);
    let err = stderr(&out);
    assert!(out.status.success(), "{err}");
    assert!(err.contains("tsai2000: case 1, linear motion, tau in [-40, 40] N, |d'| <= 0.5 m/s"), "{err}");
    let line = err.lines().find(|l| l.starts_with("duration: ")).expect("a duration line");
    let num = |after: &str| -> f64 {
        let rest = &line[line.find(after).unwrap() + after.len()..];
        rest.split([' ', 'x']).next().unwrap().parse().unwrap()
    };
    let (d, input, ratio) = (num("duration: "), num("the input's "), num(" s: "));
    assert!((ratio - d / input).abs() < 1e-3, "{line}");
    // Only the speed limit: its shares, not the force's (which are none).
    let out = sgp(&["retime", "--case", "1", "--speed-max", "0.5", "--out", "/dev/null"]);
    let err = stderr(&out);
    let shares: Vec<f64> = err
        .lines()
        .filter(|l| l.starts_with("  limb "))
        .map(|l| {
            assert!(l.contains("force -, speed "), "{l}");
            l.rsplit("speed ").next().unwrap().trim_end_matches(" %").trim().parse().unwrap()
        })
        .collect();
    assert_eq!(shares.len(), 6);
    assert!(shares.iter().any(|s| *s > 50.0), "no limb at the speed limit: {err}");
}

/// `--check`'s report: the first breach's sample numbered from 1 with its
/// unit (m/s for a speed), how many samples are within; and on waypoints
/// the check's samples are the grid's points from the path's start to its
/// end (sample k at s = (k - 1) / (grid - 1)).
#[test]
fn check_numbers_the_samples_from_one_and_names_the_unit() {
    let out = sgp(&["retime", "--case", "1", "--speed-max", "0.01", "--check"]);
    assert_eq!(out.status.code(), Some(1), "{}", stderr(&out));
    let report = String::from_utf8(out.stdout).unwrap();
    assert!(report.contains("first_breach: sample 1 (t = 0 s): speed_limb"), "{report}");
    assert!(report.trim_end().ends_with(" m/s)"), "{report}");
    let within: usize = report
        .lines()
        .find_map(|l| l.strip_prefix("samples_within: "))
        .unwrap()
        .split(' ')
        .next()
        .unwrap()
        .parse()
        .unwrap();
    assert!(within > 0 && within < 1000, "{report}");
    // A straight line down into tsai2000's singular height (z = 0.4 m) at its end.
    let line = tmp("into_singular.csv");
    std::fs::write(&line, "t,x,y,z,phi_x,phi_y,phi_z\n0,0,0,0.6,0,0,0\n1,0,0,0.4,0,0,0\n").unwrap();
    let out = sgp(&["retime", "--waypoints", line.to_str().unwrap(), "--force-max", "1e9", "--check"]);
    assert_eq!(out.status.code(), Some(1), "{}", stderr(&out));
    let report = String::from_utf8(out.stdout).unwrap();
    let breach = report.lines().find_map(|l| l.strip_prefix("first_breach: sample ")).expect(&report);
    let k: usize = breach.split(' ').next().unwrap().parse().unwrap();
    let t: f64 = breach.split("(t = ").nth(1).unwrap().split(' ').next().unwrap().parse().unwrap();
    assert!(breach.contains("singular_pose"), "{report}");
    assert_eq!(t, (k - 1) as f64 / 999.0, "{report}");
}

/// A `[payload]` table in the platform file is `--payload-mass`: the same
/// timing byte for byte, and another one without it.
#[test]
fn a_payload_table_in_the_platform_file_is_the_payload_mass_option() {
    let text = std::fs::read_to_string(data("desk6_limits.toml")).unwrap();
    let with_table = tmp("desk6_limits_payload.toml");
    std::fs::write(&with_table, format!("{text}\n[payload]\nmass = 0.6\n")).unwrap();
    let p1 = data("p1.csv");
    let run = |platform: &std::path::Path, extra: &[&str]| {
        let mut args = vec!["retime", "--platform", platform.to_str().unwrap(), "--trajectory", p1.to_str().unwrap()];
        args.extend(extra);
        let out = sgp(&args);
        assert!(out.status.success(), "{}", stderr(&out));
        out.stdout
    };
    let table = run(&with_table, &[]);
    assert_eq!(table, run(&data("desk6_limits.toml"), &["--payload-mass", "0.6"]));
    assert_ne!(table, run(&data("desk6_limits.toml"), &[]), "the payload changes the timing");
}

#[test]
fn limits_of_zero_are_refused() {
    for (args, want) in [
        (["--force-max", "0"], "--force-max must be a finite number > 0 N, found 0"),
        (["--speed-max", "0"], "--speed-max must be a finite number > 0 m/s, found 0"),
    ] {
        let mut all = vec!["retime", "--case", "1"];
        all.extend(args);
        let out = sgp(&all);
        assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
        assert!(stderr(&out).contains(want), "{}", stderr(&out));
    }
}
