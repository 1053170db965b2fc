//! The harness of the cross-process tests: the real `sgpd` and `sgp`
//! binaries (from the same cargo target directory as the test), a unique
//! service name per test (tests run in parallel), and a watchdog so that no
//! test can hang CI.

use std::collections::HashMap;
use std::path::PathBuf;
use std::process::{Child, Command, Output, Stdio};
use std::sync::atomic::{AtomicU32, Ordering};
use std::time::{Duration, Instant};

pub use sgp_client::spawn::{server_present, stop_with_parent};

/// The reference data directory (`tests/data`).
pub fn data(file: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("data").join(file)
}

/// A binary of the workspace (`sgpd`, `sgp`) from the test's target directory.
pub fn bin(name: &str) -> PathBuf {
    let exe = std::env::current_exe().expect("test executable path");
    for dir in exe.ancestors().skip(1).take(3) {
        let p = dir.join(name);
        if p.is_file() {
            return p;
        }
    }
    panic!(
        "no `{name}` binary next to {} (run `cargo build --workspace --bins` first; scripts/test.sh does)",
        exe.display()
    );
}

/// A service name no other test (or run) uses.
pub fn unique_service(test: &str) -> String {
    static N: AtomicU32 = AtomicU32::new(0);
    format!("sgp-test/{test}/{}-{}", std::process::id(), N.fetch_add(1, Ordering::Relaxed))
}

/// Aborts the whole test process when the test holding the returned guard
/// runs longer than `secs` (with a message): a test that hangs must fail,
/// not block CI. Children started with [`stop_with_parent`] go with it.
/// Dropping the guard (at the end of the test) disarms it.
#[must_use = "the watchdog is disarmed when this guard is dropped"]
pub fn watchdog(test: &'static str, secs: u64) -> Watchdog {
    let done = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let flag = done.clone();
    std::thread::spawn(move || {
        let deadline = Instant::now() + Duration::from_secs(secs);
        while Instant::now() < deadline {
            if flag.load(Ordering::SeqCst) {
                return;
            }
            std::thread::sleep(Duration::from_millis(50));
        }
        eprintln!("WATCHDOG: {test} did not finish within {secs} s; aborting");
        std::process::exit(101);
    });
    Watchdog { done }
}

/// Disarms its watchdog when dropped.
#[derive(Debug)]
pub struct Watchdog {
    done: std::sync::Arc<std::sync::atomic::AtomicBool>,
}

impl Drop for Watchdog {
    fn drop(&mut self) {
        self.done.store(true, Ordering::SeqCst);
    }
}

/// Serializes the heavy cross-process tests of one test binary: on a 2-core
/// machine, eight spinning clients of one test would starve the timing of
/// another. Hold the guard for the whole test.
pub fn exclusive() -> std::sync::MutexGuard<'static, ()> {
    static LOCK: std::sync::Mutex<()> = std::sync::Mutex::new(());
    LOCK.lock().unwrap_or_else(|poisoned| poisoned.into_inner())
}

/// A child process, killed (SIGKILL) when dropped unless it already ended.
#[derive(Debug)]
pub struct Proc {
    /// The child.
    pub child: Child,
    /// Its stderr, drained continuously by a thread (so that a chatty child
    /// never blocks on a full pipe), when captured.
    stderr: Option<std::thread::JoinHandle<Vec<u8>>>,
}

impl Proc {
    /// Starts `path args...`; stdout piped, stderr inherited.
    pub fn start(path: &PathBuf, args: &[&str]) -> Self {
        Self::spawn(path, args, false)
    }

    /// Starts `path args...`; stdout piped, stderr piped when `capture_stderr`
    /// (only for processes that write little to it: the pipe is read at the end).
    pub fn spawn(path: &PathBuf, args: &[&str], capture_stderr: bool) -> Self {
        let mut cmd = Command::new(path);
        cmd.args(args).stdin(Stdio::null()).stdout(Stdio::piped());
        if capture_stderr {
            cmd.stderr(Stdio::piped());
        }
        stop_with_parent(&mut cmd);
        let mut child = cmd.spawn().unwrap_or_else(|e| panic!("cannot start {}: {e}", path.display()));
        let stderr = child.stderr.take().map(|mut pipe| {
            std::thread::spawn(move || {
                let mut buf = Vec::new();
                let _ = std::io::Read::read_to_end(&mut pipe, &mut buf);
                buf
            })
        });
        Self { child, stderr }
    }

