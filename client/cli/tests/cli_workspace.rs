//! `sgp workspace` end to end, with the real binary: the files it writes,
//! the same map on one thread and on several, and (proptest) random grid
//! points of both reference platforms (with a stroke and `[limits]`)
//! against `sgp solve` on that single pose at rest: a reachable point solves
//! `ok` within every limit, any other does not, for the reason its class
//! names.

use std::path::Path;
use std::sync::OnceLock;

use proptest::prelude::*;

mod common;
use common::{data, sgp, tmp_dir};

/// The two platforms and their maps' z slices (m).
const PLATFORMS: [(&str, &str); 2] = [("tsai2000_limits.toml", "1.0,1.25"), ("desk6_limits.toml", "0.18,0.22")];

/// Runs `sgp workspace` on platform `k` into `dir` with `threads`; returns
/// the rows of position.csv and orientation.csv (header dropped).
fn map(k: usize, dir: &Path, threads: &str) -> Vec<String> {
    let (plat, zs) = PLATFORMS[k];
    let at = if k == 0 { "-1.5,0,1.1" } else { "0,0,0.2" };
    let plat = data(plat);
    #[rustfmt::skip]
    let out = sgp(&[
        "workspace",
        "--platform", plat.to_str().unwrap(),
        "--grid", "23,19",
        "--z", zs,
        "--orientation", "0,0,0",
        "--orientation", "0.15,-0.1,0.3",
        "--at", at,
        "--max-condition", "1e6",
        "--threads", threads,
        "--out", dir.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let mut rows = Vec::new();
    for f in ["position.csv", "orientation.csv"] {
        let text = std::fs::read_to_string(dir.join(f)).unwrap();
        let mut lines = text.lines();
        assert_eq!(lines.next(), Some("x,y,z,phi_x,phi_y,phi_z,class,condition"));
        rows.extend(lines.map(str::to_string));
    }
    rows
}

/// Both platforms' maps, made once.
fn maps() -> &'static [Vec<String>; 2] {
    static MAPS: OnceLock<[Vec<String>; 2]> = OnceLock::new();
    MAPS.get_or_init(|| [map(0, &tmp_dir("map0"), "2"), map(1, &tmp_dir("map1"), "2")])
}

#[test]
fn the_maps_are_written_and_do_not_depend_on_the_threads() {
    for k in 0..2 {
        let dir = tmp_dir(&format!("one{k}"));
        let one = map(k, &dir, "1");
        assert_eq!(one, maps()[k], "platform {k}: 1 thread and 2 threads differ");
        assert_eq!(one.len(), 23 * 19 * 2 * 2 + 23 * 19);
        for f in ["xy_o1_z1.svg", "xy_o1_z2.svg", "xy_o2_z1.svg", "xy_o2_z2.svg", "rp.svg"] {
            let svg = std::fs::read_to_string(dir.join(f)).unwrap();
            assert!(svg.starts_with("<svg width=\"900\" height=\"680\"") && svg.contains("<rect"), "{f}");
        }
        let reachable = one.iter().filter(|r| r.contains(",reachable,")).count();
        assert!(reachable > 20 && reachable < one.len() - 20, "platform {k}: {reachable} reachable");
    }
}

#[test]
fn bad_arguments_are_refused_with_exit_2() {
    let out = tmp_dir("bad");
    for (args, msg) in [
        (vec!["--grid", "0,5"], "--grid"),
        (vec!["--x", "1,0", "--z", "1"], "--x `1,0`: MIN must be below MAX"),
        (vec!["--orientation", "0,0", "--z", "1"], "--orientation `0,0`: expected 3 numbers"),
        (vec!["--x", "1,1", "--z", "1"], "--x `1,1`: MIN must be below MAX"),
        (vec!["--orientation", "nan,0,0", "--z", "1"], "--orientation `nan,0,0`: `nan` is not finite"),
        (vec!["--grid", "2001,1", "--z", "1"], "--grid `2001,1`: two whole numbers in 1..=2000"),
    ] {
        let mut all = vec!["workspace", "--out", out.to_str().unwrap()];
        all.extend(args);
        let o = sgp(&all);
        assert_eq!(o.status.code(), Some(2), "{all:?}");
        assert!(String::from_utf8_lossy(&o.stderr).contains(msg), "{all:?}: {}", String::from_utf8_lossy(&o.stderr));
    }
    // The largest grid side is taken.
    let o = sgp(&["workspace", "--grid", "2000,1", "--z", "1", "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(zs_of(&out).len(), 2000);
}

/// The numbers of a CSV row (empty and class fields as NaN).
fn numbers_of(row: &str) -> Vec<f64> {
    row.split(',').map(|f| f.parse().unwrap_or(f64::NAN)).collect()
}

/// The rows' order, as the module's documentation gives it and the heat
/// maps read it: position.csv by orientation, then z slice, then y, with x
/// fastest; orientation.csv by pitch with roll fastest, at `--at` and
/// `--yaw`. (A map drawn from rows in another order is transposed or
/// shows another slice; the class of each row is its own pose's either
/// way, which the property test below checks.)
#[test]
fn the_rows_run_x_fastest_then_y_slice_orientation_and_roll_fastest() {
    let (nx, ny) = (23, 19);
    for (k, rows) in maps().iter().enumerate() {
        let zs: Vec<f64> = PLATFORMS[k].1.split(',').map(|z| z.parse().unwrap()).collect();
        let orientations = [[0.0, 0.0, 0.0], [0.15, -0.1, 0.3]];
        let at: [f64; 3] = if k == 0 { [-1.5, 0.0, 1.1] } else { [0.0, 0.0, 0.2] };
        let rows: Vec<Vec<f64>> = rows.iter().map(|r| numbers_of(r)).collect();
        let (position, orientation) = rows.split_at(nx * ny * zs.len() * orientations.len());
        for (r, row) in position.iter().enumerate() {
            let (i, j, slice, o) = (r % nx, (r / nx) % ny, (r / (nx * ny)) % zs.len(), r / (nx * ny * zs.len()));
            assert_eq!(row[0], position[i][0], "platform {k} row {r}: x");
            assert_eq!(row[1], position[j * nx][1], "platform {k} row {r}: y");
            assert_eq!(row[2], zs[slice], "platform {k} row {r}: z");
            assert_eq!(row[3..6], orientations[o], "platform {k} row {r}: orientation");
        }
        for (r, row) in orientation.iter().enumerate() {
            let (i, j) = (r % nx, r / nx);
            assert_eq!(row[..3], at, "platform {k} orientation row {r}: position");
            assert_eq!((row[3], row[4], row[5]), (orientation[i][3], orientation[j * nx][4], 0.0), "row {r}");
        }
        // The axes themselves: increasing, from MIN to MAX (roll and pitch
        // from the defaults -0.6..0.6).
        let increasing = |v: &mut dyn Iterator<Item = f64>| v.collect::<Vec<_>>().windows(2).all(|w| w[0] < w[1]);
        assert!(increasing(&mut position[..nx].iter().map(|r| r[0])), "platform {k}: x");
        assert!(increasing(&mut position.iter().step_by(nx).take(ny).map(|r| r[1])), "platform {k}: y");
        let roll: Vec<f64> = orientation[..nx].iter().map(|r| r[3]).collect();
        let pitch: Vec<f64> = orientation.iter().step_by(nx).map(|r| r[4]).collect();
        assert_eq!((roll[0], roll[nx - 1], pitch[0], pitch[ny - 1]), (-0.6, 0.6, -0.6, 0.6), "platform {k}");
        assert!(increasing(&mut roll.into_iter()) && increasing(&mut pitch.into_iter()), "platform {k}");
    }
}

/// Each map shows its own slice: with a second z slice beyond the stroke
/// (every pose out of stroke) under two orientations, the maps of that
/// slice have no reachable cell (their legends: no condition scale) and
/// the others do; a class that does not occur is not counted in the
/// summary; a condition that was not computed is an empty field, not NaN.
#[test]
fn each_map_shows_its_own_slice_and_the_summary_counts_what_occurs() {
    let dir = tmp_dir("slices");
    let plat = data("tsai2000_limits.toml");
    #[rustfmt::skip]
    let out = sgp(&[
        "workspace", "--platform", plat.to_str().unwrap(), "--grid", "9,7", "--z", "1.0,5.0",
        "--orientation", "0,0,0", "--orientation", "0.15,-0.1,0.3", "--out", dir.to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    for (file, reachable) in
        [("xy_o1_z1.svg", true), ("xy_o1_z2.svg", false), ("xy_o2_z1.svg", true), ("xy_o2_z2.svg", false)]
    {
        let svg = std::fs::read_to_string(dir.join(file)).unwrap();
        assert_eq!(svg.contains("reachable: condition number"), reachable, "{file}");
        assert!(svg.contains("out of stroke"), "{file}");
    }
    // The tally: "  class n, class n" with every n > 0.
    let tally = err.lines().find(|l| l.starts_with("  ") && l.contains("out_of_stroke")).expect("the tally");
    for part in tally.trim().split(", ") {
        let n: usize = part.rsplit(' ').next().unwrap().parse().unwrap();
        assert!(n > 0, "{tally}");
    }
    let text = std::fs::read_to_string(dir.join("position.csv")).unwrap();
    assert!(!text.contains("NaN"), "a NaN field in position.csv");
    let beyond: Vec<&str> = text.lines().filter(|l| l.contains(",5.0,")).collect();
    assert_eq!(beyond.len(), 9 * 7 * 2);
    assert!(beyond.iter().all(|l| l.ends_with(",out_of_stroke,")), "{:?}", beyond.first());
}

/// `--max-condition` is what both maps class near-singular by: at 1, the
/// least a condition number can be, no pose is reachable.
#[test]
fn the_max_condition_given_is_the_one_applied() {
    let dir = tmp_dir("max_condition");
    #[rustfmt::skip]
    let out = sgp(&[
        "workspace", "--grid", "5,4", "--z", "1", "--at", "-1.5,0,1.1", "--max-condition", "1",
        "--out", dir.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    for f in ["position.csv", "orientation.csv"] {
        let text = std::fs::read_to_string(dir.join(f)).unwrap();
        assert!(!text.contains(",reachable,"), "{f}: a reachable pose at --max-condition 1");
        assert!(text.contains(",near_singular,"), "{f}: no near-singular pose");
    }
}

/// The z column of a map's position.csv.
fn zs_of(dir: &Path) -> Vec<f64> {
    let text = std::fs::read_to_string(dir.join("position.csv")).unwrap();
    text.lines().skip(1).map(|l| l.split(',').nth(2).unwrap().parse().unwrap()).collect()
}

#[test]
fn without_z_the_map_is_at_the_cases_height_or_mid_stroke() {
    // The built-in platform (no home pose, no stroke): the paper's case 1 height.
    let dir = tmp_dir("default_z_builtin");
    let o = sgp(&["workspace", "--grid", "3,2", "--out", dir.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(zs_of(&dir), vec![1.0; 6]);
    // A stroke [0.7, 1.7] m and no home: the level pose above the base
    // joints' centre whose limbs' mean square length is 1.2^2 m^2.
    let dir = tmp_dir("default_z_stroke");
    let plat = data("tsai2000_limits.toml");
    let o = sgp(&["workspace", "--platform", plat.to_str().unwrap(), "--grid", "1,1", "--out", dir.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let z = zs_of(&dir)[0];
    let model = sgp_core::platform_file::load_platform(plat.to_str().unwrap()).unwrap();
    let mean = |f: &dyn Fn(usize) -> f64| (0..6).map(f).sum::<f64>() / 6.0;
    let (ax, ay) = (mean(&|i| model.base_joint(i).x), mean(&|i| model.base_joint(i).y));
    let (bx, by) = (mean(&|i| model.platform_joint(i).x), mean(&|i| model.platform_joint(i).y));
    let ms = mean(&|i| {
        let (a, b) = (model.base_joint(i), model.platform_joint(i));
        (ax - bx + b.x - a.x).powi(2) + (ay - by + b.y - a.y).powi(2) + (z + b.z - a.z).powi(2)
    });
    assert!((ms - 1.2f64.powi(2)).abs() < 1e-12, "z = {z}: mean square length {ms}");
    assert_ne!(z, 1.0);
    // A home pose (1 m high) wins over mid-stroke, on the same platform with [home].
    let dir = tmp_dir("default_z_home");
    let plat = data("tsai2000_cue.toml");
    let o = sgp(&["workspace", "--platform", plat.to_str().unwrap(), "--grid", "1,1", "--out", dir.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(zs_of(&dir), vec![1.0]);
    // A --trajectory path's start wins over the cases' height.
    let dir = tmp_dir("default_z_path");
    let path = data("p1.csv");
    let o =
        sgp(&["workspace", "--trajectory", path.to_str().unwrap(), "--grid", "1,1", "--out", dir.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let first = std::fs::read_to_string(&path).unwrap();
    let z0: f64 = first.lines().nth(1).unwrap().split(',').nth(3).unwrap().parse().unwrap();
    assert_ne!(z0, 1.0);
    assert_eq!(zs_of(&dir), vec![z0]);
}

/// `sgp solve` of pose `x` at rest on platform `k`: (status, limit).
fn solve_one(k: usize, x: &[&str], name: &str) -> (String, String) {
    let dir = tmp_dir("solve");
    let file = dir.join(format!("{name}.csv"));
    let header = "t,x,y,z,phi_x,phi_y,phi_z,vx,vy,vz,dphi_x,dphi_y,dphi_z,ax,ay,az,ddphi_x,ddphi_y,ddphi_z";
    std::fs::write(&file, format!("{header}\n0.0,{},{}\n", x.join(","), ["0.0"; 12].join(","))).unwrap();
    let plat = data(PLATFORMS[k].0);
    let out = sgp(&["solve", "--platform", plat.to_str().unwrap(), "--trajectory", file.to_str().unwrap()]);
    let text = String::from_utf8(out.stdout).unwrap();
    let row: Vec<&str> = text.lines().nth(1).expect("one row").split(',').collect();
    (row[25].to_string(), row[26].to_string())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]
    #[test]
    fn a_grid_point_solves_as_its_class_says(k in 0usize..2, reachable in any::<bool>(), pick in any::<prop::sample::Index>()) {
        let rows: Vec<&String> = maps()[k].iter().filter(|r| r.contains(",reachable,") == reachable).collect();
        let row = pick.get(&rows);
        let fields: Vec<&str> = row.split(',').collect();
        let class = fields[6];
        let (status, limit) = solve_one(k, &fields[..6], &format!("p{k}"));
        let joint = limit.contains("joint_limit");
        let expected = match class {
            "reachable" => status == "ok" && limit.is_empty(),
            "out_of_stroke" => status == "out_of_stroke",
            "near_singular" => status == "singular_pose",
            "joint_limit" => status == "ok" && joint,
            "collision" => status == "ok" && !joint && limit.contains("limb_collision"),
            "force_limit" => status == "ok" && !joint && !limit.contains("limb_collision") && limit.contains("force_limit"),
            "infeasible" => !["ok", "out_of_stroke", "singular_pose"].contains(&status.as_str()),
            other => panic!("unknown class {other}"),
        };
        prop_assert!(expected, "platform {}: {} is `{}`, sgp solve says {} `{}`", k, row, class, status, limit);
    }
}
