//! `sgp fk` and `sgp forward` end to end, with the real binary: outputs
//! against the reference data, full precision, exit codes, error messages,
//! statuses of bad rows, the plot.

use std::path::{Path, PathBuf};

use sgp_core::csv_columns::load_columns;
use sgp_core::forward_kinematics::{forward_kinematics, FkWorkspace, Guess, LimbInput};
use sgp_core::platform_file::load_platform;

mod common;
use common::{data, parse_bytes, sgp, stderr, tmp, write_tmp};

fn arg(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// Column `name` of a parsed table, as numbers.
fn column(table: &(Vec<String>, Vec<Vec<String>>), name: &str) -> Vec<f64> {
    let j = table.0.iter().position(|h| h == name).unwrap_or_else(|| panic!("no column {name} in {:?}", table.0));
    table.1.iter().map(|r| r[j].parse::<f64>().unwrap_or_else(|_| panic!("{name}: {:?}", r[j]))).collect()
}

/// Every number field reads back and prints as the same text (the
/// shortest text that reads back bit for bit, as `{:?}` writes).
fn assert_full_precision(rows: &[Vec<String>], numbers: std::ops::Range<usize>) {
    for r in rows {
        for f in &r[numbers.clone()] {
            if f.is_empty() {
                continue;
            }
            let v: f64 = f.parse().unwrap_or_else(|_| panic!("{f:?} is not a number"));
            assert_eq!(&format!("{v:?}"), f, "not the shortest round-trip text");
        }
    }
}

const POSE: [&str; 6] = ["x", "y", "z", "phi_x", "phi_y", "phi_z"];
const RATE: [&str; 6] = ["vx", "vy", "vz", "dphi_x", "dphi_y", "dphi_z"];
const ACCEL: [&str; 6] = ["ax", "ay", "az", "ddphi_x", "ddphi_y", "ddphi_z"];

/// Worst relative error of six columns: per column max |got - want| over
/// max |want|, the scale floored at 1e-3 of the largest column's (a column
/// that stays zero is compared with the others' size).
fn worst_relative(got: &[Vec<f64>], want: &[Vec<f64>]) -> f64 {
    let col_max: Vec<f64> = want.iter().map(|c| c.iter().fold(0.0, |m: f64, v| m.max(v.abs()))).collect();
    let all = col_max.iter().copied().fold(1e-300, f64::max);
    (0..got.len())
        .map(|k| {
            let err = got[k].iter().zip(&want[k]).map(|(g, w)| (g - w).abs()).fold(0.0, f64::max);
            err / col_max[k].max(1e-3 * all)
        })
        .fold(0.0, f64::max)
}

fn fk_args<'a>(platform: &'a str, lengths: &'a str, extra: &[&'a str]) -> Vec<&'a str> {
    let mut a = vec!["fk", "--platform", platform, "--lengths", lengths];
    a.extend_from_slice(extra);
    a
}

#[test]
fn fk_gives_back_the_trajectory_warm_and_cold() {
    let desk6 = data("desk6.toml");
    for (case, platform, rows) in [("case1", "tsai2000", 201), ("p1", arg(&desk6), 401)] {
        let reference = parse_bytes(&std::fs::read(data(&format!("{case}.csv"))).unwrap());
        let kin = data(&format!("{case}_kin.csv"));
        for extra in [&[][..], &["--cold"][..]] {
            let out = sgp(&fk_args(platform, arg(&kin), extra));
            let err = stderr(&out);
            assert_eq!(out.status.code(), Some(0), "{err}");
            assert!(err.contains(&format!("rows: {rows} ({rows} ok, 0 failed)")), "{err}");
            let table = parse_bytes(&out.stdout);
            let mut want = vec!["t"];
            want.extend(POSE);
            want.extend(RATE);
            want.extend(ACCEL);
            want.extend(["iterations", "status"]);
            assert_eq!(table.0, want);
            assert_eq!(table.1.len(), rows);
            assert!(table.1.iter().all(|r| r.last().unwrap() == "ok"));
            assert_eq!(column(&table, "t"), column(&reference, "t"));
            let pose_err = POSE
                .iter()
                .flat_map(|c| column(&table, c).into_iter().zip(column(&reference, c)).map(|(g, w)| (g - w).abs()))
                .fold(0.0, f64::max);
            let cols = |t: &(Vec<String>, Vec<Vec<String>>), names: [&str; 6]| -> Vec<Vec<f64>> {
                names.iter().map(|c| column(t, c)).collect()
            };
            let e1 = worst_relative(&cols(&table, RATE), &cols(&reference, RATE));
            let e2 = worst_relative(&cols(&table, ACCEL), &cols(&reference, ACCEL));
            let steps = column(&table, "iterations").into_iter().fold(0.0, f64::max);
            println!("{case} {extra:?}: pose {pose_err:.1e}, x' {e1:.1e}, x'' {e2:.1e} relative, <= {steps} steps");
            assert!(pose_err <= 1e-10, "{case} {extra:?}: pose error {pose_err:e}");
            assert!(e1 <= 1e-9, "{case} {extra:?}: x' relative error {e1:e}");
            assert!(e2 <= 1e-9, "{case} {extra:?}: x'' relative error {e2:e}");
            assert!(err.contains("worst length residual") && err.contains("Newton steps: at most"), "{err}");
        }
    }
}

