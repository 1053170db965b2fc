//! What the command line's end-to-end tests share: the reference data, the
//! `sgp` binary run to its end (or under a watchdog), scratch files of this
//! test process, and CSV text as a header and rows of fields.

// Each test binary compiles this module and uses a part of it.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::Duration;

/// A file of the reference data directory (`tests/data`).
pub fn data(file: &str) -> PathBuf {
    sgp_tests::data(file)
}

/// How long one `sgp` run under [`sgp_within`] may take.
pub const WATCHDOG: Duration = Duration::from_secs(60);

/// Runs `sgp ARGS` to its end.
pub fn sgp(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_sgp")).args(args).output().expect("run sgp")
}

/// Runs `sgp ARGS` in a process group of its own; kills the group after [`WATCHDOG`].
pub fn sgp_within(args: &[&str]) -> Output {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_sgp"));
    cmd.args(args);
    sgp_tests::output_within(cmd, &format!("sgp {args:?}"), WATCHDOG)
}

/// Panics with a clear message when `sgpd` is not beside `sgp`.
pub fn require_sgpd() {
    sgp_tests::require_sgpd(Path::new(env!("CARGO_BIN_EXE_sgp")));
}

/// A run's stdout as text.
pub fn stdout(out: &Output) -> String {
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// A run's stderr as text.
pub fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// This test process's scratch directory (created).
fn scratch() -> PathBuf {
    let dir = std::env::temp_dir().join(format!("sgp-cli-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// A scratch file `name` of this test process (its directory created).
pub fn tmp(name: &str) -> PathBuf {
    scratch().join(name)
}

/// A scratch directory `name` of this test process (created).
pub fn tmp_dir(name: &str) -> PathBuf {
    let dir = scratch().join(name);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Writes `text` to the scratch file `name`; returns its path.
pub fn write_tmp(name: &str, text: &str) -> PathBuf {
    let path = tmp(name);
    std::fs::write(&path, text).unwrap();
    path
}

/// A CSV text as its header and its rows of fields (no quoting: sgp's CSV has none).
pub fn parse_csv(text: &str) -> (Vec<String>, Vec<Vec<String>>) {
    let mut lines = text.lines();
    let header = lines.next().unwrap().split(',').map(str::to_string).collect();
    (header, lines.map(|l| l.split(',').map(str::to_string).collect()).collect())
}

/// [`parse_csv`] of a run's output bytes (UTF-8, or the test fails).
pub fn parse_bytes(csv: &[u8]) -> (Vec<String>, Vec<Vec<String>>) {
    parse_csv(std::str::from_utf8(csv).expect("CSV output is UTF-8"))
}

/// [`parse_csv`] of a file.
pub fn parse_file(path: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    parse_csv(&std::fs::read_to_string(path).unwrap())
}
