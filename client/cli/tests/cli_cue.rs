//! `sgp cue` end to end with the real binary: its output is a trajectory
//! file that `sgp solve` reads as it is and finds within every limit (both
//! algorithms, the classical at its fitted gain), its extra columns agree
//! with the solve, the plot and the metrics are written, and bad input gets
//! exit 2 with file, line and column.

use std::path::PathBuf;

mod common;
use common::{data, parse_file, sgp, stderr, tmp, write_tmp};

/// desk6 with its test limits, a `[home]` at the cueing tests' neutral pose and `cueing` lines.
fn desk6(cueing: &str) -> PathBuf {
    let text = std::fs::read_to_string(data("desk6_limits.toml")).unwrap();
    let text = format!("{text}\n[home]\npose = [0.0, 0.0, 0.21, 0.0, 0.0, 0.0]\n\n[cueing]\n{cueing}\n");
    write_tmp(&format!("desk6-{:x}.toml", text.len()), &text)
}

fn col<'a>(t: &'a (Vec<String>, Vec<Vec<String>>), name: &str) -> impl Iterator<Item = &'a str> + 'a {
    let j = t.0.iter().position(|h| h == name).unwrap_or_else(|| panic!("no column {name}"));
    t.1.iter().map(move |r| r[j].as_str())
}

#[test]
fn the_output_is_a_trajectory_that_solve_finds_within_every_limit() {
    let platform = desk6("");
    let p = platform.to_str().unwrap();
    for alg in ["sgp", "classical"] {
        let out = tmp(&format!("braking-{alg}.csv"));
        let metrics = tmp(&format!("braking-{alg}.json"));
        let plot = tmp(&format!("braking-{alg}.svg"));
        let mut args = vec!["cue", "--platform", p, "--maneuver", "braking", "--rate", "50", "--algorithm", alg];
        if alg == "classical" {
            args.push("--fit-gain");
        }
        for a in
            ["--out", out.to_str().unwrap(), "--metrics", metrics.to_str().unwrap(), "--plot", plot.to_str().unwrap()]
        {
            args.push(a);
        }
        let run = sgp(&args);
        let err = stderr(&run);
        assert_eq!(run.status.code(), Some(0), "{err}");
        assert!(err.contains("violations: none"), "{err}");
        assert!(err.contains("fidelity: specific-force RMSE"), "{err}");
        let table = parse_file(&out);
        assert_eq!(table.1.len(), 501);
        assert!(col(&table, "status").all(|s| s == "ok"));
        assert!(col(&table, "limit").all(str::is_empty));
        // `sgp solve` reads it as it is: every sample ok and no limit broken,
        // and its tau equals the output's tau column.
        let solved = tmp(&format!("braking-{alg}-solve.csv"));
        let run =
            sgp(&["solve", "--platform", p, "--trajectory", out.to_str().unwrap(), "--out", solved.to_str().unwrap()]);
        assert_eq!(run.status.code(), Some(0), "{}", stderr(&run));
        assert!(stderr(&run).contains("limits: none broken"), "{}", stderr(&run));
        let s = parse_file(&solved);
        assert!(col(&s, "status").all(|v| v == "ok"));
        assert!(col(&s, "limit").all(str::is_empty));
        for i in 1..=6 {
            let name = format!("tau{i}");
            assert!(col(&s, &name).eq(col(&table, &name)), "{name}");
        }
        let json: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&metrics).unwrap()).unwrap();
        assert_eq!(json["violations"], 0);
        assert_eq!(json["algorithm"], alg);
        assert_eq!(
            (&json["fitted"], &json["rate_hz"], &json["samples"]),
            (&(alg == "classical").into(), &50.0.into(), &501.into())
        );
        assert!(json["rmse_xy"].as_f64().unwrap() > 0.0);
        if alg == "classical" {
            let gain = json["gain"].as_f64().unwrap();
            assert!(gain > 0.0 && gain < 1.0, "{gain}");
        }
        assert!(std::fs::read_to_string(&plot).unwrap().starts_with("<svg"));
    }
}

