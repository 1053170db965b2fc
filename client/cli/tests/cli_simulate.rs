//! `sgp simulate` end to end, with the real binary: the feed-forward of
//! case 1 reproduces the reference trajectory, a PD + payload run with its
//! plot, a force table, an infeasible run (exit 1), bad inputs (exit 2).

mod common;
use common::{data, parse_csv, sgp, stderr, tmp};

const CASE_DURATION: f64 = 2.0 * std::f64::consts::PI / 3.0;

fn num(s: &str) -> f64 {
    s.parse().unwrap_or_else(|_| panic!("not a number: {s:?}"))
}

/// Runs the feed-forward of case 1 at 1/sub of the reference's spacing
/// (every sub-th row is a reference time) and compares with case1.csv and
/// case1_out.csv: returns the worst |sim - case1.csv| and the rows compared.
fn replay_case_1(extra: &[&str], sub: usize) -> (f64, usize) {
    let dt = format!("{:?}", CASE_DURATION / (200 * sub) as f64);
    let out = sgp(&[&["simulate", "--case", "1", "--feedforward", "--dt", &dt], extra].concat());
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let (header, rows) = parse_csv(&String::from_utf8(out.stdout.clone()).unwrap());
    let (ref_header, ref_rows) = parse_csv(&std::fs::read_to_string(data("case1.csv")).unwrap());
    let (tau_header, tau_rows) = parse_csv(&std::fs::read_to_string(data("case1_out.csv")).unwrap());
    assert_eq!(header[..19], ref_header[..]);
    assert_eq!(header[19..25], tau_header[1..7]);
    assert_eq!(header[25], "status");
    assert!(rows.iter().all(|r| r.len() == 26 && r[25] == "ok"));
    let mut worst: f64 = 0.0;
    let compared = ref_rows.len().min((rows.len() - 1) / sub + 1);
    for (k, want) in ref_rows[..compared].iter().enumerate() {
        let got = &rows[sub * k];
        assert!((num(&got[0]) - num(&want[0])).abs() < 1e-12, "t: {} vs {}", got[0], want[0]);
        // Pose and velocity to 1e-9; the acceleration (forward dynamics of
        // the simulated state and of the PD force, sensitive to the state) to 1e-7.
        for c in 1..19 {
            let e = (num(&got[c]) - num(&want[c])).abs();
            let tol = if c < 13 { 1e-9 } else { 1e-7 };
            assert!(e <= tol, "{extra:?} row {k} column {}: {} vs {}", ref_header[c], got[c], want[c]);
            if c < 13 {
                worst = worst.max(e);
            }
        }
        // The feed-forward forces are the reference's inverse solution (plus
        // the PD loop's, kp e + kd e', when there is one).
        let tau_tol = if extra.contains(&"--kp") { 1e-7 } else { 1e-9 };
        for i in 0..6 {
            let (g, w) = (num(&got[19 + i]), num(&tau_rows[k][1 + i]));
            assert!((g - w).abs() <= tau_tol * w.abs().max(1.0), "row {k} tau{}: {g} vs {w}", i + 1);
        }
    }
    println!("case 1 replay {extra:?}, dt = {dt} s: worst |sim - case1.csv| = {worst:.3e} over {compared} rows");
    assert!(stderr(&out).contains("final status: ok"));
    (worst, compared)
}

#[test]
fn feed_forward_of_case_1_reproduces_the_reference_trajectory() {
    // Open loop the platform is unstable (errors grow as exp(10 t / s)):
    // 0.6 s of the pure feed-forward, and the whole period held by a PD
    // loop that is zero on the exact trajectory.
    let (_, rows) = replay_case_1(&["--duration", "0.6"], 10);
    assert_eq!(rows, 58);
    let (_, rows) = replay_case_1(&["--kp", "1000", "--kd", "30"], 20);
    assert_eq!(rows, 201);
}

