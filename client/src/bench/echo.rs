//! The baseline of `sgp bench --raw`: a bare iceoryx2 request-response
//! server (`sgp echo-server`, hidden) with sgp's payload types and sizes
//! and sgp's service settings and event services, that answers every
//! request with its seq, tag and t and zeros, and waits exactly as sgpd
//! does (spin, hybrid, event; it wakes a client through its listener the
//! same way, with sgpd's [`Wakers`]). Nothing else: no batch, no compute,
//! no clock, no counters. The daemon's round trip over this one's is the
//! daemon's overhead.

use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use clap::Args;
use iceoryx2::prelude::PortFactory;
use sgp_shared::alloc_count::foreign;
use sgp_shared::service::{self, WaitMode};
use sgp_shared::wire::{Response, DEFAULT_MAX_CLIENTS};
use sgpd::server::{Wakers, WAIT_SLICE};
use sgpd::{realtime, signals};

use crate::exit::{CliError, OK};
use crate::spawn::server_present;

/// Arguments of `sgp echo-server` (started by `sgp bench --raw`).
#[derive(Debug, Clone, Args)]
pub struct EchoArgs {
    /// The service name (its own, not the daemon's).
    #[arg(long)]
    pub service: String,
    /// Wait strategy, as sgpd's `--wait`.
    #[arg(long, default_value = "hybrid", value_parser = ["spin", "hybrid", "event"])]
    pub wait: String,
    /// Hybrid: spin this long after the last request before blocking (us).
    #[arg(long, default_value_t = 50)]
    pub spin_us: u64,
    /// Pin the server thread to this CPU.
    #[arg(long)]
    pub cpu: Option<usize>,
    /// Most clients, as sgpd's `--max-clients`.
    #[arg(long, default_value_t = DEFAULT_MAX_CLIENTS)]
    pub max_clients: usize,
}

/// The response the echo server sends: the request's seq, tag, t, and zeros.
const ZERO: Response = Response {
    seq: 0,
    tag: 0,
    status: 0,
    detail_index: 0,
    t: 0.0,
    tau: [0.0; 6],
    lambda: [0.0; 18],
    d: [0.0; 6],
    d_dot: [0.0; 6],
    condition: 0.0,
    detail_value: 0.0,
    service_ns: 0,
    reserved: 0,
};

/// Asks the kernel to send this process `sig` when its parent dies, so that
/// a killed `sgp bench` leaves no spinning server or client behind.
pub fn end_with_parent(sig: libc::c_int) {
    // SAFETY: prctl with PR_SET_PDEATHSIG and a signal number has no memory effects.
    unsafe {
        libc::prctl(libc::PR_SET_PDEATHSIG, sig);
    }
}

