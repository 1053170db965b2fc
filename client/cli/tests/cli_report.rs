//! `sgp report` end to end, with the real binary: its figures against
//! `sgp solve` (the peak forces of its summary on the paper's case 1; the
//! peak |tau| and the RMS of tau recomputed by hand from its CSV), the joint
//! bends of a hand-computed pose, the verdicts' text, a self-contained page,
//! and bad arguments.

mod common;
use common::{data, sgp, tmp_dir};

/// Runs `sgp report ARGS --out DIR`; returns figures.csv as (header, rows).
fn report(dir: &std::path::Path, args: &[&str]) -> (Vec<String>, Vec<Vec<String>>) {
    let mut all = vec!["report"];
    all.extend(args);
    all.extend(["--out", dir.to_str().unwrap()]);
    let out = sgp(&all);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let text = std::fs::read_to_string(dir.join("figures.csv")).unwrap();
    let mut lines = text.lines();
    let header: Vec<String> = lines.next().unwrap().split(',').map(str::to_string).collect();
    // The run name is quoted and holds a comma: split it off first.
    let rows = lines
        .map(|l| {
            let end = l[1..].find('"').unwrap() + 2;
            let mut r = vec![l[..end].to_string()];
            r.extend(l[end + 1..].split(',').map(str::to_string));
            r
        })
        .collect();
    (header, rows)
}

fn col(header: &[String], name: &str) -> usize {
    header.iter().position(|h| h == name).unwrap_or_else(|| panic!("no column {name}"))
}

#[test]
fn the_peak_forces_of_case_1_are_those_of_sgp_solve() {
    let (header, rows) = report(&tmp_dir("case1"), &["--case", "1"]);
    assert_eq!(rows.len(), 6);
    let solve = sgp(&["solve", "--case", "1"]);
    assert!(solve.status.success());
    let summary = String::from_utf8_lossy(&solve.stderr);
    let (peak, at) = (col(&header, "peak_abs_tau"), col(&header, "t_peak_abs_tau"));
    for (i, r) in rows.iter().enumerate() {
        let (p, t): (f64, f64) = (r[peak].parse().unwrap(), r[at].parse().unwrap());
        // The summary prints the signed tau to 4 decimals and t to 6.
        let line = summary.lines().find(|l| l.trim_start().starts_with(&format!("limb {}:", i + 1))).unwrap();
        assert!(line.contains(&format!("{p:10.4} N at t = {t:.6} s")), "limb {}: {p} at {t} vs `{line}`", i + 1);
    }
    // Recomputed by hand from sgp solve's CSV: the peak abs(tau) and the RMS
    // of tau, in the same order of operations, equal bit for bit.
    let csv = String::from_utf8(solve.stdout).unwrap();
    let taus: Vec<Vec<f64>> =
        csv.lines().skip(1).map(|l| l.split(',').skip(1).take(6).map(|v| v.parse().unwrap()).collect()).collect();
    assert_eq!(taus.len(), 201);
    let rms = col(&header, "rms_tau");
    for (i, r) in rows.iter().enumerate() {
        let by_hand_peak = taus.iter().map(|t| t[i].abs()).fold(f64::NEG_INFINITY, f64::max);
        let by_hand_rms = (taus.iter().map(|t| t[i] * t[i]).fold(0.0, |a, b| a + b) / taus.len() as f64).sqrt();
        assert_eq!(r[peak].parse::<f64>().unwrap(), by_hand_peak, "limb {} peak", i + 1);
        assert_eq!(r[rms].parse::<f64>().unwrap(), by_hand_rms, "limb {} RMS", i + 1);
    }
}