#[test]
fn pd_with_a_payload_exits_0_and_plots_the_deviation() {
    let (csv, svg) = (tmp("pd.csv"), tmp("pd.svg"));
    #[rustfmt::skip]
    let out = sgp(&[
        "simulate",
        "--case", "6",
        "--feedforward",
        "--kp", "20000",
        "--kd", "300",
        "--payload-mass", "0.3",
        "--out", csv.to_str().unwrap(),
        "--plot", svg.to_str().unwrap(),
    ]);
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(0), "{err}");
    assert!(out.stdout.is_empty());
    assert!(err.contains("payload 0.3 kg") && err.contains("final status: ok"), "{err}");
    let (_, rows) = parse_csv(&std::fs::read_to_string(&csv).unwrap());
    assert_eq!(rows.len(), 2095, "2094 steps of 1 ms and the last state");
    let plot = std::fs::read_to_string(&svg).unwrap();
    assert!(plot.starts_with("<svg width=\"1100\" height=\"1200\""));
    assert!(plot.contains("position deviation from the reference (m)"), "no deviation panel");
    assert!(plot.contains("orientation deviation from the reference (rad)"));
    // Without the loop the same payload makes the platform sag far more.
    let open = sgp(&["simulate", "--case", "6", "--feedforward", "--payload-mass", "0.3", "--out", "/dev/null"]);
    let dev = |text: &str| -> f64 {
        let line = text.lines().find(|l| l.starts_with("max deviation")).unwrap();
        num(line.split("position ").nth(1).unwrap().split(' ').next().unwrap())
    };
    let (closed, opened) = (dev(&err), dev(&stderr(&open)));
    assert!(opened > 10.0 * closed, "open loop {opened} vs PD {closed}");
}

#[test]
fn a_force_table_is_read_by_column_name_and_held() {
    // case1_out.csv has t,tau1..tau6 and the lambda columns (ignored).
    let out = sgp(&["simulate", "--case", "1", "--tau", data("case1_out.csv").to_str().unwrap(), "--duration", "0.5"]);
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(0), "{err}");
    let (_, rows) = parse_csv(&String::from_utf8(out.stdout).unwrap());
    assert_eq!(rows.len(), 501);
    // Zero-order hold: the forces of row 2 of the table (t = 0.01047 s) from then on.
    let table = std::fs::read_to_string(data("case1_out.csv")).unwrap();
    let second: Vec<&str> = table.lines().nth(2).unwrap().split(',').collect();
    assert_eq!(rows[11][19], second[1], "t = {}", rows[11][0]);
    assert_eq!(rows[10][19], rows[0][19], "t = {}", rows[10][0]);
}

#[test]
fn an_infeasible_state_stops_the_run_with_exit_1() {
    let table = tmp("zero.csv");
    std::fs::write(&table, "t,tau1,tau2,tau3,tau4,tau5,tau6\n0,0,0,0,0,0,0\n").unwrap();
    // No stroke on tsai2000: it falls for 15 s before a limb stands vertical.
    let out = sgp(&["simulate", "--case", "1", "--tau", table.to_str().unwrap(), "--duration", "30"]);
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(1), "{err}");
    let (_, rows) = parse_csv(&String::from_utf8(out.stdout).unwrap());
    let last = rows.last().unwrap();
    assert_ne!(last[25], "ok");
    assert!(rows[..rows.len() - 1].iter().all(|r| r[25] == "ok"));
    assert!(last[13..25].iter().all(String::is_empty), "{last:?}");
    assert!(err.contains(&format!("final status: {}", last[25])), "{err}");
    assert!(err.contains("RK stage"), "{err}");
    // The failed row's state is the one reached: its rates one step on from
    // the row before (falling fast, 9.8 m/s^2 x 1 ms apart), not its pose.
    let before = &rows[rows.len() - 2];
    assert!(num(&last[9]) < -10.0, "vz {}", last[9]);
    for c in 7..13 {
        assert!((num(&last[c]) - num(&before[c])).abs() < 0.1, "column {c}: {} after {}", last[c], before[c]);
    }
}