#[test]
fn fk_output_is_the_library_answer_bit_for_bit() {
    let (desk6, kin) = (data("desk6.toml"), data("p1_kin.csv"));
    // Warm from the default, and warm from --guess (a pose off the first
    // row's: the guess starts the first row only, the rows after start
    // from the answer before).
    let guess = [0.01, -0.01, 0.2, 0.02, 0.0, -0.03];
    let guess_text = guess.map(|v| v.to_string()).join(",");
    for (extra, first) in [(vec![], Guess::Default), (vec!["--guess", guess_text.as_str()], Guess::Pose(guess))] {
        let out = sgp(&fk_args(arg(&desk6), arg(&kin), &extra));
        assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
        let (header, rows) = parse_bytes(&out.stdout);
        assert_full_precision(&rows, 0..header.len() - 2);
        // The same numbers, from the library in this process; and the
        // summary's figures are those of the rows.
        let model = load_platform(arg(&desk6)).unwrap();
        let table = load_columns(&kin, &sgp_cli::fk_cmd::FK_COLUMNS).unwrap();
        let mut fws = FkWorkspace::new(&model);
        let (mut residual, mut steps, mut total, mut condition) = (0.0f64, 0u32, 0u64, 0.0f64);
        for (k, ((_, v), row)) in table.rows.iter().zip(&rows).enumerate() {
            let input = LimbInput {
                d: std::array::from_fn(|i| v[1 + i]),
                d_dot: std::array::from_fn(|i| v[7 + i]),
                d_ddot: std::array::from_fn(|i| v[13 + i]),
            };
            forward_kinematics(&model, &mut fws, &input, if k == 0 { first } else { Guess::Previous }).unwrap();
            let sol = fws.solution();
            let want: Vec<f64> = [v[0]].iter().chain(&sol.x).chain(&sol.xd).chain(&sol.xdd).copied().collect();
            let got: Vec<f64> = row[..19].iter().map(|f| f.parse().unwrap()).collect();
            assert_eq!(
                got.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
                want.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
                "{extra:?} row {k}"
            );
            assert_eq!(row[19], sol.iterations.to_string(), "{extra:?} row {k}");
            (residual, steps) = (residual.max(sol.residual), steps.max(sol.iterations));
            (total, condition) = (total + u64::from(sol.iterations), condition.max(sol.condition));
        }
        let err = stderr(&out);
        let mean = total as f64 / rows.len() as f64;
        for line in [
            format!("worst length residual: {residual:.3e} m"),
            format!("Newton steps: at most {steps} (mean {mean:.2})"),
            format!("worst Jacobian condition: {condition:.3e}"),
        ] {
            assert!(err.contains(&line), "{extra:?}: want {line:?} in {err}");
        }
    }
}

