//! The baseline of `sgp bench --raw`: a bare iceoryx2 request-response
//! server (`sgp echo-server`, hidden) with sgp's payload types and sizes
//! and sgp's service settings and event services, that answers every
//! request with its seq, tag and t and zeros, and waits exactly as sgpd
//! does (spin, hybrid, event; it wakes a client through its listener the
//! same way, with sgpd's [`Wakers`]). Nothing else: no batch, no compute,
//! no clock, no counters. The daemon's round trip over this one's is the
//! daemon's overhead.

use std::process::Stdio;
use std::time::{Duration, Instant};

use clap::Args;
use iceoryx2::prelude::PortFactory;
use sgp_shared::alloc_count::foreign;
use sgp_shared::service::{self, WaitMode};
use sgp_shared::wire::{Response, DEFAULT_MAX_CLIENTS};
use sgpd::server::{Wakers, WAIT_SLICE};
use sgpd::{realtime, signals};

use crate::exit::{CliError, OK};
use crate::spawn::DaemonChild;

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

/// `sgp echo-server`: serves until SIGINT or SIGTERM.
pub fn run(args: &EchoArgs) -> Result<u8, CliError> {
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
                // The request's seq, tag and t; the rest as `Response::default()`.
                let response = Response { seq: req.seq, tag: req.tag, t: req.t, ..Response::default() };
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

/// Starts `sgp echo-server` (this very executable) on `service` and waits
/// until a client can connect. The kernel kills it (SIGKILL: it may be
/// stopped with SIGSTOP, and then reacts to nothing else) if this process
/// dies first.
pub fn spawn(
    service: &str,
    wait: WaitMode,
    spin: Duration,
    cpu: Option<usize>,
    max_clients: usize,
) -> Result<DaemonChild, String> {
    let exe = std::env::current_exe().map_err(|e| format!("cannot find this executable: {e}"))?;
    let mut args: Vec<String> = ["echo-server", "--service", service, "--wait", wait.name()].map(String::from).into();
    args.extend(["--spin-us".into(), spin.as_micros().to_string(), "--max-clients".into(), max_clients.to_string()]);
    if let Some(c) = cpu {
        args.extend(["--cpu".into(), c.to_string()]);
    }
    DaemonChild::spawn_program(&exe, &args, service, Stdio::null(), libc::SIGKILL, Duration::from_secs(10))
        .map_err(|e| format!("the raw echo server: {e}"))
}

/// Sends `sig` to our child `pid`.
pub fn signal(pid: u32, sig: libc::c_int) {
    // SAFETY: signalling a child process of ours by its pid.
    unsafe {
        libc::kill(pid as libc::pid_t, sig);
    }
}
