//! The SVG plots read as a person would: `sgp solve --plot` and `sgp bench
//! --plot` parsed back. No faint (yellow-ish) series colour, curves drawn at
//! sub-pixel precision (not rounded to whole displayed pixels), the README's
//! lambda in the constraint-force panel, and a bench title that says what
//! was measured without the (generated) service names.

use std::path::PathBuf;
use std::process::Output;

mod common;
use common::{require_sgpd, sgp_within, stderr, stdout};

fn dir(name: &str) -> PathBuf {
    sgp_tests::scratch_dir("plots", name)
}

/// Runs `sgp ARGS` under the watchdog; it must succeed.
fn sgp(args: &[&str]) -> Output {
    let out = sgp_within(args);
    assert!(out.status.success(), "sgp {args:?}: {:?}\n{}\n{}", out.status, stdout(&out), stderr(&out));
    out
}

/// The elements `<tag .../>` of an SVG, each as its attributes.
fn elements(svg: &str, tag: &str) -> Vec<Vec<(String, String)>> {
    let open = format!("<{tag} ");
    let mut out = Vec::new();
    let mut rest = svg;
    while let Some(at) = rest.find(&open) {
        let body = &rest[at + open.len()..];
        let end = body.find('>').expect("unterminated tag");
        out.push(attributes(&body[..end]));
        rest = &body[end..];
    }
    out
}

/// `key="value"` pairs (plotters writes no other form).
fn attributes(mut s: &str) -> Vec<(String, String)> {
    let mut out = Vec::new();
    while let Some(eq) = s.find("=\"") {
        let key = s[..eq].trim().to_string();
        let value_and_rest = &s[eq + 2..];
        let close = value_and_rest.find('"').expect("unterminated attribute");
        out.push((key, value_and_rest[..close].to_string()));
        s = &value_and_rest[close + 1..];
    }
    out
}

fn attr<'a>(e: &'a [(String, String)], key: &str) -> Option<&'a str> {
    e.iter().find(|(k, _)| k == key).map(|(_, v)| v.as_str())
}

/// Displayed pixels per SVG unit: `width` over the `viewBox` width.
fn scale(svg: &str) -> f64 {
    let root = &elements(svg, "svg")[0];
    let width: f64 = attr(root, "width").unwrap().parse().unwrap();
    let view: Vec<f64> = attr(root, "viewBox").unwrap().split(' ').map(|v| v.parse().unwrap()).collect();
    width / view[2]
}

fn rgb(hex: &str) -> Option<(f64, f64, f64)> {
    let hex = hex.strip_prefix('#')?;
    let c = |i: usize| u8::from_str_radix(&hex[i..i + 2], 16).ok().map(|v| f64::from(v) / 255.0);
    Some((c(0)?, c(2)?, c(4)?))
}

/// WCAG contrast ratio of a colour against white.
fn contrast_on_white((r, g, b): (f64, f64, f64)) -> f64 {
    let lin = |c: f64| if c <= 0.04045 { c / 12.92 } else { ((c + 0.055) / 1.055).powf(2.4) };
    let l = 0.2126 * lin(r) + 0.7152 * lin(g) + 0.0722 * lin(b);
    1.05 / (l + 0.05)
}

/// Hue in degrees and saturation (HSV) of a colour.
fn hue_saturation((r, g, b): (f64, f64, f64)) -> (f64, f64) {
    let (max, min) = (r.max(g).max(b), r.min(g).min(b));
    let d = max - min;
    if d == 0.0 {
        return (0.0, 0.0);
    }
    let h = if max == r {
        60.0 * ((g - b) / d).rem_euclid(6.0)
    } else if max == g {
        60.0 * ((b - r) / d + 2.0)
    } else {
        60.0 * ((r - g) / d + 4.0)
    };
    (h, d / max)
}

/// Every polyline's stroke is readable on white and not yellow.
fn assert_no_faint_series(svg: &str, what: &str) {
    let lines = elements(svg, "polyline");
    assert!(!lines.is_empty(), "{what}: no polyline");
    for e in &lines {
        let stroke = attr(e, "stroke").unwrap();
        let c = rgb(stroke).unwrap_or_else(|| panic!("{what}: stroke {stroke}"));
        let (h, s) = hue_saturation(c);
        assert!(!(45.0..=75.0).contains(&h) || s < 0.3, "{what}: yellow-ish series {stroke}");
        assert!(contrast_on_white(c) >= 2.0, "{what}: {stroke} is too faint on white ({:.2}:1)", contrast_on_white(c));
    }
}