#[test]
fn fk_of_lengths_only_writes_the_pose_and_starts_from_guess() {
    // Only t and d1..d6 of case1, the columns shuffled.
    let kin = parse_bytes(&std::fs::read(data("case1_kin.csv")).unwrap());
    let mut text = String::from("d3,d1,t,d2,d6,d5,d4\n");
    for r in &kin.1[..20] {
        text += &format!("{},{},{},{},{},{},{}\n", r[3], r[1], r[0], r[2], r[6], r[5], r[4]);
    }
    let path = write_tmp("lengths-only.csv", &text);
    let out_path = tmp("lengths-only-out.csv");
    let out = sgp(&["fk", "--lengths", arg(&path), "--out", arg(&out_path), "--guess", "-1.4,0.1,1.1,0,0,0"]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    assert!(out.stdout.is_empty());
    let table = parse_bytes(&std::fs::read(&out_path).unwrap());
    assert_eq!(table.0, ["t", "x", "y", "z", "phi_x", "phi_y", "phi_z", "iterations", "status"]);
    let reference = parse_bytes(&std::fs::read(data("case1.csv")).unwrap());
    for c in POSE {
        for (g, w) in column(&table, c).iter().zip(&column(&reference, c)[..20]) {
            assert!((g - w).abs() <= 1e-10, "{c}: {g} vs {w}");
        }
    }
    assert!(stderr(&out).contains("warm start from --guess"), "{}", stderr(&out));
    // Started below the base, the first row finds the mirror pose (the
    // level platform at 0.8 - z: its joints 0.4 m below P), and the rows
    // after it follow from there.
    let out = sgp(&["fk", "--lengths", arg(&path), "--guess", "-1.5,0,-0.3,0,0,0"]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let table = parse_bytes(&out.stdout);
    let z = column(&table, "z");
    assert!((z[0] - (0.8 - column(&reference, "z")[0])).abs() <= 1e-10, "{}", z[0]);
    assert!(z.iter().all(|&z| z < 0.0), "{z:?}");
}

#[test]
fn fk_bad_arguments_exit_2() {
    let kin = data("case1_kin.csv");
    for (guess, want) in [
        ("1,2,3", "--guess `1,2,3`: expected 6 numbers x,y,z,phi_x,phi_y,phi_z, found 3"),
        ("-1.5,0,1,0,zero,0", "--guess `-1.5,0,1,0,zero,0`: phi_y = `zero` is not a number"),
        ("-1.5,0,inf,0,0,0", "--guess `-1.5,0,inf,0,0,0`: z = `inf` is not finite"),
    ] {
        let out = sgp(&["fk", "--lengths", arg(&kin), "--guess", guess]);
        assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
        assert!(stderr(&out).contains(want), "{}", stderr(&out));
        assert!(out.stdout.is_empty());
    }
    let out = sgp(&["fk", "--lengths", arg(&kin), "--guess", "-1.5,0,1,0,0,0", "--cold"]);
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    assert_eq!(sgp(&["fk"]).status.code(), Some(2));
    assert_eq!(sgp(&["fk", "--lengths", arg(&kin), "--platform", "nope"]).status.code(), Some(2));
    let out = sgp(&["fk", "--lengths", arg(&kin), "--plot", "x.pdf"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(stderr(&out).contains("x.pdf: the plot file must end in .svg or .png"), "{}", stderr(&out));
}

/// Case 1's limb file with `edit` applied to its lines (header first).
fn edited_kin(name: &str, edit: impl Fn(&mut Vec<Vec<String>>)) -> PathBuf {
    let text = std::fs::read_to_string(data("case1_kin.csv")).unwrap();
    let mut lines: Vec<Vec<String>> = text.lines().map(|l| l.split(',').map(str::to_string).collect()).collect();
    edit(&mut lines);
    write_tmp(name, &(lines.iter().map(|l| l.join(",")).collect::<Vec<_>>().join("\n") + "\n"))
}

fn drop_column(lines: &mut [Vec<String>], name: &str) {
    let j = lines[0].iter().position(|h| h == name).unwrap();
    for l in lines {
        l.remove(j);
    }
}

fn set_field(lines: &mut [Vec<String>], line: usize, name: &str, value: &str) {
    let j = lines[0].iter().position(|h| h == name).unwrap();
    lines[line - 1][j] = value.to_string();
}

#[test]
fn fk_malformed_input_names_file_line_and_field_and_exits_2() {
    let missing = edited_kin("no-d3.csv", |l| drop_column(l, "d3"));
    let partial = edited_kin("partial.csv", |l| drop_column(l, "dot_d4"));
    let no_rates = edited_kin("no-rates.csv", |l| {
        for i in 1..=6 {
            drop_column(l, &format!("dot_d{i}"));
        }
    });
    let text = edited_kin("text.csv", |l| set_field(l, 4, "d2", "abc"));
    let cases = [
        (missing.clone(), format!("{}:1: no column `d3` (the header needs t,d1,d2,d3,d4,d5,d6)", missing.display())),
        (
            partial.clone(),
            format!(
                "{}:1: column `dot_d1` is there but `dot_d4` is not (give all of dot_d1,dot_d2,dot_d3,dot_d4,dot_d5,dot_d6 or none)",
                partial.display()
            ),
        ),
        (no_rates.clone(), format!("{}:1: the columns ddot_d1..ddot_d6 need dot_d1..dot_d6 as well", no_rates.display())),
        (text.clone(), format!("{}:4: field `d2` = `abc` is not a number", text.display())),
        (PathBuf::from("nope-no-such-lengths.csv"), "nope-no-such-lengths.csv: cannot read".to_string()),
    ];
    for (path, want) in cases {
        assert_refused(&["fk", "--lengths"], &path, &want);
    }
}

/// `sgp COMMAND... PATH` refuses the input file: exit 2, `want` in its
/// message, no panic, no output written.
fn assert_refused(command: &[&str], path: &Path, want: &str) {
    let out = sgp(&[command, &[arg(path)]].concat());
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(2), "{}: {err}", path.display());
    assert!(err.contains(want), "want {want:?}, got {err}");
    assert!(!err.contains("panicked"), "{err}");
    assert!(out.stdout.is_empty(), "output written for {}", path.display());
}

#[test]
fn fk_bad_rows_get_their_status_and_exit_1() {
    // Line 5: a NaN length; line 8: limb 1 far too short for the others
    // (no pose has these lengths); line 11: t is NaN.
    let path = edited_kin("bad-rows.csv", |l| {
        set_field(l, 5, "d4", "nan");
        set_field(l, 8, "d1", "0.2");
        set_field(l, 11, "t", "NaN");
    });
    for extra in [&[][..], &["--cold"][..]] {
        let mut args = vec!["fk", "--lengths", arg(&path)];
        args.extend_from_slice(extra);
        let out = sgp(&args);
        let err = stderr(&out);
        assert_eq!(out.status.code(), Some(1), "{err}");
        let (header, rows) = parse_bytes(&out.stdout);
        assert_eq!(rows.len(), 201);
        let status = |line: usize| rows[line - 2].last().unwrap().as_str();
        assert_eq!(status(5), "non_finite_input");
        // Lengths of no pose: Newton stops, by its step budget or at a
        // singular Jacobian on the way, depending on where it starts.
        let no_pose = status(8);
        assert!(matches!(no_pose, "not_converged" | "singular_jacobian"), "{no_pose}: {err}");
        assert_eq!(status(11), "non_finite_input");
        for line in [5, 8, 11] {
            let r = &rows[line - 2];
            assert_eq!(r.len(), header.len());
            assert!(r[1..r.len() - 1].iter().all(String::is_empty), "line {line}: {r:?}");
        }
        assert_eq!(rows[3][0], "0.03141592653589793", "t is written as read");
        // The mean of the Newton steps is over the rows solved.
        let solved: Vec<f64> =
            rows.iter().filter(|r| r.last().unwrap() == "ok").map(|r| r[r.len() - 2].parse().unwrap()).collect();
        let mean = solved.iter().sum::<f64>() / solved.len() as f64;
        assert!(err.contains(&format!("(mean {mean:.2})")), "mean {mean:.2}: {err}");
        assert_eq!(rows[9][0], "NaN");
        // The rows after a failure are solved again (warm: from the last good answer).
        let ok = rows.iter().filter(|r| r.last().unwrap() == "ok").count();
        assert_eq!(ok, 198, "{err}");
        assert!(err.contains("rows: 201 (198 ok, 3 failed)"), "{err}");
        assert!(err.contains("non_finite_input: 2") && err.contains(&format!("{no_pose}: 1")), "{err}");
        assert!(err.contains("first failure at line 5 (t = 0.03141592653589793 s)"), "{err}");
        assert!(err.contains("input d[3] is not finite"), "{err}");
        assert_full_precision(&rows, 0..header.len() - 2);
    }
}

#[test]
fn fk_plot_and_output_problems() {
    let kin = data("case1_kin.csv");
    let svg = tmp("fk.svg");
    let out = sgp(&["fk", "--lengths", arg(&kin), "--out", arg(&tmp("fk.csv")), "--plot", arg(&svg)]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let text = std::fs::read_to_string(&svg).unwrap();
    assert!(text.starts_with("<svg width=\"1100\" height=\"800\""));
    for label in ["time t (s)", "position of P (m)", "roll-pitch-yaw angles (rad)", "phi_z", ">\nz\n</text>"] {
        assert!(text.contains(label), "svg lacks {label}");
    }
    // The plot's directory is checked before anything is written.
    let csv = tmp("fk-plot-dir.csv");
    let _ = std::fs::remove_file(&csv);
    let out = sgp(&["fk", "--lengths", arg(&kin), "--out", arg(&csv), "--plot", "/nonexistent-sgp-dir/x.svg"]);
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(4), "{err}");
    assert!(err.contains("/nonexistent-sgp-dir/x.svg") && err.contains("does not exist"), "{err}");
    assert!(!csv.exists(), "the CSV was written before the plot's directory was checked");
    let out = sgp(&["fk", "--lengths", arg(&kin), "--out", "/nonexistent-sgp-dir/x.csv"]);
    assert_eq!(out.status.code(), Some(4), "{}", stderr(&out));
    assert!(stderr(&out).contains("/nonexistent-sgp-dir/x.csv"), "{}", stderr(&out));
}

/// Compares a `sgp forward` output with a reference `fd/*_fd_out.csv`: the
/// same columns plus `status`, every row ok, per column max |error| over
/// max |reference| <= 1e-9. Returns the worst such ratio.
fn check_forward_against_reference(out: &[u8], reference: &str) -> f64 {
    let (header, rows) = parse_bytes(out);
    let (ref_header, ref_rows) = parse_bytes(&std::fs::read(data(reference)).unwrap());
    assert_eq!(header[..header.len() - 1], ref_header[..]);
    assert_eq!(header.last().unwrap(), "status");
    assert_eq!(rows.len(), ref_rows.len());
    assert!(rows.iter().all(|r| r.last().unwrap() == "ok"));
    let mut worst = 0.0f64;
    for c in 0..ref_header.len() {
        let scale = ref_rows.iter().map(|r| r[c].parse::<f64>().unwrap().abs()).fold(1e-300, f64::max);
        let err = rows
            .iter()
            .zip(&ref_rows)
            .map(|(g, w)| (g[c].parse::<f64>().unwrap() - w[c].parse::<f64>().unwrap()).abs())
            .fold(0.0, f64::max);
        assert!(err <= 1e-9 * scale, "{reference} column {}: error {err:e}, scale {scale:e}", ref_header[c]);
        worst = worst.max(err / scale);
    }
    worst
}

#[test]
fn forward_matches_the_reference() {
    let desk6 = data("desk6.toml");
    for (case, platform, rows) in [("case1", "tsai2000", 201), ("p1", arg(&desk6), 401)] {
        let input = data(&format!("fd/{case}_fd.csv"));
        let out = sgp(&["forward", "--platform", platform, "--input", arg(&input)]);
        let err = stderr(&out);
        assert_eq!(out.status.code(), Some(0), "{err}");
        assert!(err.contains(&format!("rows: {rows} ({rows} ok, 0 failed)")), "{err}");
        // The summary's conditions are the worst of the library's, row by row.
        let model = load_platform(platform).unwrap();
        let table = load_columns(&input, &sgp_cli::forward_cmd::FORWARD_COLUMNS).unwrap();
        let mut fws = sgp_core::forward_dynamics::FdWorkspace::new(&model);
        let (mut system, mut mass) = (0.0f64, 0.0f64);
        for (_, v) in &table.rows {
            let s = sgp_core::Sample {
                t: v[0],
                x: std::array::from_fn(|k| v[1 + k]),
                xd: std::array::from_fn(|k| v[7 + k]),
                xdd: [0.0; 6],
            };
            sgp_core::forward_dynamics::forward_dynamics(&model, &mut fws, &s, &std::array::from_fn(|i| v[13 + i]))
                .unwrap();
            (system, mass) = (system.max(fws.solution().condition), mass.max(fws.solution().mass_condition));
        }
        let line = format!("worst condition: platform system {system:.3e}, mass matrix {mass:.3e}");
        assert!(err.contains(&line), "want {line:?} in {err}");
        let worst = check_forward_against_reference(&out.stdout, &format!("fd/{case}_fd_out.csv"));
        println!("{case}: worst column error {worst:.1e} of the column's largest |value|");
        let (header, rows) = parse_bytes(&out.stdout);
        assert_full_precision(&rows, 0..header.len() - 1);
    }
}

#[test]
fn forward_output_to_a_file_and_problems_with_it() {
    let input = data("fd/case1_fd.csv");
    let path = tmp("fd-out.csv");
    let out = sgp(&["forward", "--input", arg(&input), "--out", arg(&path)]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    assert!(out.stdout.is_empty());
    check_forward_against_reference(&std::fs::read(&path).unwrap(), "fd/case1_fd_out.csv");
    let out = sgp(&["forward", "--input", arg(&input), "--out", "/nonexistent-sgp-dir/x.csv"]);
    assert_eq!(out.status.code(), Some(4), "{}", stderr(&out));
    assert!(stderr(&out).contains("/nonexistent-sgp-dir/x.csv"), "{}", stderr(&out));
    assert_eq!(sgp(&["forward", "--input", arg(&input), "--platform", "nope"]).status.code(), Some(2));
    assert_eq!(sgp(&["forward"]).status.code(), Some(2));
}

/// The forward-dynamics input of case 1 with `edit` applied to its lines (header first).
fn edited_fd(name: &str, edit: impl Fn(&mut Vec<Vec<String>>)) -> PathBuf {
    let text = std::fs::read_to_string(data("fd/case1_fd.csv")).unwrap();
    let mut lines: Vec<Vec<String>> = text.lines().map(|l| l.split(',').map(str::to_string).collect()).collect();
    edit(&mut lines);
    write_tmp(name, &(lines.iter().map(|l| l.join(",")).collect::<Vec<_>>().join("\n") + "\n"))
}

#[test]
fn forward_malformed_input_names_file_line_and_field_and_exits_2() {
    let missing = edited_fd("fd-no-tau3.csv", |l| drop_column(l, "tau3"));
    let text = edited_fd("fd-text.csv", |l| set_field(l, 7, "dphi_y", "0.1rad"));
    let short = edited_fd("fd-short.csv", |l| {
        l[8].pop();
    });
    let cases = [
        (missing.clone(), format!("{}:1: no column `tau3` (the header needs t,x,y,z,", missing.display())),
        (text.clone(), format!("{}:7: field `dphi_y` = `0.1rad` is not a number", text.display())),
        (short.clone(), format!("{}:9: expected 19 fields (as the header), found 18", short.display())),
        (PathBuf::from("nope-no-such-fd.csv"), "nope-no-such-fd.csv: cannot read".to_string()),
    ];
    for (path, want) in cases {
        assert_refused(&["forward", "--input"], &path, &want);
    }
}

#[test]
fn forward_bad_rows_get_their_status_and_exit_1() {
    // Line 3: a NaN force; line 6: a NaN pose; line 9: pitch 90 deg;
    // line 12: the platform joints in the base plane (every limb
    // horizontal: a singular pose).
    let path = edited_fd("fd-bad-rows.csv", |l| {
        set_field(l, 3, "tau2", "nan");
        set_field(l, 6, "y", "NaN");
        set_field(l, 9, "phi_y", &std::f64::consts::FRAC_PI_2.to_string());
        set_field(l, 12, "z", "0.4");
        set_field(l, 15, "t", "NaN");
    });
    let out = sgp(&["forward", "--input", arg(&path)]);
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(1), "{err}");
    let (header, rows) = parse_bytes(&out.stdout);
    assert_eq!(rows.len(), 201);
    let status = |line: usize| rows[line - 2].last().unwrap().as_str();
    assert_eq!(
        [status(3), status(6), status(9), status(12), status(15)],
        ["non_finite_input", "non_finite_input", "pitch_singular", "singular_pose", "non_finite_input"],
        "{err}"
    );
    for line in [3, 6, 9, 12, 15] {
        let r = &rows[line - 2];
        assert_eq!(r.len(), header.len());
        assert!(r[1..r.len() - 1].iter().all(String::is_empty), "line {line}: {r:?}");
    }
    assert!(err.contains("rows: 201 (196 ok, 5 failed)"), "{err}");
    assert!(err.contains("first failure at line 3") && err.contains("tau[1] is not finite"), "{err}");
    assert!(err.contains("non_finite_input: 3") && err.contains("pitch_singular: 1"), "{err}");
    assert_full_precision(&rows, 0..header.len() - 1);
}

#[test]
fn both_helps_show_the_exit_code_table() {
    for cmd in ["fk", "forward"] {
        let out = sgp(&[cmd, "--help"]);
        let text = String::from_utf8_lossy(&out.stdout);
        assert!(out.status.success() && text.contains("Exit codes (sgp and sgpd):"), "sgp {cmd} --help:\n{text}");
    }
}

/// `sgp fk --remote` and `sgp forward --remote` write the offline output
/// byte for byte: forward kinematics warm-started row after row by the
/// daemon (the first row cold, or from `--guess`, or every row cold), on
/// both platforms, and a file with bad rows (their statuses the same).
#[test]
fn remote_fk_and_forward_are_the_offline_output_byte_for_byte() {
    let _serial = sgp_tests::exclusive();
    let _watchdog = sgp_tests::watchdog("remote-forward", 120);
    // A file with bad rows: a NaN length, a non-finite t, lengths of no pose.
    let kin = std::fs::read_to_string(data("case1_kin.csv")).unwrap();
    let mut lines: Vec<String> = kin.lines().take(40).map(str::to_string).collect();

    let mut cells: Vec<String> = lines[7].split(',').map(str::to_string).collect();
    cells[0] = "inf".into();
    lines[7] = cells.join(",");
    let mut cells: Vec<String> = lines[9].split(',').map(str::to_string).collect();
    let d1_col = kin.lines().next().unwrap().split(',').position(|c| c == "d1").unwrap();
    cells[d1_col] = "9.0".into();
    lines[9] = cells.join(",");
    let bad = tmp("bad_kin.csv");
    std::fs::write(&bad, lines.join("\n") + "\n").unwrap();
    for (plat, kin, fd) in [("tsai2000", "case1_kin.csv", "fd/case1_fd.csv"), ("desk6", "p1_kin.csv", "fd/p1_fd.csv")] {
        let platform = if plat == "tsai2000" { plat.to_string() } else { data("desk6.toml").display().to_string() };
        let scope = sgp_tests::Scope::new(&format!("remote-{plat}"));
        let daemon = scope.daemon(&["--platform", &platform]);
        let remote = ["--remote", "--service", scope.service.as_str()];
        let (kin, fd) = (data(kin), data(fd));
        let mut runs: Vec<Vec<&str>> = vec![
            vec!["fk", "--platform", &platform, "--lengths", arg(&kin)],
            vec!["fk", "--platform", &platform, "--lengths", arg(&kin), "--cold"],
            vec!["forward", "--platform", &platform, "--input", arg(&fd)],
        ];
        if plat == "tsai2000" {
            runs.push(vec!["fk", "--lengths", arg(&bad)]);
            runs.push(vec!["fk", "--lengths", arg(&kin), "--guess", "-1.45,0.05,1.05,0,0,0"]);
        }
        for run in runs {
            let offline = scope.sgp(&run);
            let through = scope.sgp(&[&run[..], &remote[..]].concat());
            assert_eq!(offline.status.code(), through.status.code(), "{run:?}: {}", stderr(&through));
            assert!(matches!(offline.status.code(), Some(0 | 1)), "{run:?}: {}", stderr(&offline));
            assert!(!offline.stdout.is_empty());
            assert!(offline.stdout == through.stdout, "{run:?}: the remote output differs");
        }
        // A typo in the service name: the running daemon is named.
        let typo = format!("{}x", scope.service);
        let out = scope.sgp(&["fk", "--lengths", arg(&kin), "--remote", "--service", &typo, "--timeout-ms", "100"]);
        assert_eq!(out.status.code(), Some(4), "{}", stderr(&out));
        let wanted = format!("no sgpd serves `{typo}`");
        assert!(stderr(&out).contains(&wanted), "{}", stderr(&out));
        assert!(stderr(&out).contains(&format!("did you mean `{}`?", scope.service)), "{}", stderr(&out));
        daemon.stop();
    }
}