/// The classical washout at gain 1 drives desk6 out of its stroke: those
/// samples carry the solve's status and no forces, the run exits 1, and
/// `sgp solve` of the output flags the same samples.
#[test]
fn samples_out_of_stroke_carry_their_status() {
    let platform = desk6("");
    let p = platform.to_str().unwrap();
    let out = tmp("braking-gain1.csv");
    #[rustfmt::skip]
    let run = sgp(&[
        "cue",
        "--platform", p,
        "--maneuver", "braking",
        "--rate", "50",
        "--algorithm", "classical",
        "--gain", "1",
        "--out", out.to_str().unwrap(),
    ]);
    let cue_err = stderr(&run);
    assert_eq!(run.status.code(), Some(1), "{cue_err}");
    assert!(cue_err.contains("out_of_stroke: "), "{cue_err}");
    let table = parse_file(&out);
    let bad: Vec<usize> = col(&table, "status").enumerate().filter(|(_, s)| *s != "ok").map(|(k, _)| k).collect();
    assert!(!bad.is_empty());
    assert!(bad.iter().all(|&k| table.1[k][table.0.iter().position(|h| h == "tau1").unwrap()].is_empty()));
    assert!(col(&table, "status").all(|s| s == "ok" || s == "out_of_stroke"));
    let solved = tmp("braking-gain1-solve.csv");
    let run =
        sgp(&["solve", "--platform", p, "--trajectory", out.to_str().unwrap(), "--out", solved.to_str().unwrap()]);
    assert_eq!(run.status.code(), Some(1));
    let s = parse_file(&solved);
    assert!(col(&s, "status").eq(col(&table, "status")));
    // The limits broken by the samples that solve: the same as `sgp solve`
    // finds, and counted by kind in the summary.
    assert!(col(&table, "limit").any(|l| !l.is_empty()), "no sample breaks a limit: the check below says nothing");
    assert!(col(&s, "limit").eq(col(&table, "limit")));
    for kind in ["spherical_joint_limit", "universal_joint_limit", "limb_collision", "force_limit", "speed_limit"] {
        let n = col(&table, "limit").filter(|l| l.split('+').any(|k| k == kind)).count();
        let line = format!("  {kind}: {n}\n");
        assert_eq!(cue_err.contains(&line), n > 0, "{kind}: {n}: {cue_err}");
    }
    // Tilt coordination capped at tilt_max: flagged rows, and their count.
    let clipped = col(&table, "cue").filter(|c| c.split('+').any(|f| f == "tilt_clipped")).count();
    assert!(clipped > 0);
    assert!(cue_err.contains(&format!("tilt capped at tilt_max: {clipped} samples")), "{cue_err}");
}

/// The sgp algorithm braking hard without a preview: samples braked
/// (`held`); the summary's and the metrics' counts are those of the rows'
/// `cue` flags.
#[test]
fn the_mpc_counts_are_those_of_the_rows_flags() {
    let plat = data("tsai2000_cue.toml");
    let (out, metrics) = (tmp("braking-held.csv"), tmp("braking-held.json"));
    #[rustfmt::skip]
    let run = sgp(&[
        "cue", "--platform", plat.to_str().unwrap(), "--maneuver", "braking", "--rate", "50", "--gain", "2",
        "--preview", "0", "--out", out.to_str().unwrap(), "--metrics", metrics.to_str().unwrap(),
    ]);
    let err = stderr(&run);
    assert_eq!(run.status.code(), Some(0), "{err}");
    let table = parse_file(&out);
    let flagged = |f: &str| col(&table, "cue").filter(|c| c.split('+').any(|x| x == f)).count();
    let (governed, held, clipped) = (flagged("governed"), flagged("held"), flagged("tilt_clipped"));
    assert!(held > 0, "no sample held: the counts below say little");
    let json: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&metrics).unwrap()).unwrap();
    assert_eq!(
        (&json["governed"], &json["held"], &json["tilt_clipped"]),
        (&governed.into(), &held.into(), &clipped.into())
    );
    let line = format!("mpc: {governed} samples planned within the safe box or for the next sample only (governed), {held} braked (held)");
    assert!(err.contains(&line), "{err}");
}

