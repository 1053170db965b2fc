//! The Zenoh bridge across a network hop with its link cut again and again
//! (`sgp_tests::link_cuts`), run by `scripts/bridge-netns-report.sh`:
//!
//! `bridge_netns [--cuts N] [--cut-ms MS] [--seed S] [--out DIR]`
//!
//! Prints the figures; with `--out`, writes `summary.txt`, `calls.csv` (one
//! row per call) and `cuts.csv` (one row per cut) there. Exit code: 0 when
//! every goal is met, 5 when one is not (the figures say which), 2 on bad
//! arguments. As root (it makes network namespaces).

use std::io::Write;
use std::path::PathBuf;
use std::time::Duration;

use sgp_tests::link_cuts::{self, Config, Figures, Outcome};

fn main() {
    let mut config = Config::default();
    let mut out: Option<PathBuf> = None;
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        let mut value = || args.next().unwrap_or_else(|| bad(&format!("{a} needs a value")));
        match a.as_str() {
            "--cuts" => config.cuts = value().parse().unwrap_or_else(|_| bad("--cuts: a number")),
            "--cut-ms" => {
                config.cut = Duration::from_millis(value().parse().unwrap_or_else(|_| bad("--cut-ms: a number")))
            }
            "--seed" => config.seed = value().parse().unwrap_or_else(|_| bad("--seed: a number")),
            "--out" => out = Some(value().into()),
            _ => bad(&format!("unknown argument {a} (--cuts N, --cut-ms MS, --seed S, --out DIR)")),
        }
    }
    let run = link_cuts::run(&config);
    let figures = Figures::of(&run);
    let problems = figures.problems(&config, Duration::from_millis(250));
    let mut summary = figures.text(&config);
    for p in &problems {
        summary.push_str(&format!("\nMISSED: {p}"));
    }
    println!("{summary}");
    if let Some(dir) = out {
        std::fs::create_dir_all(&dir).unwrap_or_else(|e| bad(&format!("{}: {e}", dir.display())));
        let write = |name: &str, text: &str| {
            let path = dir.join(name);
            std::fs::File::create(&path)
                .and_then(|mut f| f.write_all(text.as_bytes()))
                .unwrap_or_else(|e| bad(&format!("{}: {e}", path.display())));
        };
        write(
            "summary.txt",
            &format!("{summary}\n\nbridge:\n{}\nproxy:\n{}\nclient:\n{}", run.bridge, run.proxy, run.client),
        );
        let t0 = run.calls.first().map_or(0, |c| c.sent_ns);
        let mut calls = String::from("k,seq,sent_ms,took_ms,outcome\n");
        for c in &run.calls {
            let what = match &c.outcome {
                Outcome::Answered { .. } => "answered",
                Outcome::Timeout => "timeout",
                Outcome::BridgeGone => "bridge_gone",
                Outcome::Failed(_) => "failed",
            };
            let took = (c.done_ns - c.sent_ns) as f64 / 1e6;
            calls.push_str(&format!("{},{},{:.3},{took:.3},{what}\n", c.k, c.seq, (c.sent_ns - t0) as f64 / 1e6));
        }
        write("calls.csv", &calls);
        let mut cuts = String::from("cut,down_ms,up_ms,served_after_return_ms\n");
        for (i, c) in run.cuts.iter().enumerate() {
            let at = |n: u64| n.saturating_sub(t0) as f64 / 1e6;
            let served = c.served_ns.saturating_sub(c.up_ns) as f64 / 1e6;
            cuts.push_str(&format!("{},{:.3},{:.3},{served:.3}\n", i + 1, at(c.down_ns), at(c.up_ns)));
        }
        write("cuts.csv", &cuts);
    }
    std::process::exit(if problems.is_empty() { 0 } else { i32::from(sgp_ipc::exit::WRONG_ANSWERS) });
}

fn bad(what: &str) -> ! {
    eprintln!("bridge_netns: {what}");
    std::process::exit(i32::from(sgp_ipc::exit::BAD_INPUT));
}