/// The polylines' points in displayed pixels.
fn curves(svg: &str) -> Vec<Vec<(f64, f64)>> {
    let k = scale(svg);
    elements(svg, "polyline")
        .iter()
        .map(|e| {
            attr(e, "points")
                .unwrap()
                .split_whitespace()
                .map(|p| {
                    let (x, y) = p.split_once(',').unwrap();
                    (x.parse::<f64>().unwrap() * k, y.parse::<f64>().unwrap() * k)
                })
                .collect()
        })
        .collect()
}

/// Every curve of `min_points` or more has most of its displayed y
/// coordinates between whole pixels (at whole pixels, smooth curves turn
/// into stair steps).
fn assert_sub_pixel(svg: &str, what: &str, min_points: usize) {
    let long: Vec<Vec<(f64, f64)>> = curves(svg).into_iter().filter(|c| c.len() >= min_points).collect();
    assert!(!long.is_empty(), "{what}: no curve of {min_points} points or more");
    for c in &long {
        let fractional = c.iter().filter(|(_, y)| y.fract().abs() > 1e-9).count();
        assert!(
            fractional * 2 > c.len(),
            "{what}: {fractional} of {} y coordinates between whole pixels: {:?}",
            c.len(),
            &c[..5]
        );
    }
}

fn texts(svg: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut rest = svg;
    while let Some(at) = rest.find("<text ") {
        let body = &rest[at..];
        let start = body.find('>').unwrap() + 1;
        let end = body.find("</text>").unwrap();
        out.push(body[start..end].trim().to_string());
        rest = &body[end..];
    }
    out
}

#[test]
fn solve_plot_is_smooth_readable_and_says_lambda() {
    let d = dir("solve");
    let svg = d.join("case2.svg");
    sgp(&["solve", "--case", "2", "--out", d.join("c2.csv").to_str().unwrap(), "--plot", svg.to_str().unwrap()]);
    let text = std::fs::read_to_string(&svg).unwrap();
    assert_no_faint_series(&text, "solve");
    assert_sub_pixel(&text, "solve", 100);
    let texts = texts(&text);
    assert!(texts.iter().any(|t| t.contains("lambda_i") && t.contains("on the platform")), "{texts:?}");
    for i in 1..=6 {
        assert!(texts.iter().any(|t| *t == format!("|lambda{i}|")), "legend lacks |lambda{i}|: {texts:?}");
    }
    assert!(!texts.iter().any(|t| t.contains("F_i|") && !t.contains("lambda")), "{texts:?}");
    // Displayed at its nominal size.
    assert_eq!(scale(&text) * 11000.0, 1100.0);
}

/// For a test of `sgp bench --spawn-daemon`'s plot: where it goes and the
/// service its daemon gets, both named for the test.
fn bench_run(name: &str) -> (PathBuf, String) {
    require_sgpd();
    (dir(name).join("bench.svg"), format!("sgp-test/plots/{}/{name}", std::process::id()))
}

