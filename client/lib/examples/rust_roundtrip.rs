//! Round trip of the Rust client against a running sgpd, closed loop: the
//! Rust half of `client/python/bench.py` (which runs this and the Python
//! client against the same daemon and prints both).
//!
//! ```text
//! cargo run --release -p sgp-client --example rust_roundtrip -- --service S --requests 50000 --wait spin
//! ```
//!
//! Sends the 201 samples of case 3 in a loop, one request at a time, and
//! prints one line of JSON: the round-trip percentiles in microseconds
//! (nearest rank, the same definition as the Python side). With
//! `--period-us P` the requests are paced like the Python example
//! controller: released every P us, sleeping until 300 us before each
//! release and spinning the rest.

use std::process::ExitCode;
use std::time::{Duration, Instant};

use sgp_client::client::{Client, ClientOptions};
use sgp_core::Case;
use sgp_ipc::wait::WaitMode;
use sgp_ipc::wire::{SampleIn, DEFAULT_SERVICE};

struct Args {
    service: String,
    requests: usize,
    warmup: usize,
    wait: WaitMode,
    period: Option<Duration>,
}

fn parse_args() -> Result<Args, String> {
    let mut a = Args {
        service: DEFAULT_SERVICE.to_string(),
        requests: 50_000,
        warmup: 5_000,
        wait: WaitMode::Spin,
        period: None,
    };
    let mut it = std::env::args().skip(1);
    while let Some(flag) = it.next() {
        let mut value = || it.next().ok_or_else(|| format!("{flag} needs a value"));
        match flag.as_str() {
            "--service" => a.service = value()?,
            "--requests" => a.requests = value()?.parse().map_err(|e| format!("--requests: {e}"))?,
            "--warmup" => a.warmup = value()?.parse().map_err(|e| format!("--warmup: {e}"))?,
            "--wait" => a.wait = value()?.parse()?,
            "--period-us" => {
                let us: u64 = value()?.parse().map_err(|e| format!("--period-us: {e}"))?;
                a.period = (us > 0).then(|| Duration::from_micros(us));
            }
            _ => {
                return Err(format!(
                    "unknown argument `{flag}` (--service S --requests N --warmup N --wait spin|hybrid|event --period-us P)"
                ))
            }
        }
    }
    if a.requests == 0 {
        return Err("--requests must be > 0".into());
    }
    Ok(a)
}

/// Nearest-rank percentile of sorted values.
fn percentile(sorted: &[u64], p: f64) -> u64 {
    let rank = ((p / 100.0 * sorted.len() as f64).ceil() as usize).max(1);
    sorted[rank - 1]
}

fn run(a: &Args) -> Result<String, String> {
    let options = ClientOptions { wait: a.wait.into(), ..ClientOptions::default() };
    let mut client = Client::connect(&a.service, options).map_err(|e| e.to_string())?;
    let samples = Case::new(3).ok_or("no case 3")?.samples(201);
    let timeout = Duration::from_secs(1);
    let mut rtt = Vec::with_capacity(a.requests);
    let mut service = Vec::with_capacity(a.requests);
    let started = Instant::now();
    const SPIN_LEAD: Duration = Duration::from_micros(300);
    for k in 0..a.warmup + a.requests {
        let s = &samples[k % samples.len()];
        if let Some(period) = a.period {
            let release = started + period * k as u32;
            let now = Instant::now();
            if release > now + SPIN_LEAD {
                std::thread::sleep(release - now - SPIN_LEAD);
            }
            while Instant::now() < release {
                std::hint::spin_loop();
            }
        }
        let t0 = Instant::now();
        let (status, service_ns) = client
            .call_in_place(1, |_, r| r[0] = SampleIn::inverse(s), timeout, |h, a| (a[0].status, h.service_ns))
            .map_err(|e| e.to_string())?;
        let elapsed = t0.elapsed();
        if status != 0 {
            return Err(format!("sample {k} answered status {status}"));
        }
        if k >= a.warmup {
            rtt.push(elapsed.as_nanos() as u64);
            service.push(service_ns);
        }
    }
    let wall = started.elapsed().as_secs_f64();
    rtt.sort_unstable();
    service.sort_unstable();
    let us = |ns: u64| ns as f64 / 1e3;
    Ok(format!(
        "{{\"client\": \"rust\", \"wait\": \"{}\", \"requests\": {}, \"p50\": {:.3}, \"p90\": {:.3}, \"p99\": {:.3}, \"p99.9\": {:.3}, \"max\": {:.3}, \"service_p50\": {:.3}, \"rate\": {:.0}}}",
        a.wait,
        a.requests,
        us(percentile(&rtt, 50.0)),
        us(percentile(&rtt, 90.0)),
        us(percentile(&rtt, 99.0)),
        us(percentile(&rtt, 99.9)),
        us(*rtt.last().unwrap_or(&0)),
        us(percentile(&service, 50.0)),
        (a.warmup + a.requests) as f64 / wall,
    ))
}

fn main() -> ExitCode {
    match parse_args().and_then(|a| run(&a)) {
        Ok(line) => {
            println!("{line}");
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}