/// Falling under zero forces for 2 s: the summary's largest position
/// deviation is that of the rows against case 1's reference, by magnitude
/// (the platform falls below it: a negative deviation), at its time; and
/// the steps are counted as the rows after the first.
#[test]
fn the_summary_counts_the_steps_and_the_deviation_by_magnitude() {
    let table = tmp("zero2.csv");
    std::fs::write(&table, "t,tau1,tau2,tau3,tau4,tau5,tau6\n0,0,0,0,0,0,0\n").unwrap();
    let out = sgp(&["simulate", "--case", "1", "--tau", table.to_str().unwrap(), "--duration", "2"]);
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(0), "{err}");
    let (_, rows) = parse_csv(&String::from_utf8(out.stdout).unwrap());
    let reference = sgp_core::Case::new(1).unwrap().trajectory();
    let (mut worst, mut at) = (0.0f64, 0.0);
    for r in &rows {
        let t = num(&r[0]);
        let want = reference.sample(t);
        for c in 0..3 {
            let e = (num(&r[1 + c]) - want.x[c]).abs();
            if e > worst {
                (worst, at) = (e, t);
            }
        }
    }
    let line = err.lines().find(|l| l.starts_with("max deviation from the reference: position ")).expect(&err);
    let reported = num(line.split("position ").nth(1).unwrap().split(' ').next().unwrap());
    assert!((reported - worst).abs() <= 1e-3 * worst, "{line}: the rows say {worst:.6e} at t = {at}");
    assert!(line.contains(&format!("(t = {at:.6} s)")), "{line}: at t = {at}");
    assert!(err.contains(&format!("steps: {} of {}", rows.len() - 1, rows.len() - 1)), "{err}");
    // A duration that is a whole number of steps only up to rounding
    // (0.3 / 0.1 = 2.9999999999999996) is that number of steps.
    let out =
        sgp(&["simulate", "--case", "1", "--feedforward", "--duration", "0.3", "--dt", "0.1", "--out", "/dev/null"]);
    assert!(stderr(&out).contains("steps: 3 of 3"), "{}", stderr(&out));
}

/// `--tau-limit` clamps both signs, and the summary counts both: desk6's
/// p2 under 2 N, whose feed-forward asks for forces of either sign.
#[test]
fn the_tau_limit_counts_the_forces_clamped_at_either_sign() {
    #[rustfmt::skip]
    let out = sgp(&[
        "simulate", "--platform", data("desk6.toml").to_str().unwrap(), "--trajectory", data("p2.csv").to_str().unwrap(),
        "--feedforward", "--tau-limit", "2", "--duration", "0.5",
    ]);
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(0), "{err}");
    let (_, rows) = parse_csv(&String::from_utf8(out.stdout).unwrap());
    let taus: Vec<f64> = rows.iter().flat_map(|r| r[19..25].iter().map(|v| num(v))).collect();
    let (high, low) = (taus.iter().filter(|v| **v == 2.0).count(), taus.iter().filter(|v| **v == -2.0).count());
    assert!(high > 0 && low > 0, "{high} at +2 N, {low} at -2 N");
    assert!(taus.iter().all(|v| v.abs() <= 2.0));
    assert!(err.contains(&format!("forces at the limit 2 N: {} of {}", high + low, taus.len())), "{err}");
}

#[test]
fn bad_inputs_exit_2_with_a_clear_message() {
    let five = tmp("five.csv");
    std::fs::write(&five, "t,tau1,tau2,tau3,tau4,tau5\n0,1,2,3,4,5\n").unwrap();
    let late = tmp("late.csv");
    std::fs::write(&late, "t,tau1,tau2,tau3,tau4,tau5,tau6\n0.5,0,0,0,0,0,0\n").unwrap();
    let five_s = five.to_str().unwrap();
    let case1 = data("case1.csv");
    let cases: [(Vec<&str>, String); 9] = [
        (
            vec!["--case", "1", "--tau", five_s],
            format!("{five_s}:1: no column `tau6` (the header needs t,tau1,tau2,tau3,tau4,tau5,tau6)"),
        ),
        (
            vec!["--case", "1", "--feedforward", "--dt", "-0.001"],
            "--dt (s) must be a finite number > 0, found -0.001".into(),
        ),
        (vec!["--case", "1", "--feedforward", "--dt", "0"], "--dt (s) must be a finite number > 0, found 0".into()),
        (vec!["--case", "1", "--tau", five_s, "--kp", "100"], "they need --feedforward".into()),
        (
            vec!["--case", "1", "--feedforward", "--kd", "-1"],
            "--kd: the PD gain kd must be a finite number >= 0, found -1".into(),
        ),
        (
            vec!["--case", "1", "--feedforward", "--payload-mass", "-1"],
            "--payload-mass: the payload mass must be >= 0 kg".into(),
        ),
        (
            vec!["--case", "1", "--feedforward", "--tau-limit", "0"],
            "--tau-limit: the tau limit must be a finite number > 0 N".into(),
        ),
        (
            vec!["--trajectory", case1.to_str().unwrap(), "--feedforward", "--duration", "3"],
            "runs past the end of the reference".into(),
        ),
        (vec!["--case", "1", "--tau", late.to_str().unwrap()], "the forces start at t = 0.5 s".into()),
    ];
    for (args, want) in cases {
        let out = sgp(&[&["simulate"], &args[..]].concat());
        let err = stderr(&out);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(&want), "{args:?}: {err}");
        assert!(out.stdout.is_empty(), "{args:?}");
    }
    // Neither --tau nor --feedforward: clap's usage error, exit 2.
    let out = sgp(&["simulate", "--case", "1"]);
    assert_eq!(out.status.code(), Some(2));
}

