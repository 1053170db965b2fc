//! The one harness of the cross-process tests (this crate's and the
//! `sgp-cli` tests that start a daemon): the real `sgpd` and `sgp` binaries
//! (from the same cargo target directory as the test), a [`Scope`] per test
//! (a unique service name in an iceoryx2 root of its own, so that tests
//! running in parallel, other test runs and a developer's own daemon never
//! see each other's services, nodes or dead processes), readiness by the
//! lines the children print (never by a sleep), and a [`watchdog`] so that
//! no test can hang CI.

use std::collections::HashMap;
use std::io::{BufRead, BufReader, Read};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::sync::atomic::{AtomicBool, AtomicU32, Ordering};
use std::sync::{Arc, Condvar, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

pub use proc_maps::{daemon_maps_all_of, rss_kb, shm_files, shm_footprint};
use roots::Slot;
pub use roots::{clean_root, node_states};
pub use sgp_client::spawn::stop_with_parent;
pub use sgp_ipc::service::ROOT_ENV;

pub mod cpu_wait;
pub mod daemon_kills;
pub mod delay_proxy;
pub mod fk_chain;
pub mod link_cuts;
pub mod netns;
mod proc_maps;
mod roots;

/// How long a daemon may take to print its `ready on` line.
pub const READY_WITHIN: Duration = Duration::from_secs(20);

/// The reference data directory (`tests/data`).
pub fn data(file: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("data").join(file)
}

/// A binary of the workspace (`sgpd`, `sgp`, this crate's `sgp-inflight`)
/// from the test's target directory.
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

/// Aborts the whole test process when the test holding the returned guard
/// runs longer than `secs` (with a message): a test that hangs must fail,
/// not block CI. Children started by a [`Scope`] get SIGTERM from the kernel
/// when the process ends (their parent-death signal). Dropping the guard (at
/// the end of the test) disarms it.
#[must_use = "the watchdog is disarmed when this guard is dropped"]
pub fn watchdog(test: &str, secs: u64) -> Watchdog {
    let test = test.to_string();
    let done = Arc::new(AtomicBool::new(false));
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
    done: Arc<AtomicBool>,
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
    static LOCK: Mutex<()> = Mutex::new(());
    LOCK.lock().unwrap_or_else(|poisoned| poisoned.into_inner())
}

/// What a heavy cross-process test holds for its whole run: [`exclusive`]'s
/// lock, then (its time counted from when the lock is had) a
/// [`watchdog`] of `secs`. Dropped at the end of the test: the watchdog is
/// disarmed first, then the lock let go.
#[must_use = "the lock and the watchdog end when this guard is dropped"]
pub fn serial(test: &str, secs: u64) -> Serial {
    let lock = exclusive();
    Serial { _watchdog: watchdog(test, secs), _lock: lock }
}

/// [`serial`]'s guard (field order is drop order).
#[derive(Debug)]
pub struct Serial {
    _watchdog: Watchdog,
    _lock: std::sync::MutexGuard<'static, ()>,
}

/// A test's world: a service name no other test (or run) uses, in an
/// iceoryx2 root ([`ROOT_ENV`]) that the children it starts are given.
///
/// A test that starts processes holds its scope for its whole run, with
/// [`Scope::serial`] (the heavy tests' lock and a watchdog) or
/// [`Scope::watched`] (a watchdog) as it needs, both let go after the
/// scope's clean-up.
///
/// [`Scope::new`] gives the test a root of its own (for tests whose
/// processes are all children); it is cleaned and removed when the scope is
/// dropped (declare the scope first, so that its processes end before it).
/// [`Scope::in_process`] is for tests that also connect from the test
/// process itself (`Client::connect`, an iceoryx2 node): `sgp_ipc`'s
/// `config()` reads the variable from the process environment, which every
/// thread shares, so these tests share one root per test process (set once,
/// before the first of them connects), still apart from every other test
/// binary, run and user of the default root.
#[derive(Debug)]
pub struct Scope {
    /// The service name.
    pub service: String,
    root: PathBuf,
    /// The slot this scope holds alone (None: the process's shared one).
    own: Option<Slot>,
    /// The test's name, for its watchdog.
    test: String,
    /// [`Scope::serial`]'s guard (dropped after the clean-up, as every field).
    _serial: Option<Serial>,
    /// [`Scope::watched`]'s watchdog.
    _watchdog: Option<Watchdog>,
}

static SCOPES: AtomicU32 = AtomicU32::new(0);

fn short(test: &str) -> String {
    test.chars().map(|c| if c.is_ascii_alphanumeric() || c == '-' { c } else { '_' }).take(24).collect()
}

impl Scope {
    /// A scope with a root of its own.
    pub fn new(test: &str) -> Self {
        let n = SCOPES.fetch_add(1, Ordering::Relaxed);
        let slot = Slot::take();
        Self::named(test, n, slot.root.clone(), Some(slot))
    }

    /// A scope in the test process's own root, which this sets (once) in the
    /// process environment, so that in-process clients and the children
    /// both use it.
    pub fn in_process(test: &str) -> Self {
        static ROOT: std::sync::OnceLock<Slot> = std::sync::OnceLock::new();
        let slot = ROOT.get_or_init(|| {
            let slot = Slot::take();
            // The only write to the environment, before any node of this
            // process is made in it (every in-process use goes through here).
            std::env::set_var(ROOT_ENV, &slot.root);
            slot
        });
        let n = SCOPES.fetch_add(1, Ordering::Relaxed);
        Self::named(test, n, slot.root.clone(), None)
    }

    fn named(test: &str, n: u32, root: PathBuf, own: Option<Slot>) -> Self {
        let service = service_name(test, n);
        Self { service, root, own, test: test.to_string(), _serial: None, _watchdog: None }
    }

    /// This scope held by [`serial`] for `secs`: the lock of the heavy
    /// tests (waited for here), then a watchdog counted from when it is had.
    #[must_use = "the lock and the watchdog end with the scope"]
    pub fn serial(mut self, secs: u64) -> Self {
        self._serial = Some(serial(&self.test, secs));
        self
    }

    /// This scope held by a [`watchdog`] of `secs` (a test that may run
    /// beside the others).
    #[must_use = "the watchdog ends with the scope"]
    pub fn watched(mut self, secs: u64) -> Self {
        self._watchdog = Some(watchdog(&self.test, secs));
        self
    }

    /// The iceoryx2 root (the value of [`ROOT_ENV`] in the children).
    pub fn root(&self) -> &Path {
        &self.root
    }

    /// `program` with this scope's root in its environment, stdin closed,
    /// SIGTERM when the test's thread ends.
    pub fn command(&self, program: &Path) -> Command {
        let mut cmd = Command::new(program);
        cmd.env(ROOT_ENV, &self.root).stdin(Stdio::null());
        stop_with_parent(&mut cmd);
        cmd
    }

    /// Starts `program args...`: stdout piped (and drained), stderr inherited.
    pub fn start(&self, program: &Path, args: &[&str]) -> Proc {
        self.spawn(program, args, false)
    }

    /// Starts `program args...`: stdout piped, stderr piped too when
    /// `capture_stderr`; both drained continuously by threads, so that a
    /// chatty child never blocks on a full pipe and its lines can be waited for.
    pub fn spawn(&self, program: &Path, args: &[&str], capture_stderr: bool) -> Proc {
        let mut cmd = self.command(program);
        cmd.args(args).stdout(Stdio::piped());
        if capture_stderr {
            cmd.stderr(Stdio::piped());
        }
        Proc::from_command(cmd, program)
    }

    /// Starts `sgpd --service SERVICE ARGS...` and waits for its `ready on` line.
    pub fn daemon(&self, args: &[&str]) -> Daemon {
        Daemon::start(self, args)
    }

    /// Runs `sgp args...` to completion.
    pub fn sgp(&self, args: &[&str]) -> Output {
        self.command(&bin("sgp")).args(args).output().expect("run sgp")
    }

    /// Runs `sgp load --service SERVICE args...` to completion.
    pub fn load(&self, args: &[&str]) -> Output {
        self.sgp(&self.load_args(args))
    }

    /// Starts `sgp load --service SERVICE args...` (as [`Scope::start`]).
    pub fn start_load(&self, args: &[&str]) -> Proc {
        self.start(&bin("sgp"), &self.load_args(args))
    }

    fn load_args<'a>(&'a self, args: &[&'a str]) -> Vec<&'a str> {
        let mut all = vec!["load", "--service", &self.service];
        all.extend_from_slice(args);
        all
    }
}

fn service_name(test: &str, n: u32) -> String {
    format!("sgp-test/{}/{}-{n}", short(test), std::process::id())
}

impl Drop for Scope {
    fn drop(&mut self) {
        // Its processes have ended (they are declared after the scope): clean
        // what they left before the slot is released.
        if self.own.is_some() {
            clean_root(&self.root);
        }
        // The state page a killed daemon of this scope left behind.
        if let Some(root) = self.root.to_str() {
            sgp_ipc::state::unlink_in(&sgp_ipc::service::config_in(root), &self.service);
        }
    }
}

/// What a stream's reader has collected: the bytes, whether the stream
/// ended, and when each line arrived (its end offset and the instant the
/// reader got it).
#[derive(Debug, Default)]
struct Inner {
    bytes: Vec<u8>,
    ended: bool,
    arrivals: Vec<(usize, Instant)>,
}

/// What a stream's reader has collected, shared with its waiters.
type Collected = Arc<(Mutex<Inner>, Condvar)>;

/// A child's output stream, collected by a thread; waitable line by line.
#[derive(Debug)]
struct Stream {
    state: Collected,
    reader: Option<JoinHandle<()>>,
}

impl Stream {
    fn new(pipe: impl Read + Send + 'static) -> Self {
        let state: Collected = Arc::new((Mutex::new(Inner::default()), Condvar::new()));
        let shared = state.clone();
        let reader = std::thread::spawn(move || {
            let mut pipe = BufReader::new(pipe);
            loop {
                let mut line = Vec::new();
                let n = pipe.read_until(b'\n', &mut line).unwrap_or(0);
                let at = Instant::now();
                let (lock, cv) = &*shared;
                let mut s = lock.lock().unwrap_or_else(|p| p.into_inner());
                s.bytes.extend_from_slice(&line);
                let end = s.bytes.len();
                s.arrivals.push((end, at));
                if n == 0 {
                    s.ended = true;
                }
                cv.notify_all();
                if n == 0 {
                    return;
                }
            }
        });
        Self { state, reader: Some(reader) }
    }

    fn text(&self) -> String {
        String::from_utf8_lossy(&self.state.0.lock().unwrap_or_else(|p| p.into_inner()).bytes).into_owned()
    }

    /// The first complete line containing `needle` and the instant the
    /// reader got it, waiting up to `within`; Err(everything so far) if the
    /// stream ended or the time ran out first.
    fn wait_line(&self, needle: &str, within: Duration) -> Result<(String, Instant), String> {
        self.wait_matching(|text| text.contains(needle), within)
    }

    /// As [`Stream::wait_line`], for the first complete line that `wanted` accepts.
    fn wait_matching(&self, wanted: impl Fn(&str) -> bool, within: Duration) -> Result<(String, Instant), String> {
        let deadline = Instant::now() + within;
        let (lock, cv) = &*self.state;
        let mut s = lock.lock().unwrap_or_else(|p| p.into_inner());
        loop {
            let mut end = 0;
            for line in s.bytes.split_inclusive(|b| *b == b'\n') {
                end += line.len();
                let text = String::from_utf8_lossy(line);
                if line.ends_with(b"\n") && wanted(&text) {
                    // The reader records every line it appends (the first
                    // arrival at or after its end is that line's).
                    let at = s.arrivals.iter().find(|(e, _)| *e >= end).map_or_else(Instant::now, |(_, t)| *t);
                    return Ok((text.trim_end().to_string(), at));
                }
            }
            let now = Instant::now();
            if s.ended || now >= deadline {
                return Err(String::from_utf8_lossy(&s.bytes).into_owned());
            }
            s = cv.wait_timeout(s, deadline - now).unwrap_or_else(|p| p.into_inner()).0;
        }
    }

    fn finish(mut self) -> Vec<u8> {
        if let Some(r) = self.reader.take() {
            let _ = r.join();
        }
        std::mem::take(&mut self.state.0.lock().unwrap_or_else(|p| p.into_inner()).bytes)
    }
}

/// A child process, killed (SIGKILL) when dropped unless it already ended.
#[derive(Debug)]
pub struct Proc {
    /// The child.
    pub child: Child,
    stdout: Option<Stream>,
    stderr: Option<Stream>,
}

impl Proc {
    fn from_command(mut cmd: Command, program: &Path) -> Self {
        let mut child = cmd.spawn().unwrap_or_else(|e| panic!("cannot start {}: {e}", program.display()));
        let stdout = child.stdout.take().map(Stream::new);
        let stderr = child.stderr.take().map(Stream::new);
        Self { child, stdout, stderr }
    }

    /// Its process id.
    pub fn pid(&self) -> u32 {
        self.child.id()
    }

    /// Sends `signal`.
    pub fn signal(&self, signal: i32) {
        // SAFETY: signalling our own child.
        unsafe {
            libc::kill(self.child.id() as libc::pid_t, signal);
        }
    }

    /// Waits up to `within` for a line on its stdout containing `needle` and
    /// returns it; panics (with what it printed) when the child closes its
    /// stdout or the time runs out first.
    pub fn wait_stdout(&mut self, needle: &str, within: Duration) -> String {
        let stream = self.stdout.as_ref().expect("stdout is piped");
        let got = stream.wait_line(needle, within);
        got.unwrap_or_else(|text| self.no_line("stdout", needle, within, &text)).0
    }

    /// As [`Proc::wait_stdout`], for the first line on its stdout that
    /// `wanted` accepts (`what` names it in the panic message).
    pub fn wait_stdout_matching(&mut self, what: &str, wanted: impl Fn(&str) -> bool, within: Duration) -> String {
        let stream = self.stdout.as_ref().expect("stdout is piped");
        let got = stream.wait_matching(wanted, within);
        got.unwrap_or_else(|text| self.no_line("stdout", what, within, &text)).0
    }

    /// As [`Proc::wait_stdout`], on stderr (started with `capture_stderr`).
    pub fn wait_stderr(&mut self, needle: &str, within: Duration) -> String {
        self.wait_stderr_at(needle, within).0
    }

    /// As [`Proc::wait_stderr`], with the instant the line was read from
    /// the pipe (by the thread that drains it, as soon as the child wrote
    /// it: earlier than this call may return on a loaded machine).
    pub fn wait_stderr_at(&mut self, needle: &str, within: Duration) -> (String, Instant) {
        let stream = self.stderr.as_ref().expect("stderr is captured");
        let got = stream.wait_line(needle, within);
        got.unwrap_or_else(|text| self.no_line("stderr", needle, within, &text))
    }

    fn no_line(&mut self, which: &str, needle: &str, within: Duration, text: &str) -> ! {
        let status = self.child.try_wait().ok().flatten();
        let other = if which == "stdout" { &self.stderr } else { &self.stdout };
        let other = other.as_ref().map(Stream::text).unwrap_or_default();
        panic!(
            "process {} ({}) printed no line with `{needle}` on {which} within {within:?}; it printed:\n{text}\n(other stream:\n{other})",
            self.child.id(),
            status.map_or("still running".to_string(), |s| s.to_string()),
        )
    }

    /// What it printed on stderr so far (started with `capture_stderr`).
    pub fn stderr_so_far(&self) -> String {
        self.stderr.as_ref().map(Stream::text).unwrap_or_default()
    }

    /// Waits for it to end (up to `within`, then SIGKILL and panic) and
    /// returns its output.
    pub fn finish(mut self, within: Duration) -> Output {
        let started = Instant::now();
        let status = loop {
            if let Ok(Some(status)) = self.child.try_wait() {
                break status;
            }
            if started.elapsed() > within {
                let _ = self.child.kill();
                panic!("process {} did not end within {within:?}", self.child.id());
            }
            std::thread::sleep(Duration::from_millis(10));
        };
        let stdout = self.stdout.take().map(Stream::finish).unwrap_or_default();
        let stderr = self.stderr.take().map(Stream::finish).unwrap_or_default();
        Output { status, stdout, stderr }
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

/// A real `sgpd` on its scope's service.
#[derive(Debug)]
pub struct Daemon {
    /// The process.
    pub proc: Proc,
    /// Its service.
    pub service: String,
    /// When its `ready on` line was read from its stderr pipe.
    pub ready_at: Instant,
}

impl Daemon {
    /// Starts `sgpd --service SERVICE ARGS...` in `scope` and waits (up to
    /// [`READY_WITHIN`]) for the line it prints once its ports exist,
    /// `sgpd: ready on `SERVICE` (pid N)`, on its stderr; the stderr pipe is
    /// drained on after that (the summary at the end is in [`Daemon::stop`]'s output).
    pub fn start(scope: &Scope, args: &[&str]) -> Self {
        Self::start_by(scope, args, |program, all| scope.spawn(program, all, true))
    }

    /// As [`Daemon::start`], started by `spawn(program, args)` (which must
    /// capture its stderr), for instance in a network namespace ([`netns::Lab::spawn`]).
    pub fn start_by(scope: &Scope, args: &[&str], spawn: impl FnOnce(&Path, &[&str]) -> Proc) -> Self {
        let mut all = vec!["--service", &scope.service];
        all.extend_from_slice(args);
        let mut proc = spawn(&bin("sgpd"), &all);
        let ready = format!("sgpd: ready on `{}` (pid {})", scope.service, proc.pid());
        let (_, ready_at) = proc.wait_stderr_at(&ready, READY_WITHIN);
        Self { proc, service: scope.service.clone(), ready_at }
    }

    /// Its process id.
    pub fn pid(&self) -> u32 {
        self.proc.pid()
    }

    /// Stops it with SIGINT and returns its output (stderr holds the summary).
    pub fn stop(self) -> Output {
        self.proc.signal(libc::SIGINT);
        self.proc.finish(Duration::from_secs(10))
    }

    /// [`Daemon::stop`], and its stderr (the exit summary) as text.
    pub fn stop_summary(self) -> String {
        stderr(&self.stop())
    }

    /// Kills it with SIGKILL and waits until it is gone.
    pub fn kill(self) {
        self.proc.signal(libc::SIGKILL);
        let _ = self.proc.finish(Duration::from_secs(10));
    }
}

/// Runs `sgp args...` to completion, for the offline commands (no service:
/// `sgp solve` without `--remote`); use [`Scope::sgp`] for anything else.
pub fn sgp(args: &[&str]) -> Output {
    Command::new(bin("sgp")).args(args).stdin(Stdio::null()).output().expect("run sgp")
}

/// A finished process's stdout as text.
pub fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// A finished process's stderr as text.
pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Parses the `key=value` line `sgp load` prints.
pub fn parse_kv(text: &str) -> HashMap<String, String> {
    text.split_whitespace().filter_map(|kv| kv.split_once('=')).map(|(k, v)| (k.to_string(), v.to_string())).collect()
}

/// A `key=value` count as u64 (panics with the line when missing).
pub fn count(kv: &HashMap<String, String>, key: &str) -> u64 {
    kv.get(key).and_then(|v| v.parse().ok()).unwrap_or_else(|| panic!("no {key} in {kv:?}"))
}

/// Polls `probe` until `done` holds for its value or `within` has passed;
/// returns the last value and whether `done` held. For conditions no child
/// announces (a daemon's shared memory after a cleanup).
pub fn poll_until<T>(within: Duration, mut probe: impl FnMut() -> T, done: impl Fn(&T) -> bool) -> (T, bool) {
    let deadline = Instant::now() + within;
    loop {
        let v = probe();
        if done(&v) {
            return (v, true);
        }
        if Instant::now() >= deadline {
            return (v, false);
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// Runs `cmd` to completion in a process group of its own (stdin closed,
/// stdout and stderr collected); kills the whole group and panics, naming
/// `what`, when it runs longer than `limit` (a command-line test's own
/// watchdog, for commands that start children of their own).
pub fn output_within(mut cmd: Command, what: &str, limit: Duration) -> Output {
    use std::os::unix::process::CommandExt;
    let mut child = cmd
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .process_group(0)
        .spawn()
        .unwrap_or_else(|e| panic!("cannot start {what}: {e}"));
    let pid = child.id() as libc::pid_t;
    let read = |mut r: Box<dyn Read + Send>| {
        std::thread::spawn(move || {
            let mut v = Vec::new();
            let _ = r.read_to_end(&mut v);
            v
        })
    };
    let out = child.stdout.take().map(|o| read(Box::new(o)));
    let err = child.stderr.take().map(|e| read(Box::new(e)));
    // The exit is reported by a thread that waits on the child: no polling.
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let _ = tx.send(child.wait());
    });
    let status = match rx.recv_timeout(limit) {
        Ok(status) => status.expect("wait for the child"),
        Err(_) => {
            // SAFETY: killing the process group this function created.
            unsafe { libc::killpg(pid, libc::SIGKILL) };
            panic!("{what} did not finish within {limit:?}");
        }
    };
    let join = |h: Option<JoinHandle<Vec<u8>>>| h.map(|h| h.join().unwrap_or_default()).unwrap_or_default();
    Output { status, stdout: join(out), stderr: join(err) }
}

/// A fresh, empty scratch directory for test `name` of test binary `group`
/// (under the system's temporary directory, per process:
/// `sgp-{group}-{pid}-{name}`). The directory stays after the test, for a
/// look after a failure; the same test's directories of earlier runs, whose
/// processes have exited, are removed here (one C-library install was
/// 300 MB, left once per run before).
pub fn scratch_dir(group: &str, name: &str) -> PathBuf {
    let tmp = std::env::temp_dir();
    remove_stale_scratch(&tmp, group, name);
    let d = tmp.join(format!("sgp-{group}-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap_or_else(|e| panic!("cannot create {}: {e}", d.display()));
    d
}

/// Removes `tmp`'s `sgp-{group}-{pid}-{name}` directories whose process
/// `pid` is gone (no `/proc/{pid}`). Best effort: what cannot be read or
/// removed stays.
fn remove_stale_scratch(tmp: &Path, group: &str, name: &str) {
    let (prefix, suffix) = (format!("sgp-{group}-"), format!("-{name}"));
    let Ok(entries) = std::fs::read_dir(tmp) else { return };
    for entry in entries.flatten() {
        let file = entry.file_name();
        let Some(pid) = file.to_str().and_then(|f| f.strip_prefix(&prefix)?.strip_suffix(&suffix)) else {
            continue;
        };
        // This process's own pid is alive too: its directory is left here.
        if pid.bytes().all(|b| b.is_ascii_digit()) && !Path::new("/proc").join(pid).exists() {
            let _ = std::fs::remove_dir_all(entry.path());
        }
    }
}

/// Panics with a clear message when `sgpd` is not beside the `sgp` binary
/// `sgp` (and $SGPD is not set): the bench and plot tests start it.
pub fn require_sgpd(sgp: &Path) {
    let sgpd = sgp.with_file_name("sgpd");
    assert!(
        sgpd.is_file() || std::env::var_os("SGPD").is_some(),
        "{} is missing: build the workspace's binaries first (`cargo build --workspace --bins`, as scripts/test.sh does)",
        sgpd.display()
    );
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scratch_dir_removes_its_earlier_runs_of_exited_processes_only() {
        let tmp = std::env::temp_dir();
        // Above any pid_max (2^22): no such process. Pid 1 is alive.
        let dead = tmp.join("sgp-scratch-self-4999999999-stale");
        let alive = tmp.join("sgp-scratch-self-1-stale");
        let other = tmp.join("sgp-scratch-self-4999999999-other");
        for d in [&dead, &alive, &other] {
            std::fs::create_dir_all(d.join("inner")).unwrap();
        }
        let mine = scratch_dir("scratch-self", "stale");
        assert!(mine.is_dir() && mine != dead);
        assert!(!dead.exists(), "{} of an exited process was kept", dead.display());
        assert!(alive.is_dir(), "{} of a running process was removed", alive.display());
        assert!(other.is_dir(), "another test's {} was removed", other.display());
        for d in [&mine, &alive, &other] {
            std::fs::remove_dir_all(d).unwrap();
        }
    }
}
