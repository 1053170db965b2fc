//! The daemon SIGKILLed under load, N times (`sgp_tests::daemon_kills`):
//! three client threads at 1 kHz against a real `sgpd`, each reporting the
//! daemon gone after its answer timeout and answered again once a
//! restarted daemon is ready. Prints both figures' histograms and writes
//! them (and every measurement as CSV) to the output directory.
//!
//! ```text
//! cargo run --release -p sgp-tests --example daemon_kills -- \
//!     [--kills 20] [--timeout-ms 100] [--rate 1000] [--waits spin,hybrid,event] \
//!     [--settle 200] [--daemon-wait hybrid] [--out target/daemon-kill-report]
//! ```
//!
//! `sgpd` is taken from the same target directory (build the workspace's
//! binaries first; `scripts/daemon-kill-report.sh` does). Exit 0 when every
//! answer was right and nothing else failed (the goals are printed, met or
//! not), 5 when an answer was wrong or lost, 1 when the run could not be made.

use std::path::PathBuf;
use std::time::Duration;

use sgp_ipc::wait::WaitMode;
use sgp_tests::daemon_kills::{run, Config};
use sgp_tests::Scope;

fn usage(why: &str) -> ! {
    eprintln!(
        "daemon_kills: {why}\nusage: daemon_kills [--kills N] [--timeout-ms T] [--rate HZ] [--waits spin,hybrid,event] \
         [--settle ANSWERS] [--daemon-wait MODE] [--out DIR]"
    );
    std::process::exit(2);
}

fn main() {
    let mut config = Config::default();
    let mut out: Option<PathBuf> = None;
    let mut args = std::env::args().skip(1);
    while let Some(flag) = args.next() {
        let mut value = || args.next().unwrap_or_else(|| usage(&format!("{flag} needs a value")));
        let number = |v: String| v.parse::<f64>().unwrap_or_else(|_| usage(&format!("{flag}: not a number: {v}")));
        match flag.as_str() {
            "--kills" => config.kills = number(value()) as usize,
            "--timeout-ms" => config.timeout = Duration::from_secs_f64(number(value()) / 1e3),
            "--rate" => config.rate_hz = number(value()),
            "--settle" => config.settle = number(value()) as u64,
            "--waits" => {
                config.waits = value()
                    .split(',')
                    .map(|w| w.parse::<WaitMode>().unwrap_or_else(|e| usage(&format!("--waits: {e}"))))
                    .collect()
            }
            "--daemon-wait" => config.daemon_args = vec!["--wait".into(), value()],
            "--out" => out = Some(PathBuf::from(value())),
            "-h" | "--help" => usage("the daemon SIGKILLed under load, measured"),
            other => usage(&format!("unknown argument `{other}`")),
        }
    }
    if config.kills == 0 || config.waits.is_empty() || config.rate_hz.is_nan() || config.rate_hz <= 0.0 {
        usage("--kills, --waits and --rate must be positive");
    }
    let scope = Scope::in_process("daemon-kills");
    let report = match run(&scope, &config, |line| eprintln!("{line}")) {
        Ok(r) => r,
        Err(e) => {
            eprintln!("daemon_kills: {e}");
            std::process::exit(1);
        }
    };
    let summary = report.summary();
    println!("{summary}");
    if let Some(dir) = out {
        let write = |name: &str, text: &str| {
            let path = dir.join(name);
            std::fs::write(&path, text).unwrap_or_else(|e| {
                eprintln!("daemon_kills: cannot write {}: {e}", path.display());
                std::process::exit(1);
            });
        };
        std::fs::create_dir_all(&dir).unwrap_or_else(|e| usage(&format!("cannot create {}: {e}", dir.display())));
        write("summary.txt", &summary);
        write("kills.csv", &report.csv());
        write("daemon-stderr.txt", &report.daemon_summary);
        eprintln!("wrote {}/summary.txt, kills.csv, daemon-stderr.txt", dir.display());
    }
    let t = report.totals();
    if t.wrong > 0 || t.timeouts > 0 || t.error_count > 0 {
        std::process::exit(i32::from(sgp_ipc::exit::WRONG_ANSWERS));
    }
}