#[test]
fn a_payload_table_in_the_platform_file_is_the_payload_mass_option() {
    // desk6 with a [payload] table, against --payload-mass on plain desk6:
    // the same plant, the same forces, byte for byte the same trajectory.
    let text = std::fs::read_to_string(data("desk6.toml")).unwrap();
    let with_table = tmp("desk6_payload.toml");
    std::fs::write(&with_table, format!("{text}\n[payload]\nmass = 0.6\n")).unwrap();
    let desk = data("desk6.toml");
    let p1 = data("p1.csv");
    let run = |platform: &str, extra: &[&str]| {
        let args = [
            &[
                "simulate",
                "--platform",
                platform,
                "--trajectory",
                p1.to_str().unwrap(),
                "--feedforward",
                "--kp",
                "2000",
                "--kd",
                "40",
                "--duration",
                "0.5",
            ],
            extra,
        ]
        .concat();
        let out = sgp(&args);
        assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
        out
    };
    let table = run(with_table.to_str().unwrap(), &[]);
    let option = run(desk.to_str().unwrap(), &["--payload-mass", "0.6"]);
    let none = run(desk.to_str().unwrap(), &[]);
    assert_eq!(table.stdout, option.stdout);
    assert_ne!(table.stdout, none.stdout, "the payload changes the motion");
    assert!(stderr(&table).contains("payload 0.6 kg"), "{}", stderr(&table));
    // The option overrides the table.
    let zero = run(with_table.to_str().unwrap(), &["--payload-mass", "0"]);
    assert_eq!(zero.stdout, none.stdout);
}

/// A platform with a force limit: every simulated tau_i stays within it
/// (the actuators saturate), the summary counts the saturated forces; the
/// same run without `[limits]` goes past it.
#[test]
fn the_platform_force_limit_saturates_the_simulated_forces() {
    let text = std::fs::read_to_string(data("tsai2000.toml")).unwrap();
    let plat = tmp("force_limited.toml");
    std::fs::write(&plat, format!("{text}\n[limits]\nforce = [-15.0, 20.0]\n")).unwrap();
    let run = |p: &str| {
        let out = sgp(&["simulate", "--platform", p, "--case", "4", "--feedforward", "--kp", "1e4", "--kd", "100"]);
        let (header, rows) = parse_csv(&String::from_utf8(out.stdout.clone()).unwrap());
        let first = header.iter().position(|h| h == "tau1").unwrap();
        let solved = rows.iter().filter(|r| !r[first].is_empty());
        let taus: Vec<f64> = solved.flat_map(|r| r[first..first + 6].iter().map(|v| num(v))).collect();
        (taus, stderr(&out))
    };
    let (limited, summary) = run(plat.to_str().unwrap());
    assert!(limited.iter().all(|t| (-15.0..=20.0).contains(t)), "a force past the limit");
    let at = limited.iter().filter(|&&t| t == 20.0 || t == -15.0).count();
    assert!(at > 0, "{summary}");
    assert!(
        summary.contains(&format!("forces saturated at the platform's force limit [-15, 20] N: {at} of")),
        "{summary}"
    );
    let (free, summary) = run(data("tsai2000.toml").to_str().unwrap());
    assert!(free.iter().any(|&t| t > 20.0));
    assert!(!summary.contains("saturated"), "{summary}");
}