/// The vehicle's columns are the input's (fx, fy, fz, wz: not wx or wy),
/// and the delivered ones what the output's own motion delivers at the
/// head (`sgp_core::cueing::delivered` of each row), on a drive whose
/// three rates all differ.
#[test]
fn the_vehicle_and_delivered_columns_are_the_inputs_and_the_motions() {
    let platform = desk6("");
    let model = sgp_core::platform_file::load_platform(platform.to_str().unwrap()).unwrap();
    let mut text = String::from("t,fx,fy,fz,wx,wy,wz\n");
    for k in 0..200 {
        let t = k as f64 * 0.01;
        let (sn, cs) = (t.sin(), (2.0 * t).cos());
        let row = [t, 0.5 * sn, 0.3 * cs, 9.81 + 0.2 * sn, 0.02 * cs, 0.05 * sn, 0.1 * (1.0 - cs)];
        text += &(row.iter().map(|v| format!("{v:?}")).collect::<Vec<_>>().join(",") + "\n");
    }
    let input = write_tmp("drive-rates.csv", &text);
    let out = tmp("drive-rates-out.csv");
    let run = sgp(&[
        "cue",
        "--platform",
        platform.to_str().unwrap(),
        "--input",
        input.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(run.status.code(), Some(0), "{}", stderr(&run));
    let table = parse_file(&out);
    let vehicle = parse_csv_numbers(&text);
    let num =
        |r: &Vec<String>, name: &str| -> f64 { r[table.0.iter().position(|h| h == name).unwrap()].parse().unwrap() };
    assert_eq!(table.1.len(), vehicle.len());
    for (r, v) in table.1.iter().zip(&vehicle) {
        assert_eq!([num(r, "fx"), num(r, "fy"), num(r, "fz"), num(r, "wz")], [v[1], v[2], v[3], v[6]], "t = {}", v[0]);
        let mut s = sgp_core::Sample { t: num(r, "t"), ..Default::default() };
        for (k, name) in ["x", "y", "z", "phi_x", "phi_y", "phi_z"].iter().enumerate() {
            s.x[k] = num(r, name);
        }
        for (k, name) in ["vx", "vy", "vz", "dphi_x", "dphi_y", "dphi_z"].iter().enumerate() {
            s.xd[k] = num(r, name);
        }
        for (k, name) in ["ax", "ay", "az", "ddphi_x", "ddphi_y", "ddphi_z"].iter().enumerate() {
            s.xdd[k] = num(r, name);
        }
        let d = sgp_core::cueing::delivered(model.gravity(), &model.cueing().head, &s);
        assert_eq!(
            [num(r, "fx_d"), num(r, "fy_d"), num(r, "fz_d"), num(r, "wz_d")],
            [d.f[0], d.f[1], d.f[2], d.omega[2]],
            "t = {}",
            s.t
        );
    }
    // The delivered yaw rate is not the pitch or roll rate.
    assert!(table.1.iter().any(|r| num(r, "wz_d") != 0.0));
}

fn parse_csv_numbers(text: &str) -> Vec<Vec<f64>> {
    text.lines().skip(1).map(|l| l.split(',').map(|f| f.parse().unwrap()).collect()).collect()
}

/// A gain of 0 is a motion like any other (the neutral pose held), not a refusal.
#[test]
fn a_gain_of_zero_holds_the_neutral_pose() {
    let platform = desk6("");
    let out = tmp("gain0.csv");
    #[rustfmt::skip]
    let run = sgp(&[
        "cue", "--platform", platform.to_str().unwrap(), "--maneuver", "braking", "--rate", "50",
        "--algorithm", "classical", "--gain", "0", "--out", out.to_str().unwrap(),
    ]);
    assert_eq!(run.status.code(), Some(0), "{}", stderr(&run));
    let table = parse_file(&out);
    for (k, name) in ["x", "y", "z", "phi_x", "phi_y", "phi_z"].iter().enumerate() {
        let neutral = [0.0, 0.0, 0.21, 0.0, 0.0, 0.0][k];
        assert!(col(&table, name).all(|v| (v.parse::<f64>().unwrap() - neutral).abs() < 1e-12), "{name}");
    }
}

#[test]
fn bad_input_names_file_line_and_column_and_exits_2() {
    let platform = desk6("");
    let p = platform.to_str().unwrap();
    let head = "t,fx,fy,fz,wx,wy,wz\n";
    let uneven =
        write_tmp("uneven.csv", &format!("{head}0,0,0,9.81,0,0,0\n0.01,0,0,9.81,0,0,0\n0.03,0,0,9.81,0,0,0\n"));
    let nan = write_tmp("nan.csv", &format!("{head}0,0,0,9.81,0,0,0\n0.01,0,0,9.81,0,inf,0\n"));
    let back = write_tmp("back.csv", &format!("{head}0,0,0,9.81,0,0,0\n0.01,0,0,9.81,0,0,0\n0.0,0,0,9.81,0,0,0\n"));
    let bad_key = desk6("gain = 0.5\ntilt_max = 3.0");
    let toml_line = std::fs::read_to_string(&bad_key).unwrap().lines().position(|l| l == "tilt_max = 3.0").unwrap() + 1;
    let cases: Vec<(Vec<String>, String)> = vec![
        (vec!["--input".into(), uneven.display().to_string()], format!("{}:4: the time step", uneven.display())),
        (
            vec!["--input".into(), nan.display().to_string()],
            format!("{}:3: `wy` is not a finite number", nan.display()),
        ),
        (vec!["--input".into(), back.display().to_string()], format!("{}:4: t = 0 does not increase", back.display())),
        (vec!["--maneuver".into(), "drift".into()], "no maneuver `drift` (the maneuvers: braking, slalom".into()),
    ];
    for (extra, want) in cases {
        let mut args = vec!["cue".to_string(), "--platform".into(), p.into()];
        args.extend(extra);
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        let out = sgp(&args);
        let err = stderr(&out);
        assert_eq!(out.status.code(), Some(2), "{err}");
        assert!(err.contains(&want), "want {want:?}, got {err}");
        assert!(out.stdout.is_empty());
    }
    let out = sgp(&["cue", "--platform", bad_key.to_str().unwrap(), "--maneuver", "braking"]);
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains(&format!(":{toml_line}: `cueing.tilt_max` must be an angle in (0, pi/2) rad, found 3")),
        "{err}"
    );
    // No neutral pose: the plain reference platform has no [home].
    let out = sgp(&["cue", "--platform", data("desk6.toml").to_str().unwrap(), "--maneuver", "braking"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(stderr(&out).contains("no neutral pose"), "{}", stderr(&out));
    // More than any gain can deliver: the neutral pose itself breaks the limb distance.
    let tight = std::fs::read_to_string(data("desk6_limits.toml"))
        .unwrap()
        .replace("limb_distance_min = 0.044", "limb_distance_min = 0.0455");
    let tight = write_tmp("desk6-tight.toml", &format!("{tight}\n[home]\npose = [0.0, 0.0, 0.21, 0.0, 0.0, 0.0]\n"));
    #[rustfmt::skip]
    let out = sgp(&[
        "cue",
        "--platform", tight.to_str().unwrap(),
        "--maneuver", "braking",
        "--algorithm", "classical",
        "--fit-gain",
    ]);
    assert_eq!(out.status.code(), Some(1), "{}", stderr(&out));
    assert!(
        stderr(&out).contains("no gain down to 0.001 keeps this motion within the stroke and limits"),
        "{}",
        stderr(&out)
    );
    let out = sgp(&["cue", "--platform", tight.to_str().unwrap(), "--maneuver", "braking"]);
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    assert!(stderr(&out).contains("the neutral pose at rest is not admissible"), "{}", stderr(&out));
}

#[test]
fn a_lag_where_the_vehicle_has_no_signal_is_said_so_not_printed_as_nan() {
    // Heave bumps: no x, y content at all, so neither lag exists.
    let out = tmp("heave.csv");
    let plat = data("tsai2000_cue.toml");
    let run = sgp(&["cue", "--platform", plat.to_str().unwrap(), "--maneuver", "heave_bumps", "--rate", "50", "--out"]
        .into_iter()
        .chain([out.to_str().unwrap()])
        .collect::<Vec<_>>());
    let err = stderr(&run);
    assert_eq!(run.status.code(), Some(0), "{err}");
    assert!(err.contains("no lag at 0.5 Hz (no signal there), no lag at 1 Hz (no signal there)"), "{err}");
    assert!(!err.contains("NaN deg"), "{err}");
    // Braking has content at 0.5 Hz: a number in degrees.
    let run = sgp(&["cue", "--platform", plat.to_str().unwrap(), "--maneuver", "braking", "--rate", "50", "--out"]
        .into_iter()
        .chain([out.to_str().unwrap()])
        .collect::<Vec<_>>());
    let err = stderr(&run);
    assert!(err.contains(" deg at 0.5 Hz"), "{err}");
}

/// `--preview SECONDS`: the default is the horizon (4 s), `--preview 0` is
/// causal; the summary says which, the metrics carry it, a
/// preview breaks nothing (`sgp solve` of the output) and a bad value is
/// exit 2 naming the option.
#[test]
fn the_preview_is_said_checked_and_validated() {
    let platform = desk6("");
    let p = platform.to_str().unwrap();
    let (out, metrics) = (tmp("lane-preview.csv"), tmp("lane-preview.json"));
    let (o, m) = (out.to_str().unwrap(), metrics.to_str().unwrap());
    let run = sgp(&["cue", "--platform", p, "--maneuver", "lane_change", "--rate", "50", "--out", o, "--metrics", m]);
    let err = stderr(&run);
    assert_eq!(run.status.code(), Some(0), "{err}");
    assert!(err.contains("preview: 4 s of the drive's future (offline)"), "{err}");
    assert!(err.contains("violations: none"), "{err}");
    let json: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&metrics).unwrap()).unwrap();
    assert_eq!(json["preview_s"], 4.0, "the default preview is the horizon");
    let solved = tmp("lane-preview-solve.csv");
    let run = sgp(&["solve", "--platform", p, "--trajectory", o, "--out", solved.to_str().unwrap()]);
    assert!(stderr(&run).contains("limits: none broken"), "{}", stderr(&run));
    let run = sgp(&["cue", "--platform", p, "--maneuver", "lane_change", "--rate", "50", "--preview", "0", "--out", o]);
    assert!(stderr(&run).contains("preview: none (causal)"), "{}", stderr(&run));
    let run = sgp(&["cue", "--platform", p, "--maneuver", "braking", "--preview=-1"]);
    assert_eq!(run.status.code(), Some(2), "{}", stderr(&run));
    assert!(stderr(&run).contains("--preview -1 must be a finite number of seconds >= 0"), "{}", stderr(&run));
}

/// The plot draws ten curves (the vehicle's and the delivered fx and fy,
/// the six limb lengths), each its own: no two the same points.
#[test]
fn the_plot_draws_each_curve_once() {
    let platform = desk6("");
    let plot = tmp("lane-plot.svg");
    #[rustfmt::skip]
    let run = sgp(&[
        "cue", "--platform", platform.to_str().unwrap(), "--maneuver", "lane_change", "--rate", "50",
        "--out", tmp("lane-plot.csv").to_str().unwrap(), "--plot", plot.to_str().unwrap(),
    ]);
    assert_eq!(run.status.code(), Some(0), "{}", stderr(&run));
    let svg = std::fs::read_to_string(&plot).unwrap();
    // The curves: the polylines of more than 20 points (axes, ticks and the
    // stroke's levels have two).
    let curves: Vec<&str> = svg
        .split("points=\"")
        .skip(1)
        .filter_map(|rest| rest.split('"').next())
        .filter(|p| p.split_whitespace().count() > 20)
        .collect();
    assert_eq!(curves.len(), 10);
    let distinct: std::collections::BTreeSet<&str> = curves.iter().copied().collect();
    assert_eq!(distinct.len(), 10, "a curve drawn twice (the delivered force as the vehicle's?)");
}
