//! Hosts of their own on this machine: Linux network namespaces joined by
//! veth links, each namespace with its own addresses, made by the test (as
//! root) with iproute2's `ip`, and removed again however the test ends.
//!
//! A [`Lab`] is the guard: its namespaces are named `sgpns-<pid>-<n>-<host>`
//! (unique per run), and they go, with every process still in them, when
//! the lab is dropped (at the end of the test, or on a panic), when the
//! process exits (a [`crate::watchdog`] abort: an `atexit` handler), or at
//! the next lab any test process makes (the namespaces of test processes
//! that are gone: killed by a signal).
//!
//! Nothing here scouts or sends anywhere but to the addresses of the lab's
//! own namespaces (`docs/remote.md`).

use std::path::Path;
use std::process::{Command, Output, Stdio};
use std::sync::atomic::{AtomicU32, Ordering};
use std::sync::{Mutex, Once};

use crate::{Proc, Scope};

/// Set to `1` to let the namespace tests pass without running when the
/// test process is not root (said on stderr). Without it they fail there.
pub const OPT_OUT_ENV: &str = "SGP_NO_NETNS";

/// The prefix of every namespace a lab makes.
const PREFIX: &str = "sgpns-";

/// Where `ip netns` keeps its namespaces.
const RUN_NETNS: &str = "/run/netns";

/// Whether test `test` can make namespaces: true as root; false (said on
/// stderr) when not root and [`OPT_OUT_ENV`] is `1`; otherwise a panic that
/// says what to do. Never a silent skip.
pub fn available(test: &str) -> bool {
    // SAFETY: geteuid has no preconditions.
    if unsafe { libc::geteuid() } == 0 {
        return true;
    }
    if std::env::var(OPT_OUT_ENV).is_ok_and(|v| v == "1") {
        eprintln!("{test}: NOT RUN: not root, and {OPT_OUT_ENV}=1 says to pass without the network namespace tests");
        return false;
    }
    panic!(
        "{test} makes network namespaces and veth links (`ip netns add`, `ip link add type veth`), \
         which needs root: run the tests as root (CI does), or set {OPT_OUT_ENV}=1 to leave this test out"
    );
}

/// CLOCK_MONOTONIC now, in ns: one clock for every process of the machine,
/// whatever its network namespace (what `Instant` reads on Linux).
pub fn monotonic_ns() -> u64 {
    let mut ts = libc::timespec { tv_sec: 0, tv_nsec: 0 };
    // SAFETY: clock_gettime writes the timespec we pass; CLOCK_MONOTONIC always exists.
    unsafe { libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut ts) };
    ts.tv_sec as u64 * 1_000_000_000 + ts.tv_nsec as u64
}

/// Runs `ip ARGS...`; panics with its output when it fails.
pub fn ip(args: &[&str]) -> Output {
    let out = Command::new("ip")
        .args(args)
        .stdin(Stdio::null())
        .output()
        .unwrap_or_else(|e| panic!("cannot run `ip` ({e}): the namespace tests need iproute2 (`apt-get install iproute2`; scripts/test.sh installs it)"));
    assert!(
        out.status.success(),
        "`ip {}` failed ({}): {}",
        args.join(" "),
        out.status,
        String::from_utf8_lossy(&out.stderr).trim()
    );
    out
}

/// The namespaces of this process's live labs (removed by the `atexit` handler).
static LIVE: Mutex<Vec<String>> = Mutex::new(Vec::new());
static LABS: AtomicU32 = AtomicU32::new(0);

fn live() -> std::sync::MutexGuard<'static, Vec<String>> {
    LIVE.lock().unwrap_or_else(|p| p.into_inner())
}

/// Kills the processes left in namespace `ns` (started by this lab's test)
/// and removes it.
fn remove(ns: &str) {
    if let Ok(out) = Command::new("ip").args(["netns", "pids", ns]).stderr(Stdio::null()).output() {
        for pid in String::from_utf8_lossy(&out.stdout).split_whitespace().filter_map(|p| p.parse::<i32>().ok()) {
            // SAFETY: SIGKILL to a process in a namespace this lab made.
            unsafe { libc::kill(pid, libc::SIGKILL) };
        }
    }
    let _ = Command::new("ip").args(["netns", "del", ns]).stderr(Stdio::null()).status();
}

extern "C" fn remove_live_at_exit() {
    let names = std::mem::take(&mut *live());
    for ns in names {
        remove(&ns);
    }
}

/// Removes the namespaces of labs whose test process is gone.
fn remove_stale() {
    let Ok(dir) = std::fs::read_dir(RUN_NETNS) else { return };
    for e in dir.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        let Some(pid) = name.strip_prefix(PREFIX).and_then(|r| r.split('-').next()).and_then(|p| p.parse::<i32>().ok())
        else {
            continue;
        };
        // SAFETY: signal 0 only asks whether the process exists.
        let gone =
            unsafe { libc::kill(pid, 0) } != 0 && std::io::Error::last_os_error().raw_os_error() == Some(libc::ESRCH);
        if gone {
            remove(&name);
        }
    }
}