#[test]
fn the_joint_bends_of_a_hand_computed_pose() {
    // tsai2000 at p = (-1.5, 0, 1), pitch q = 0.2 rad (A_P = Ry(q)), at rest:
    // limb 1 from a_1 = (-2.12, 1.374, 0) to B_1 = p + Ry(q) (0.17, 0.595, -0.4).
    let q: f64 = 0.2;
    let (s, c) = q.sin_cos();
    let e = [-1.5 + 0.17 * c - 0.4 * s + 2.12, 0.595 - 1.374, 1.0 - 0.17 * s - 0.4 * c];
    let n = (e[0] * e[0] + e[1] * e[1] + e[2] * e[2]).sqrt();
    let universal = (e[2] / n).acos();
    let spherical = ((e[0] * s + e[2] * c) / n).acos();
    let dir = tmp_dir("pose");
    let file = dir.join("pose.csv");
    let header = "t,x,y,z,phi_x,phi_y,phi_z,vx,vy,vz,dphi_x,dphi_y,dphi_z,ax,ay,az,ddphi_x,ddphi_y,ddphi_z";
    std::fs::write(&file, format!("{header}\n0.0,-1.5,0.0,1.0,0.0,{q:?},0.0{}\n", ",0.0".repeat(12))).unwrap();
    let (h, rows) = report(&dir, &["--trajectory", file.to_str().unwrap()]);
    let got = |name: &str| rows[0][col(&h, name)].parse::<f64>().unwrap();
    assert!((got("peak_universal_bend") - universal).abs() < 1e-15, "{} vs {universal}", got("peak_universal_bend"));
    assert!((got("peak_spherical_bend") - spherical).abs() < 1e-15, "{} vs {spherical}", got("peak_spherical_bend"));
}

#[test]
fn the_verdicts_name_value_limit_and_share() {
    let dir = tmp_dir("verdicts");
    let plat = data("tsai2000_limits.toml");
    let (header, rows) = report(&dir, &["--platform", plat.to_str().unwrap(), "--case", "1"]);
    let md = std::fs::read_to_string(dir.join("report.md")).unwrap();
    // Case 1's largest force is limb 4's 15.2515 N, of 20 N, where its
    // peak abs(tau) is (figures.csv, and the reference case1_out.csv).
    let col = |name: &str| header.iter().position(|h| h == name).unwrap();
    let limb4 = rows.iter().find(|r| r[col("limb")] == "4").unwrap();
    let t_force: f64 = limb4[col("t_peak_abs_tau")].parse().unwrap();
    let t_speed: f64 = limb4[col("t_peak_abs_speed")].parse().unwrap();
    let reference = std::fs::read_to_string(data("case1_out.csv")).unwrap();
    let tau4 = reference.lines().next().unwrap().split(',').position(|h| h == "tau4").unwrap();
    let row = |l: &str| l.split(',').map(|v| v.parse::<f64>().unwrap()).collect::<Vec<f64>>();
    let peak = reference.lines().skip(1).map(row).max_by(|a, b| a[tau4].abs().total_cmp(&b[tau4].abs())).unwrap();
    assert_eq!(peak[0], t_force, "the reference's peak abs(tau4) is elsewhere");
    let at = |t: f64| format!("case 1, linear motion, t = {} s", sgp_plot::short(t));
    let force = format!("| force | 15.3 N, limb 4 | {} | 20 N | 76 % | ok |", at(t_force));
    assert!(md.contains(&force), "{force}\n{md}");
    let speed = format!("| speed | 1.032 m/s, limb 4 | {} | 1.5 m/s | 69 % | ok |", at(t_speed));
    assert!(md.contains(&speed), "{speed}\n{md}");
    assert!(md.contains("| stroke | "), "{md}");
    let html = std::fs::read_to_string(dir.join("report.html")).unwrap();
    for fetch in ["<script", " src=", "<link", "url(", "@import"] {
        assert!(!html.contains(fetch), "the page is not self-contained: `{fetch}`");
    }
    assert_eq!(html.matches("<svg ").count(), 1, "one plot per run");
    // The contents link the verdicts and each run to their headings.
    assert!(html.contains("<nav id=\"contents\">") && html.contains("<a href=\"#verdicts\">Verdicts</a>"), "{html}");
    assert!(html.contains("<a href=\"#run1\">case 1, linear motion</a>") && html.contains("<h2 id=\"run1\">"));
    assert!(html.contains("<h2 id=\"verdicts\">") && md.contains("[case 1, linear motion](#run1)"));
    // Samples out of stroke fail the stroke verdict (case 7 leaves it).
    let dir7 = tmp_dir("case7");
    report(&dir7, &["--platform", plat.to_str().unwrap(), "--case", "7"]);
    let md = std::fs::read_to_string(dir7.join("report.md")).unwrap();
    let line = md.lines().find(|l| l.starts_with("| stroke |")).unwrap();
    assert!(line.contains("; 146 samples out of stroke |") && line.ends_with("| EXCEEDED |"), "{line}");
    assert!(md.contains("201 samples, 55 solved (failed: 146 out_of_stroke)"), "{md}");
    // A payload needs more force.
    let heavy = tmp_dir("heavy");
    report(&heavy, &["--platform", plat.to_str().unwrap(), "--case", "1", "--payload-mass", "1.0"]);
    let md = std::fs::read_to_string(heavy.join("report.md")).unwrap();
    assert!(md.contains("| force | ") && !md.contains("| force | 15.3 N"), "{md}");
}

