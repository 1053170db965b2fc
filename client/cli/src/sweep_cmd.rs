//! `sgp sweep`: design sweeps. The sweep itself is Python (`sgp.sweep` in
//! client/python: the native module sgp._sgp solves, Dask distributes,
//! pyarrow writes Parquet; `docs/sweep.md`), because its engine is a Python
//! one: this command checks the arguments, finds an interpreter that has the
//! package and Dask, and hands over to `python3 -m sgp.sweep` with the same
//! options, its stdio inherited (the progress line on stderr). Its exit
//! code is the sweep's (0, 2, 4 of the one table, `sgp_ipc::exit`); an
//! interpreter that cannot be run or lacks a package is 4, with the command
//! that installs it.

use std::path::PathBuf;
use std::process::Command;

use clap::Args;

use crate::exit::{Failure, BAD_INPUT, OK, RUNTIME};

/// The interpreter when neither `--python` nor `SGP_PYTHON` names one.
pub const DEFAULT_PYTHON: &str = "python3";

/// Arguments of `sgp sweep`.
#[derive(Debug, Clone, Args)]
pub struct SweepArgs {
    /// The sweep: base platform, design space, motions, limits, workspace
    /// grid (docs/sweep.md lists every key).
    #[arg(long, value_name = "SWEEP.toml")]
    pub config: PathBuf,
    /// Output directory (created if missing): designs.csv, designs.parquet,
    /// pareto.html, sweep.json.
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Run on this Dask scheduler (default: a LocalCluster on this machine).
    #[arg(long, value_name = "tcp://HOST:PORT", conflicts_with = "serial")]
    pub scheduler: Option<String>,
    /// Run in one process, without Dask (the reference the distributed runs
    /// equal bit for bit).
    #[arg(long)]
    pub serial: bool,
    /// Worker processes of the LocalCluster (default: the file's run.workers, 2).
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u16).range(1..=1024))]
    pub workers: Option<u16>,
    /// No progress line.
    #[arg(long)]
    pub quiet: bool,
    /// The Python interpreter that has the sgp package, Dask and pyarrow
    /// (default: $SGP_PYTHON, else python3).
    #[arg(long, value_name = "PYTHON")]
    pub python: Option<PathBuf>,
}

/// A checked `sgp sweep`.
#[derive(Debug, Clone)]
pub struct SweepConfig {
    /// The interpreter.
    pub python: PathBuf,
    /// The arguments of `python -m sgp.sweep`.
    pub args: Vec<String>,
    /// Whether the run needs Dask (not with `--serial`).
    pub dask: bool,
}

impl SweepConfig {
    /// Checks what can be checked here (the file is readable, the
    /// scheduler's address has its form); the file's contents are checked
    /// by `sgp.sweep`, which names line and key.
    pub fn from_args(a: &SweepArgs) -> Result<Self, Failure> {
        std::fs::metadata(&a.config)
            .map_err(|e| Failure::input(format!("{}: cannot read: {e}", a.config.display())))?;
        if let Some(s) = &a.scheduler {
            let ok = s
                .strip_prefix("tcp://")
                .and_then(|hp| hp.rsplit_once(':'))
                .is_some_and(|(h, p)| !h.is_empty() && p.parse::<u16>().is_ok_and(|p| p > 0));
            if !ok {
                return Err(Failure::input(format!("--scheduler `{s}`: expected tcp://HOST:PORT")));
            }
        }
        let python = a
            .python
            .clone()
            .or_else(|| std::env::var_os("SGP_PYTHON").filter(|v| !v.is_empty()).map(PathBuf::from))
            .unwrap_or_else(|| PathBuf::from(DEFAULT_PYTHON));
        let mut args = vec!["-m".to_string(), "sgp.sweep".to_string()];
        args.extend(["--config".into(), a.config.display().to_string(), "--out".into(), a.out.display().to_string()]);
        if let Some(s) = &a.scheduler {
            args.extend(["--scheduler".into(), s.clone()]);
        }
        if a.serial {
            args.push("--serial".into());
        }
        if let Some(n) = a.workers {
            args.extend(["--workers".into(), n.to_string()]);
        }
        if a.quiet {
            args.push("--quiet".into());
        }
        Ok(Self { python, args, dask: !a.serial })
    }
}

