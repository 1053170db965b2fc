//! `sgp report`'s page in a real browser: headless Chromium (Debian package
//! `chromium`; `scripts/test.sh` installs it when missing) loads the page
//! over the DevTools protocol (`tests/browser/check_page.py`, standard
//! library only), takes a screenshot at 1366 x 900, and the test checks that
//! every SVG rendered with a non-zero size and draws something, that no
//! console error, exception or failed load was logged, and that the page
//! fits a laptop screen's width, and that the contents link to every
//! section and scroll there. A copy of the page broken on purpose (an
//! empty SVG, a console error) must be caught by the same checks.
//!
//! Without Chromium this test fails (it does not skip): set `SGP_CHROMIUM`
//! to its path, or install it (`apt-get install -y -qq chromium`).

use std::path::{Path, PathBuf};
use std::process::Command;

fn data(file: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../tests/data").join(file)
}

fn chromium() -> String {
    if let Ok(p) = std::env::var("SGP_CHROMIUM") {
        return p;
    }
    for name in ["chromium", "chromium-browser"] {
        if Command::new("sh").args(["-c", &format!("command -v {name}")]).output().is_ok_and(|o| o.status.success()) {
            return name.to_string();
        }
    }
    panic!(
        "Chromium not found: the report's browser test needs it. Install Debian's `chromium` \
         (apt-get install -y -qq chromium; scripts/test.sh does this) or set SGP_CHROMIUM to its path"
    );
}

/// Loads `page` in Chromium; returns the checker's JSON report.
fn check(page: &Path, shot: &Path) -> serde_json::Value {
    let script = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/browser/check_page.py");
    let out = Command::new("python3")
        .arg(&script)
        .args([&chromium(), page.to_str().unwrap(), shot.to_str().unwrap(), "1366", "900"])
        .output()
        .expect("run python3");
    assert!(out.status.success(), "check_page.py: {}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout).expect("the checker's JSON")
}

/// What is wrong with a page, by the checker's report (empty: nothing).
fn problems(report: &serde_json::Value, svgs_expected: usize) -> Vec<String> {
    let mut out = Vec::new();
    let svgs = report["svgs"].as_array().expect("svgs");
    if svgs.len() != svgs_expected {
        out.push(format!("{} SVGs, expected {svgs_expected}", svgs.len()));
    }
    for (k, s) in svgs.iter().enumerate() {
        let (w, h, n) = (s["width"].as_f64().unwrap(), s["height"].as_f64().unwrap(), s["shapes"].as_u64().unwrap());
        if !(w > 0.0 && h > 0.0 && n > 0) {
            out.push(format!("SVG {k} rendered {w} x {h} with {n} shapes"));
        }
    }
    for e in report["errors"].as_array().expect("errors") {
        out.push(format!("logged: {e}"));
    }
    let width = report["page_width"].as_f64().unwrap();
    if width > 1366.0 {
        out.push(format!("the page is {width} px wide, more than the 1366 px window"));
    }
    out
}

/// The width and height of a PNG, from its IHDR chunk.
fn png_size(path: &Path) -> (u32, u32) {
    let b = std::fs::read(path).unwrap();
    assert_eq!(&b[..8], b"\x89PNG\r\n\x1a\n", "{} is not a PNG", path.display());
    let be = |k: usize| u32::from_be_bytes([b[k], b[k + 1], b[k + 2], b[k + 3]]);
    (be(16), be(20))
}

#[test]
fn the_report_page_renders_in_a_real_browser() {
    let dir = std::env::temp_dir().join(format!("sgp-report-browser-{}", std::process::id()));
    let plat = data("tsai2000_limits.toml");
    let out = Command::new(env!("CARGO_BIN_EXE_sgp"))
        .args([
            "report",
            "--platform",
            plat.to_str().unwrap(),
            "--case",
            "1",
            "--case",
            "6",
            "--out",
            dir.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let page = dir.join("report.html");
    let shot = dir.join("report.png");
    let report = check(&page, &shot);
    let found = problems(&report, 2);
    assert!(found.is_empty(), "the report page: {found:?}");
    assert_eq!(png_size(&shot), (1366, 900), "the screenshot");
    // A long page has contents: a link to the verdicts and to each run,
    // in page order, each to a heading that exists, and following one
    // scrolls the page to its heading (the last ones as far as the page goes).
    let links = report["links"].as_array().expect("links");
    let texts: Vec<&str> = links.iter().map(|l| l["text"].as_str().unwrap()).collect();
    assert_eq!(texts, ["Verdicts", "case 1, linear motion", "case 6, an ellipse"], "{links:?}");
    let height = report["page_height"].as_f64().unwrap();
    assert!(height > 2.0 * 900.0, "a page of {height} px needs no contents: the test shows nothing");
    let mut last = 0.0;
    for l in links {
        assert!(l["target"].as_bool().unwrap(), "{l}: no such anchor");
        let top = l["top"].as_f64().unwrap();
        assert!(top > last, "{l}: out of page order");
        last = top;
        let scrolled = l["scrolled"].as_f64().unwrap();
        let bottom = (height - 900.0).max(0.0);
        assert!((scrolled - top.min(bottom)).abs() <= 1.0, "{l}: following it scrolls to {scrolled}");
    }
    assert!(std::fs::metadata(&shot).unwrap().len() > 20_000, "a blank screenshot");

    // The same checks catch a broken page: an SVG with nothing drawn and a
    // console error.
    let html = std::fs::read_to_string(&page).unwrap();
    let start = html.find("<figure>\n<svg").expect("a figure") + "<figure>\n".len();
    let end = start + html[start..].find("</svg>").unwrap() + "</svg>".len();
    let broken = format!(
        "{}<svg width=\"0\" height=\"0\"></svg>{}",
        &html[..start],
        html[end..].replacen("</body>", "<script>console.error('broken on purpose')</script></body>", 1)
    );
    let bad = dir.join("broken.html");
    std::fs::write(&bad, broken).unwrap();
    let found = problems(&check(&bad, &dir.join("broken.png")), 2);
    assert!(found.iter().any(|p| p.starts_with("SVG 0 rendered 0 x 0")), "{found:?}");
    assert!(found.iter().any(|p| p.contains("broken on purpose")), "{found:?}");
}