    /// Sends `signal`.
    pub fn signal(&self, signal: i32) {
        // SAFETY: signalling our own child.
        unsafe {
            libc::kill(self.child.id() as libc::pid_t, signal);
        }
    }

    /// Waits for it to end (up to `within`) and returns its output.
    pub fn finish(mut self, within: Duration) -> Output {
        let started = Instant::now();
        loop {
            if let Ok(Some(_)) = self.child.try_wait() {
                break;
            }
            if started.elapsed() > within {
                let _ = self.child.kill();
                panic!("process {} did not end within {within:?}", self.child.id());
            }
            std::thread::sleep(Duration::from_millis(10));
        }
        let child = std::mem::replace(&mut self.child, Command::new("true").spawn().expect("spawn true"));
        let mut out = child.wait_with_output().expect("collect output");
        if let Some(reader) = self.stderr.take() {
            out.stderr = reader.join().unwrap_or_default();
        }
        out
    }
}

impl Drop for Proc {
    fn drop(&mut self) {
        if let Ok(None) = self.child.try_wait() {
            let _ = self.child.kill();
            let _ = self.child.wait();
        }
    }
}

/// A real `sgpd` on its own service.
#[derive(Debug)]
pub struct Daemon {
    /// The process.
    pub proc: Proc,
    /// Its service.
    pub service: String,
}

impl Daemon {
    /// Starts `sgpd --service SERVICE ARGS...` and waits until it serves.
    pub fn start(service: &str, args: &[&str]) -> Self {
        let mut all = vec!["--service", service];
        all.extend_from_slice(args);
        let mut proc = Proc::spawn(&bin("sgpd"), &all, true);
        let started = Instant::now();
        while !server_present(service) {
            if let Ok(Some(status)) = proc.child.try_wait() {
                panic!("sgpd exited at start-up: {status}");
            }
            assert!(started.elapsed() < Duration::from_secs(20), "sgpd did not start serving {service}");
            std::thread::sleep(Duration::from_millis(20));
        }
        Self { proc, service: service.to_string() }
    }

    /// Stops it with SIGINT and returns its output (stderr holds the summary).
    pub fn stop(self) -> Output {
        self.proc.signal(libc::SIGINT);
        self.proc.finish(Duration::from_secs(10))
    }

    /// Kills it with SIGKILL.
    pub fn kill(self) {
        self.proc.signal(libc::SIGKILL);
        let _ = self.proc.finish(Duration::from_secs(10));
    }
}

/// Runs `sgp args...` to completion.
pub fn sgp(args: &[&str]) -> Output {
    Command::new(bin("sgp")).args(args).output().expect("run sgp")
}

/// Parses the `key=value` line `sgp load` prints.
pub fn parse_kv(text: &str) -> HashMap<String, String> {
    text.split_whitespace().filter_map(|kv| kv.split_once('=')).map(|(k, v)| (k.to_string(), v.to_string())).collect()
}

/// A `key=value` count as u64 (panics with the line when missing).
pub fn count(kv: &HashMap<String, String>, key: &str) -> u64 {
    kv.get(key).and_then(|v| v.parse().ok()).unwrap_or_else(|| panic!("no {key} in {kv:?}"))
}

/// The shared memory a process has mapped from /dev/shm: (segments, bytes).
/// Per process, so that other processes on the machine do not disturb it.
pub fn shm_footprint(pid: u32) -> (usize, u64) {
    let maps = std::fs::read_to_string(format!("/proc/{pid}/maps")).unwrap_or_default();
    let mut files = std::collections::BTreeSet::new();
    let mut bytes = 0u64;
    for line in maps.lines().filter(|l| l.contains("/dev/shm/")) {
        let range = line.split_whitespace().next().unwrap_or("0-0");
        let (a, b) = range.split_once('-').unwrap_or(("0", "0"));
        let (a, b) = (u64::from_str_radix(a, 16).unwrap_or(0), u64::from_str_radix(b, 16).unwrap_or(0));
        bytes += b.saturating_sub(a);
        files.insert(line.split_whitespace().last().unwrap_or("").to_string());
    }
    (files.len(), bytes)
}

/// A process's resident set size (kB).
pub fn rss_kb(pid: u32) -> u64 {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).unwrap_or_default();
    status
        .lines()
        .find_map(|l| l.strip_prefix("VmRSS:"))
        .and_then(|v| v.split_whitespace().next())
        .and_then(|v| v.parse().ok())
        .unwrap_or(0)
}
