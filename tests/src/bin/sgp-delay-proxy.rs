//! A test-only forwarding TCP proxy that adds a delay each way and seeded
//! random stalls (`sgp_tests::delay_proxy`):
//!
//! `sgp-delay-proxy LISTEN UPSTREAM DELAY_MS STALL_MAX_MS STALL_EVERY_MS SEED`
//!
//! Prints `sgp-delay-proxy: listening on ADDR (pid N)` on stderr once it
//! listens (port 0 in LISTEN: the port the kernel chose), then a line per
//! connection opened and closed. Runs until it is killed; bad arguments
//! exit 2 with a message.

use std::time::Duration;

use sgp_tests::delay_proxy::{serve, ProxyConfig};

fn fail(what: &str) -> ! {
    eprintln!("sgp-delay-proxy: {what}");
    std::process::exit(i32::from(sgp_ipc::exit::BAD_INPUT));
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [listen, upstream, delay, stall_max, stall_every, seed] = args.as_slice() else {
        fail("usage: sgp-delay-proxy LISTEN UPSTREAM DELAY_MS STALL_MAX_MS STALL_EVERY_MS SEED")
    };
    let addr = |a: &str| a.parse().unwrap_or_else(|e| fail(&format!("`{a}` is not an address: {e}")));
    let number = |n: &str| n.parse::<u64>().unwrap_or_else(|e| fail(&format!("`{n}` is not a number: {e}")));
    let ms = |n: &str| Duration::from_millis(number(n));
    let config = ProxyConfig {
        listen: addr(listen),
        upstream: addr(upstream),
        delay: ms(delay),
        stall_max: ms(stall_max),
        stall_every: ms(stall_every),
        seed: number(seed),
    };
    let listener = std::net::TcpListener::bind(config.listen)
        .unwrap_or_else(|e| fail(&format!("cannot listen on {}: {e}", config.listen)));
    let at = listener.local_addr().unwrap_or_else(|e| fail(&e.to_string()));
    eprintln!("sgp-delay-proxy: listening on {at} (pid {})", std::process::id());
    serve(listener, &config)
}
