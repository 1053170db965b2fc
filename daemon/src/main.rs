//! `sgpd`: parses the arguments into a validated configuration and runs the daemon.

use std::process::ExitCode;

use clap::Parser;
use sgp_core::alloc_count::CountingAllocator;
use sgpd::{Args, Config};

/// Counts heap allocations per thread, so the daemon's summary can show that
/// its request loop makes none of its own.
#[global_allocator]
static ALLOCATOR: CountingAllocator = CountingAllocator;

fn main() -> ExitCode {
    let args = Args::parse();
    // Log lines go through a background writer that drops lines rather than
    // block: a full stderr pipe must never stall the request thread.
    let (writer, _flush_on_exit) =
        tracing_appender::non_blocking::NonBlockingBuilder::default().lossy(true).finish(std::io::stderr());
    tracing_subscriber::fmt()
        .with_ansi(std::io::IsTerminal::is_terminal(&std::io::stderr()))
        .with_writer(writer)
        .with_env_filter(tracing_subscriber::EnvFilter::try_from_default_env().unwrap_or_else(|_| "info".into()))
        .init();
    // iceoryx2 filters its own messages before `tracing` sees them. Its
    // global config is set up once, quietly: sgp uses the built-in defaults
    // on purpose (see docs/wire.md), so "no config file" is no news.
    iceoryx2::prelude::set_log_level(iceoryx2::prelude::LogLevel::Error);
    let _ = iceoryx2::config::Config::global_config();
    iceoryx2::prelude::set_log_level_from_env_or(iceoryx2::prelude::LogLevel::Warn);
    let config = match Config::from_args(&args) {
        Ok(c) => c,
        Err(e) => {
            eprintln!("sgpd: error: {e}");
            return ExitCode::from(sgp_ipc::exit::BAD_INPUT);
        }
    };
    match sgpd::run(&config) {
        Ok(summary) => {
            eprint!("{summary}");
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("sgpd: error: {e}");
            ExitCode::from(sgp_ipc::exit::RUNTIME)
        }
    }
}
