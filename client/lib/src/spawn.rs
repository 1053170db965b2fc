//! Starting `sgpd` as a child process (for `sgp demo` and
//! `sgp bench --spawn-daemon`; also the bench's raw echo server) and
//! stopping it again.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// Why the daemon could not be started.
#[derive(Debug, thiserror::Error)]
pub enum SpawnError {
    /// No `sgpd` binary was found.
    #[error("cannot find the sgpd binary (looked at $SGPD, next to this program, and on PATH); build it with `cargo build --release`")]
    NotFound,
    /// It could not be started.
    #[error("cannot start {path}: {source}")]
    Start {
        /// The binary.
        path: String,
        /// Why.
        source: std::io::Error,
    },
    /// It exited before it was ready.
    #[error("{program} exited during start-up ({status})")]
    Exited {
        /// The server program.
        program: String,
        /// Its exit status.
        status: std::process::ExitStatus,
    },
    /// It did not become ready in time.
    #[error("{program} did not become ready on `{service}` within {:.1} s", waited.as_secs_f64())]
    NotReady {
        /// The server program.
        program: String,
        /// The service name.
        service: String,
        /// How long it was given.
        waited: Duration,
    },
}

/// Finds the `sgpd` binary: `$SGPD`, then next to the running executable
/// (the same cargo target directory), then `PATH`.
pub fn find_sgpd() -> Option<PathBuf> {
    if let Some(p) = std::env::var_os("SGPD") {
        return Some(PathBuf::from(p));
    }
    if let Ok(exe) = std::env::current_exe() {
        for dir in exe.ancestors().skip(1).take(2) {
            let candidate = dir.join("sgpd");
            if candidate.is_file() {
                return Some(candidate);
            }
        }
    }
    std::env::var_os("PATH")
        .and_then(|paths| std::env::split_paths(&paths).map(|d| d.join("sgpd")).find(|p| p.is_file()))
}

/// A daemon (or another server, such as the bench's echo server) this
/// process started; stopped (SIGINT, then SIGKILL after 5 s) when dropped,
/// and sent a signal by the kernel if this process dies first.
#[derive(Debug)]
pub struct DaemonChild {
    child: Option<Child>,
    /// The service it serves.
    pub service: String,
}

impl DaemonChild {
    /// Starts `sgpd --service SERVICE ARGS...` and waits until a client can
    /// connect (up to `ready_within`). Its stderr goes to ours when `quiet`
    /// is false.
    pub fn spawn(service: &str, args: &[String], quiet: bool, ready_within: Duration) -> Result<Self, SpawnError> {
        let stderr = if quiet { Stdio::null() } else { Stdio::inherit() };
        Self::spawn_with_stderr(service, args, stderr, libc::SIGTERM, ready_within)
    }

    /// As [`DaemonChild::spawn`], with the daemon's stderr (its log and its
    /// summary at shutdown) going to `stderr`, for instance a file, and
    /// `parent_death` the signal the kernel sends it if this process dies
    /// first (SIGTERM: it shuts down cleanly; SIGKILL for a daemon that may
    /// be stopped with SIGSTOP, which reacts to nothing else).
    pub fn spawn_with_stderr(
        service: &str,
        args: &[String],
        stderr: Stdio,
        parent_death: libc::c_int,
        ready_within: Duration,
    ) -> Result<Self, SpawnError> {
        let path = find_sgpd().ok_or(SpawnError::NotFound)?;
        let args: Vec<String> =
            ["--service".to_string(), service.to_string()].into_iter().chain(args.iter().cloned()).collect();
        Self::spawn_program(&path, &args, service, stderr, parent_death, ready_within)
    }

    /// Starts `program ARGS...`, a server for `service`, and waits until a
    /// client can connect (up to `ready_within`); otherwise as
    /// [`DaemonChild::spawn_with_stderr`].
    pub fn spawn_program(
        program: &Path,
        args: &[String],
        service: &str,
        stderr: Stdio,
        parent_death: libc::c_int,
        ready_within: Duration,
    ) -> Result<Self, SpawnError> {
        let mut cmd = Command::new(program);
        cmd.args(args).stdin(Stdio::null()).stdout(Stdio::null()).stderr(stderr);
        stop_with_parent_by(&mut cmd, parent_death);
        let name = program.display().to_string();
        let child = cmd.spawn().map_err(|source| SpawnError::Start { path: name.clone(), source })?;
        let mut me = Self { child: Some(child), service: service.to_string() };
        let started = Instant::now();
        loop {
            if let Some(status) = me.child.as_mut().and_then(|c| c.try_wait().ok().flatten()) {
                me.child = None;
                return Err(SpawnError::Exited { program: name, status });
            }
            if server_present(service) {
                return Ok(me);
            }
            if started.elapsed() > ready_within {
                return Err(SpawnError::NotReady { program: name, service: service.to_string(), waited: ready_within });
            }
            std::thread::sleep(Duration::from_millis(20));
        }
    }

    /// The child's process id.
    pub fn pid(&self) -> Option<u32> {
        self.child.as_ref().map(Child::id)
    }

    /// Stops the daemon (SIGINT, so that it prints its summary) and waits.
    pub fn stop(&mut self) -> Option<std::process::ExitStatus> {
        let mut child = self.child.take()?;
        // SAFETY: signalling our own child by its pid.
        unsafe {
            libc::kill(child.id() as libc::pid_t, libc::SIGINT);
        }
        let deadline = Instant::now() + Duration::from_secs(5);
        while Instant::now() < deadline {
            if let Ok(Some(status)) = child.try_wait() {
                return Some(status);
            }
            std::thread::sleep(Duration::from_millis(10));
        }
        let _ = child.kill();
        child.wait().ok()
    }
}

impl Drop for DaemonChild {
    fn drop(&mut self) {
        self.stop();
    }
}

/// Makes the child get SIGTERM when the thread that started it ends (so a
/// killed `sgp demo` or test leaves no daemon behind).
pub fn stop_with_parent(cmd: &mut Command) {
    stop_with_parent_by(cmd, libc::SIGTERM);
}

/// Makes the child get `sig` when the thread that started it ends (SIGKILL
/// for a child that may be stopped with SIGSTOP: it reacts to nothing else).
pub fn stop_with_parent_by(cmd: &mut Command, sig: libc::c_int) {
    use std::os::unix::process::CommandExt;
    // SAFETY: prctl is async-signal-safe; nothing else runs between fork and exec.
    unsafe {
        cmd.pre_exec(move || {
            if libc::prctl(libc::PR_SET_PDEATHSIG, sig) != 0 {
                return Err(std::io::Error::last_os_error());
            }
            Ok(())
        });
    }
}

/// Whether a server is attached to `service` (opens it as a client would).
pub fn server_present(service: &str) -> bool {
    use iceoryx2::prelude::PortFactory;
    let Ok(node) = sgp_ipc::service::node(&format!("sgp-probe.{}", std::process::id())) else { return false };
    sgp_ipc::service::open_request_response(&node, service).is_ok_and(|rr| rr.dynamic_config().number_of_servers() > 0)
}