/// `sgp echo-server`: serves until SIGINT or SIGTERM.
pub fn run(args: &EchoArgs) -> Result<u8, CliError> {
    // SIGKILL: the bench may have it stopped (SIGSTOP), and a stopped process reacts to nothing else.
    end_with_parent(libc::SIGKILL);
    let wait: WaitMode = args.wait.parse().map_err(CliError::input)?;
    let spin = Duration::from_micros(args.spin_us);
    signals::install().map_err(|e| CliError::runtime(format!("cannot install the signal handlers: {e}")))?;
    let name = &args.service;
    let node = service::node(&format!("sgp-echo.{}", std::process::id())).map_err(CliError::runtime)?;
    let rr = service::create_request_response(&node, name, args.max_clients).map_err(CliError::runtime)?;
    if rr.dynamic_config().number_of_servers() > 0 {
        return Err(CliError::runtime(format!("another server already serves `{name}`")));
    }
    let port = |what: &str, e: String| CliError::runtime(format!("cannot create the {what} of `{name}`: {e}"));
    let server = rr.server_builder().create().map_err(|e| port("server port", format!("{e:?}")))?;
    let req_ready = service::create_events(&node, &service::request_ready_name(name), args.max_clients)
        .map_err(CliError::runtime)?;
    let resp_ready = service::create_events(&node, &service::response_ready_name(name), args.max_clients)
        .map_err(CliError::runtime)?;
    let listener = req_ready.listener_builder().create().map_err(|e| port("listener", format!("{e:?}")))?;
    let notifier = resp_ready.notifier_builder().create().map_err(|e| port("notifier", format!("{e:?}")))?;
    if let Some(cpu) = args.cpu {
        if let Err(e) = realtime::pin_to_cpu(cpu) {
            eprintln!("sgp echo-server: could not set {}: {}", e.what, e.why);
        }
    }
    let mut wakers = Wakers::new(2 * args.max_clients);
    eprintln!("sgp echo-server: ready on `{name}` (pid {}), wait {wait}", std::process::id());
    let mut last_request = Instant::now();
    while !signals::stop_requested() {
        if let Ok(Some(active)) = foreign(|| server.receive()) {
            {
                let req = active.payload();
                let id = active.user_header().listener();
                let response = Response { seq: req.seq, tag: req.tag, t: req.t, ..ZERO };
                if let Ok(mut loan) = foreign(|| active.loan_uninit()) {
                    loan.payload_mut().write(response);
                    // SAFETY: the whole payload was written on the line above.
                    let loan = unsafe { loan.assume_init() };
                    if foreign(|| loan.send()).is_ok() && id != 0 {
                        wakers.wake(&notifier, id);
                    }
                }
                foreign(|| drop(active));
                last_request = Instant::now();
                continue;
            }
        }
        let block = match wait {
            WaitMode::Spin => false,
            WaitMode::Hybrid => last_request.elapsed() >= spin,
            WaitMode::Event => true,
        };
        if block {
            let _ = foreign(|| listener.timed_wait(|_| {}, WAIT_SLICE));
        } else {
            std::hint::spin_loop();
        }
    }
    Ok(OK)
}

/// An echo server this process started: `sgp echo-server` (this very
/// executable). Stopped (SIGCONT, SIGINT, SIGKILL after 5 s) when dropped.
#[derive(Debug)]
pub struct EchoChild {
    child: Option<Child>,
    /// Its service name.
    pub service: String,
}

impl EchoChild {
    /// Starts it on `service` and waits until a client can connect.
    pub fn spawn(
        service: &str,
        wait: WaitMode,
        spin: Duration,
        cpu: Option<usize>,
        max_clients: usize,
    ) -> Result<Self, String> {
        let exe = std::env::current_exe().map_err(|e| format!("cannot find this executable: {e}"))?;
        let mut cmd = Command::new(&exe);
        cmd.args(["echo-server", "--service", service, "--wait", wait.name()])
            .args(["--spin-us", &spin.as_micros().to_string(), "--max-clients", &max_clients.to_string()])
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::null());
        if let Some(c) = cpu {
            cmd.args(["--cpu", &c.to_string()]);
        }
        let child = cmd.spawn().map_err(|e| format!("cannot start {} echo-server: {e}", exe.display()))?;
        let mut me = Self { child: Some(child), service: service.to_string() };
        let started = Instant::now();
        loop {
            if let Some(status) = me.child.as_mut().and_then(|c| c.try_wait().ok().flatten()) {
                me.child = None;
                return Err(format!("the raw echo server exited during start-up ({status})"));
            }
            if server_present(service) {
                return Ok(me);
            }
            if started.elapsed() > Duration::from_secs(10) {
                return Err(format!("the raw echo server did not become ready on `{service}` within 10 s"));
            }
            std::thread::sleep(Duration::from_millis(20));
        }
    }

    /// Its process id.
    pub fn pid(&self) -> Option<u32> {
        self.child.as_ref().map(Child::id)
    }
}

impl Drop for EchoChild {
    fn drop(&mut self) {
        let Some(mut child) = self.child.take() else { return };
        signal(child.id(), libc::SIGCONT);
        signal(child.id(), libc::SIGINT);
        let deadline = Instant::now() + Duration::from_secs(5);
        while Instant::now() < deadline {
            if let Ok(Some(_)) = child.try_wait() {
                return;
            }
            std::thread::sleep(Duration::from_millis(10));
        }
        let _ = child.kill();
        let _ = child.wait();
    }
}

/// Sends `sig` to our child `pid`.
pub fn signal(pid: u32, sig: libc::c_int) {
    // SAFETY: signalling a child process of ours by its pid.
    unsafe {
        libc::kill(pid as libc::pid_t, sig);
    }
}