#[test]
fn bench_plot_title_names_the_measurement_not_the_services() {
    let (svg, service) = bench_run("bench");
    #[rustfmt::skip]
    let out = sgp(&[
        "bench", "--spawn-daemon", "--service", &service, "--raw", "--blocks", "2",
        "--requests", "400", "--warmup", "50", "--wait", "spin", "--plot", svg.to_str().unwrap(),
    ]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    // The generated name of the raw server, as the text report shows it.
    let raw = stdout.split('`').find(|s| s.starts_with("sgp/bench-raw")).expect("the raw service in the report");
    let text = std::fs::read_to_string(&svg).unwrap();
    assert!(!text.contains(&service) && !text.contains(raw), "service names in the plot");
    let texts = texts(&text);
    let title = &texts[0];
    for want in ["sgpd (spawned) vs raw iceoryx2", "1 client,", "closed loop", "wait spin", "400 requests"] {
        assert!(title.contains(want), "title lacks `{want}`: {title}");
    }
    assert_no_faint_series(&text, "bench");
    assert_sub_pixel(&text, "bench", 10);
}

#[test]
fn bench_legends_lie_outside_the_plot_areas() {
    let (svg, service) = bench_run("legend");
    #[rustfmt::skip]
    sgp(&[
        "bench", "--spawn-daemon", "--service", &service, "--requests", "300", "--warmup", "50",
        "--plot", svg.to_str().unwrap(),
    ]);
    let text = std::fs::read_to_string(&svg).unwrap();
    let k = scale(&text);
    // The plot areas end where their x axes end; every legend text starts right of them.
    let right_edge = curves(&text).iter().flatten().map(|p| p.0).fold(0.0, f64::max);
    let legend: Vec<f64> = elements(&text, "text")
        .iter()
        .filter(|e| attr(e, "text-anchor") == Some("start"))
        .map(|e| attr(e, "x").unwrap().parse::<f64>().unwrap() * k)
        .collect();
    assert!(legend.len() >= 4, "{legend:?}");
    assert!(legend.iter().all(|x| *x > right_edge), "legend at {legend:?}, data up to x = {right_edge}");
}

/// `sgp workspace`'s map read as a person would: the legend lists the
/// classes that occur on the map and no other, the slice's title reads its
/// z rounded for display (the CSV keeps it exact), and no tick reads `-0.0`.
#[test]
fn workspace_maps_list_the_classes_that_occur_and_read_short_numbers() {
    let d = dir("workspace");
    // A z one ulp off 1.2 (what 1.1 + 0.1 gives), x and y across 0, on a
    // platform with a stroke (two classes occur).
    let z = 1.1 + 0.1;
    assert_ne!(z, 1.2);
    let zs = format!("{z:?}");
    let plat = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/data/tsai2000_limits.toml");
    let (x, y) = ("--x=-2.5,0.5", "--y=-1.5,1.5");
    let out = d.to_str().unwrap();
    let at = "--at=-1.5,0,1.2";
    sgp(&["workspace", "--platform", plat.to_str().unwrap(), "--z", &zs, x, y, at, "--grid", "15,15", "--out", out]);
    let csv = std::fs::read_to_string(d.join("position.csv")).unwrap();
    assert!(csv.lines().skip(1).all(|l| l.split(',').nth(2) == Some(zs.as_str())), "the CSV keeps z exact");
    let classes: std::collections::BTreeSet<String> =
        csv.lines().skip(1).map(|l| l.split(',').nth(6).unwrap().replace('_', " ")).collect();
    let svg = std::fs::read_to_string(d.join("xy_o1_z1.svg")).unwrap();
    let rp = texts(&std::fs::read_to_string(d.join("rp.svg")).unwrap());
    let texts = texts(&svg);
    assert!(
        texts.iter().any(|t| t.starts_with("tsai2000-limits: z = 1.2 m, roll, pitch, yaw = 0, 0, 0 rad")),
        "{texts:?}"
    );
    // The orientation map's roll and pitch ticks step by 0.2 rad from -0.6:
    // their sum at 0 is -1e-16, which plotters prints as -0.0.
    for t in texts.iter().chain(&rp) {
        assert!(!(t.starts_with("-0") && t.parse::<f64>() == Ok(0.0)), "a tick reads {t}: {texts:?} {rp:?}");
    }
    assert!(rp.iter().filter(|t| *t == "0.0").count() == 2, "no tick at 0: the test shows nothing: {rp:?}");
    let all = ["out of stroke", "near singular", "joint limit", "collision", "force limit", "infeasible"];
    for name in all {
        assert_eq!(
            texts.iter().any(|t| t == name),
            classes.contains(name),
            "{name}: classes {classes:?}, legend {texts:?}"
        );
    }
    assert!(all.iter().any(|n| !classes.contains(*n)), "every class occurs: the test shows nothing");
    assert!(classes.len() >= 2, "{classes:?}");
    assert_eq!(texts.iter().any(|t| t == "reachable: condition number"), classes.contains("reachable"));
}