/// The modules the sweep imports, and what to install when one is missing.
fn preflight(c: &SweepConfig) -> Result<(), Failure> {
    let modules = if c.dask { "sgp.sweep, sgp._sgp, distributed, pyarrow" } else { "sgp.sweep, sgp._sgp, pyarrow" };
    let py = c.python.display();
    let out = Command::new(&c.python).args(["-c", &format!("import {modules}")]).output().map_err(|e| {
        Failure::runtime(format!(
            "cannot run the Python interpreter `{py}`: {e} (give one with --python or SGP_PYTHON)"
        ))
    })?;
    if out.status.success() {
        return Ok(());
    }
    let stderr = String::from_utf8_lossy(&out.stderr);
    let missing = stderr
        .lines()
        .rev()
        .find_map(|l| l.split_once("No module named ").map(|(_, m)| m.trim_matches(['\'', '"']).to_string()));
    // Dask and pyarrow alone, or the package with its dependencies (numpy, iceoryx2).
    let dask_only = missing
        .as_deref()
        .is_some_and(|m| ["dask", "distributed", "pyarrow"].contains(&m.split('.').next().unwrap_or(m)));
    let install = if dask_only {
        format!("{py} -m pip install 'dask[distributed]==2026.11.0' pyarrow==26.0.1")
    } else {
        format!("{py} -m pip install './client/python[sweep]' (from the repository root; it builds sgp._sgp)")
    };
    let what = missing.map_or_else(
        || format!("cannot import {modules}: {}", stderr.lines().last().unwrap_or("")),
        |m| format!("has no module `{m}`"),
    );
    Err(Failure::runtime(format!(
        "`{py}` {what}: install it with `{install}`, or name another interpreter with --python"
    )))
}

/// Runs `python -m sgp.sweep`; its exit code, one of the table's.
pub fn run(c: &SweepConfig) -> Result<u8, Failure> {
    preflight(c)?;
    let status = Command::new(&c.python)
        .args(&c.args)
        .status()
        .map_err(|e| Failure::runtime(format!("cannot run `{}`: {e}", c.python.display())))?;
    match status.code() {
        Some(code) if (0..=255).contains(&code) && [OK, BAD_INPUT, RUNTIME].contains(&(code as u8)) => {
            // The sweep printed its own message.
            if code == 0 {
                Ok(OK)
            } else {
                Err(Failure::quiet(code as u8))
            }
        }
        Some(code) => Err(Failure::runtime(format!("`{} -m sgp.sweep` exited with {code}", c.python.display()))),
        None => Err(Failure::runtime(format!("`{} -m sgp.sweep` was killed by a signal", c.python.display()))),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn args(config: &std::path::Path) -> SweepArgs {
        SweepArgs {
            config: config.to_path_buf(),
            out: PathBuf::from("out"),
            scheduler: None,
            serial: false,
            workers: None,
            quiet: false,
            python: Some(PathBuf::from("/opt/py/bin/python")),
        }
    }

    #[test]
    fn the_options_are_handed_over() {
        let file = std::env::temp_dir().join(format!("sgp-sweep-args-{}.toml", std::process::id()));
        std::fs::write(&file, "").unwrap();
        let mut a = args(&file);
        a.scheduler = Some("tcp://10.0.0.5:8786".into());
        a.workers = Some(3);
        a.quiet = true;
        let c = SweepConfig::from_args(&a).unwrap();
        assert_eq!(c.python, PathBuf::from("/opt/py/bin/python"));
        let f = file.display().to_string();
        let want = ["-m", "sgp.sweep", "--config", &f, "--out", "out", "--scheduler", "tcp://10.0.0.5:8786"];
        assert_eq!(c.args[..8], want);
        assert_eq!(c.args[8..], ["--workers", "3", "--quiet"]);
        assert!(c.dask);
        let mut s = args(&file);
        s.serial = true;
        let c = SweepConfig::from_args(&s).unwrap();
        assert!(!c.dask && c.args.contains(&"--serial".to_string()));
        std::fs::remove_file(&file).unwrap();
    }

    #[test]
    fn bad_arguments_are_bad_input() {
        let missing = args(std::path::Path::new("/nonexistent/sweep.toml"));
        let e = SweepConfig::from_args(&missing).unwrap_err();
        assert_eq!(e.code, BAD_INPUT);
        assert!(e.message.contains("/nonexistent/sweep.toml: cannot read"), "{}", e.message);
        let file = std::env::temp_dir().join(format!("sgp-sweep-bad-{}.toml", std::process::id()));
        std::fs::write(&file, "").unwrap();
        for s in ["localhost:8786", "tcp://:8786", "tcp://host", "tcp://host:0", "tcp://host:99999", "udp://h:1"] {
            let mut a = args(&file);
            a.scheduler = Some(s.into());
            let e = SweepConfig::from_args(&a).unwrap_err();
            assert_eq!(e.code, BAD_INPUT, "{s}");
            assert!(e.message.contains("expected tcp://HOST:PORT"), "{s}: {}", e.message);
        }
        std::fs::remove_file(&file).unwrap();
    }
}