/// One end of a veth link: a host of the lab, the interface's name there
/// and its address with prefix length (`10.77.1.1/24`).
#[derive(Debug, Clone, Copy)]
pub struct End<'a> {
    /// The host (one of the names given to [`Lab::new`]).
    pub host: &'a str,
    /// The interface's name (in that namespace only: any short name).
    pub interface: &'a str,
    /// Its address and prefix length.
    pub address: &'a str,
}

/// Network namespaces, one per host, removed with their processes when
/// dropped. Make it before the [`Scope`] and the processes that run in it,
/// so that it is dropped after them.
#[derive(Debug)]
pub struct Lab {
    hosts: Vec<(String, String)>,
}

impl Lab {
    /// Namespaces for `hosts`, each with its loopback up. Panics, naming
    /// the command and what the kernel said, when they cannot be made.
    pub fn new(hosts: &[&str]) -> Self {
        static AT_EXIT: Once = Once::new();
        // SAFETY: registering a plain function with no arguments.
        AT_EXIT.call_once(|| unsafe {
            libc::atexit(remove_live_at_exit);
        });
        remove_stale();
        let n = LABS.fetch_add(1, Ordering::Relaxed);
        let mut lab = Self { hosts: Vec::new() };
        for host in hosts {
            let ns = format!("{PREFIX}{}-{n}-{host}", std::process::id());
            ip(&["netns", "add", &ns]);
            live().push(ns.clone());
            lab.hosts.push((host.to_string(), ns.clone()));
            ip(&["-n", &ns, "link", "set", "lo", "up"]);
        }
        lab
    }

    /// The namespace of `host`.
    pub fn ns(&self, host: &str) -> &str {
        self.hosts
            .iter()
            .find(|(h, _)| h == host)
            .map(|(_, ns)| ns.as_str())
            .unwrap_or_else(|| panic!("no host {host}"))
    }

    /// A veth link from `a` to `b`, both ends up with their addresses.
    pub fn link(&self, a: End<'_>, b: End<'_>) {
        let (na, nb) = (self.ns(a.host), self.ns(b.host));
        ip(&["link", "add", a.interface, "netns", na, "type", "veth", "peer", "name", b.interface, "netns", nb]);
        for (ns, end) in [(na, a), (nb, b)] {
            ip(&["-n", ns, "addr", "add", end.address, "dev", end.interface]);
            ip(&["-n", ns, "link", "set", end.interface, "up"]);
        }
    }

    /// Sets the kernel parameter `key` to `value` in `host`'s namespace
    /// (`sysctl -w`; the `net.*` ones are per namespace).
    pub fn sysctl(&self, host: &str, key: &str, value: &str) {
        ip(&["netns", "exec", self.ns(host), "sysctl", "-q", "-w", &format!("{key}={value}")]);
    }

    /// Sets `interface` of `host` up or down (`ip link set ... up|down`).
    pub fn set_link(&self, host: &str, interface: &str, up: bool) {
        ip(&["-n", self.ns(host), "link", "set", interface, if up { "up" } else { "down" }]);
    }

    /// The UDP sockets open on `host` (the rows of its /proc/net/udp and
    /// udp6, read in the namespace): Zenoh scouting would show here.
    pub fn udp_sockets(&self, host: &str) -> Vec<String> {
        let out = ip(&["netns", "exec", self.ns(host), "cat", "/proc/net/udp", "/proc/net/udp6"]);
        let text = String::from_utf8_lossy(&out.stdout);
        text.lines().filter(|l| !l.trim_start().starts_with("sl")).map(|l| l.trim().to_string()).collect()
    }

    /// Starts `program args...` on `host` (`ip netns exec`, which runs the
    /// program itself: the child's pid is the program's), as
    /// [`Scope::spawn`] does (the scope's iceoryx2 root, stdout piped,
    /// stderr too when `capture_stderr`).
    pub fn spawn(&self, scope: &Scope, host: &str, program: &Path, args: &[&str], capture_stderr: bool) -> Proc {
        let program = program.to_str().unwrap_or_else(|| panic!("{} is not UTF-8", program.display()));
        let mut all = vec!["netns", "exec", self.ns(host), program];
        all.extend_from_slice(args);
        scope.spawn(Path::new("ip"), &all, capture_stderr)
    }
}

impl Drop for Lab {
    fn drop(&mut self) {
        for (_, ns) in &self.hosts {
            remove(ns);
            live().retain(|n| n != ns);
        }
    }
}