#[test]
fn bad_arguments_are_refused_with_exit_2() {
    let out = tmp_dir("bad");
    let o = sgp(&["report", "--out", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    let o = sgp(&["report", "--case", "1", "--payload-mass", "-1", "--out", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--payload-mass"));
    let o = sgp(&["report", "--trajectory", "/nonexistent.csv", "--out", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
}

/// The limb table of report.md says what figures.csv holds, in its units:
/// the peak force's time, d min .. max (4 decimals), the joint bends in
/// degrees (2 decimals); `--all-cases` with one of them given again runs it
/// once; an exceeded verdict's row is marked on the page.
#[test]
fn the_limb_table_is_the_figures_in_its_units() {
    let dir = tmp_dir("limb-table");
    let (header, rows) = report(&dir, &["--case", "1"]);
    let md = std::fs::read_to_string(dir.join("report.md")).unwrap();
    let table: Vec<Vec<&str>> = md
        .lines()
        .skip_while(|l| !l.starts_with("| limb | peak abs(tau) (N) | at t (s) |"))
        .skip(2)
        .take(6)
        .map(|l| l.trim_matches('|').split(" | ").map(str::trim).collect())
        .collect();
    assert_eq!(table.len(), 6, "{md}");
    for (r, t) in rows.iter().zip(&table) {
        let f = |name: &str| r[col(&header, name)].parse::<f64>().unwrap();
        assert_eq!(t[2], format!("{:.4}", f("t_peak_abs_tau")), "limb {}: at t", t[0]);
        assert_eq!(t[7], format!("{:.4} .. {:.4}", f("d_min"), f("d_max")), "limb {}: d", t[0]);
        assert_ne!(f("d_min"), f("d_max"), "limb {}: case 1 moves every limb", t[0]);
        assert_eq!(t[8], format!("{:.2}", f("peak_universal_bend").to_degrees()), "limb {}: U-joint", t[0]);
        assert_eq!(t[9], format!("{:.2}", f("peak_spherical_bend").to_degrees()), "limb {}: S-joint", t[0]);
    }
    let all = tmp_dir("all-cases");
    let (_, rows) = report(&all, &["--all-cases", "--case", "3"]);
    assert_eq!(rows.len(), 7 * 6, "case 3 twice?");
    // Case 7 leaves the stroke: the page marks that verdict's row.
    let dir7 = tmp_dir("case7-page");
    report(&dir7, &["--platform", data("tsai2000_limits.toml").to_str().unwrap(), "--case", "7"]);
    let html = std::fs::read_to_string(dir7.join("report.html")).unwrap();
    assert!(html.contains("<tr class=\"bad\"><td>stroke</td>"), "no row marked");
    assert!(!html.contains("<tr class=\"bad\"><td>force</td>"), "a verdict within its limit marked");
}

/// A trajectory whose file name holds `&`, `<` and `"`: escaped once on
/// the page, quoted (the quote doubled) in figures.csv.
#[test]
fn a_run_named_with_markup_and_quotes_is_escaped() {
    let src = std::fs::read_to_string(data("p1.csv")).unwrap();
    let dir = tmp_dir("odd-name");
    let path = dir.join("a&b<c\"d.csv");
    std::fs::write(&path, src).unwrap();
    let out_dir = dir.join("out");
    let out = sgp(&[
        "report",
        "--platform",
        data("desk6.toml").to_str().unwrap(),
        "--trajectory",
        path.to_str().unwrap(),
        "--out",
        out_dir.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let html = std::fs::read_to_string(out_dir.join("report.html")).unwrap();
    assert!(html.contains("a&amp;b&lt;c&quot;d.csv"), "not escaped");
    assert!(!html.contains("&amp;lt;") && !html.contains("a&b<c"), "escaped twice, or not at all");
    let csv = std::fs::read_to_string(out_dir.join("figures.csv")).unwrap();
    let name = format!("\"{}\"", path.display().to_string().replace('"', "\"\""));
    assert_eq!(csv.lines().skip(1).filter(|l| l.starts_with(&format!("{name},"))).count(), 6, "{csv}");
}
