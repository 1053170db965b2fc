//! A forwarding TCP proxy that makes a path slow and uneven, as a network
//! hop is (this machine's kernel has no netem qdisc): every byte reaches the
//! other side [`ProxyConfig::delay`] after it came in, in either direction,
//! and at random moments a direction stalls for up to
//! [`ProxyConfig::stall_max`] (what came in meanwhile goes on when the
//! stall ends). The stalls are drawn from [`ProxyConfig::seed`] (per
//! connection and direction), so a run's schedule of stalls is the same
//! every time; bytes keep their order. Run by `sgp-delay-proxy` in a
//! network namespace of its own (`tests/src/netns.rs`).

use std::io::{Read, Write};
use std::net::{Shutdown, SocketAddr, TcpListener, TcpStream};
use std::sync::mpsc;
use std::time::{Duration, Instant};

/// What the proxy does.
#[derive(Debug, Clone)]
pub struct ProxyConfig {
    /// Where it listens (port 0: one the kernel picks, named by the ready line).
    pub listen: SocketAddr,
    /// Where each connection is forwarded.
    pub upstream: SocketAddr,
    /// The delay each way.
    pub delay: Duration,
    /// The longest stall.
    pub stall_max: Duration,
    /// The mean time from the end of one stall to the start of the next
    /// (per direction; uniform from 0 to twice this).
    pub stall_every: Duration,
    /// The seed of the stalls' schedule.
    pub seed: u64,
}

/// SplitMix64: a small, seeded, reproducible generator.
#[derive(Debug, Clone)]
struct SplitMix(u64);

impl SplitMix {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1).
    fn unit(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// One direction's schedule of stalls: windows [start, end) after the
/// connection's start, drawn one after the other.
#[derive(Debug, Clone)]
pub struct Stalls {
    rng: SplitMix,
    origin: Instant,
    start: Duration,
    end: Duration,
    max: Duration,
    every: Duration,
    /// Stalls that held bytes back.
    pub hit: u64,
    /// The longest hold of a stall (not counting the delay).
    pub longest: Duration,
    counted: bool,
}

impl Stalls {
    /// The schedule of direction `direction` (0, 1) of connection
    /// `connection`, from `origin`.
    pub fn new(config: &ProxyConfig, connection: u64, direction: u64, origin: Instant) -> Self {
        let seed = config.seed
            ^ connection.wrapping_mul(0xA24B_AED4_963E_E407)
            ^ direction.wrapping_mul(0x9FB2_1C65_1E98_DF25);
        let mut s = Self {
            rng: SplitMix(seed),
            origin,
            start: Duration::ZERO,
            end: Duration::ZERO,
            max: config.stall_max,
            every: config.stall_every,
            hit: 0,
            longest: Duration::ZERO,
            counted: false,
        };
        s.advance();
        s
    }

    fn advance(&mut self) {
        let gap = self.every.mul_f64(2.0 * self.rng.unit());
        let length = self.max.mul_f64(1.0 - self.rng.unit()); // (0, max]
        self.start = self.end + gap;
        self.end = self.start + length;
        self.counted = false;
    }

    /// When bytes due at `due` leave: then, or at the end of the stall
    /// that `due` falls in. Non-decreasing in `due`.
    pub fn release(&mut self, due: Instant) -> Instant {
        while self.origin + self.end <= due {
            self.advance();
        }
        if self.origin + self.start <= due {
            let end = self.origin + self.end;
            if !self.counted {
                self.hit += 1;
                self.counted = true;
            }
            self.longest = self.longest.max(end - due);
            return end;
        }
        due
    }
}

/// What one direction of a connection carried.
#[derive(Debug, Clone, Copy, Default)]
pub struct Carried {
    /// Bytes forwarded.
    pub bytes: u64,
    /// Stalls that held bytes back.
    pub stalls: u64,
    /// The longest hold.
    pub longest: Duration,
}

/// Forwards `from` to `to`, each byte [`ProxyConfig::delay`] after it came
/// (or at the end of the stall it falls in). A reader thread stamps what
/// comes in; this thread sends it at its time. At the end of `from`, `to`
/// is half closed; on an error both sockets are shut down, so that the
/// other direction ends too.
fn pump(from: TcpStream, to: TcpStream, mut stalls: Stalls, delay: Duration) -> Carried {
    let (tx, rx) = mpsc::channel::<(Instant, Vec<u8>)>();
    let mut reader = from.try_clone().expect("clone the socket");
    let read = std::thread::spawn(move || {
        let mut buf = vec![0u8; 64 * 1024];
        while let Ok(n) = reader.read(&mut buf) {
            if n == 0 {
                break;
            }
            let due = stalls.release(Instant::now() + delay);
            if tx.send((due, buf[..n].to_vec())).is_err() {
                break;
            }
        }
        stalls
    });
    let mut carried = Carried::default();
    let mut out = &to;
    let mut failed = false;
    for (due, bytes) in rx {
        let now = Instant::now();
        if due > now {
            std::thread::sleep(due - now);
        }
        if out.write_all(&bytes).is_err() {
            failed = true;
            break;
        }
        carried.bytes += bytes.len() as u64;
    }
    if failed {
        let _ = from.shutdown(Shutdown::Both);
        let _ = to.shutdown(Shutdown::Both);
    } else {
        let _ = to.shutdown(Shutdown::Write);
    }
    if let Ok(stalls) = read.join() {
        carried.stalls = stalls.hit;
        carried.longest = stalls.longest;
    }
    carried
}

/// Accepts connections on `listener` forever; forwards each to
/// `config.upstream` both ways. Prints one line per connection on stderr.
pub fn serve(listener: TcpListener, config: &ProxyConfig) -> ! {
    for (k, incoming) in listener.incoming().enumerate() {
        let Ok(client) = incoming else { continue };
        let config = config.clone();
        std::thread::spawn(move || connection(k as u64, client, &config));
    }
    unreachable!("TcpListener::incoming never ends")
}

fn connection(k: u64, client: TcpStream, config: &ProxyConfig) {
    let peer = client.peer_addr().map_or_else(|_| "?".to_string(), |a| a.to_string());
    let upstream = match TcpStream::connect_timeout(&config.upstream, Duration::from_secs(2)) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("sgp-delay-proxy: connection {k} from {peer}: cannot reach {}: {e}", config.upstream);
            let _ = client.shutdown(Shutdown::Both);
            return;
        }
    };
    let _ = client.set_nodelay(true);
    let _ = upstream.set_nodelay(true);
    eprintln!("sgp-delay-proxy: connection {k} from {peer} to {}", config.upstream);
    let origin = Instant::now();
    let (c2, u2) = (client.try_clone().expect("clone"), upstream.try_clone().expect("clone"));
    let (up_stalls, down_stalls) = (Stalls::new(config, k, 0, origin), Stalls::new(config, k, 1, origin));
    let delay = config.delay;
    let up = std::thread::spawn(move || pump(c2, u2, up_stalls, delay));
    let down = pump(upstream, client, down_stalls, delay);
    let up = up.join().unwrap_or_default();
    eprintln!(
        "sgp-delay-proxy: connection {k} closed: {} B up ({} stalls, longest {:.0} ms), {} B down ({} stalls, longest {:.0} ms)",
        up.bytes,
        up.stalls,
        up.longest.as_secs_f64() * 1e3,
        down.bytes,
        down.stalls,
        down.longest.as_secs_f64() * 1e3
    );
}

#[cfg(test)]
mod tests {
    use super::*;

    fn config(seed: u64) -> ProxyConfig {
        ProxyConfig {
            listen: "127.0.0.1:0".parse().unwrap(),
            upstream: "127.0.0.1:1".parse().unwrap(),
            delay: Duration::from_millis(20),
            stall_max: Duration::from_millis(200),
            stall_every: Duration::from_millis(500),
            seed,
        }
    }

    /// The releases of bytes due every ms over 20 s.
    fn releases(seed: u64, direction: u64, origin: Instant) -> Vec<Instant> {
        let mut s = Stalls::new(&config(seed), 3, direction, origin);
        (0..20_000).map(|ms| s.release(origin + Duration::from_millis(ms))).collect()
    }

    #[test]
    fn the_stalls_are_seeded_bounded_and_keep_the_order() {
        let origin = Instant::now();
        let a = releases(7, 0, origin);
        assert_eq!(a, releases(7, 0, origin), "the same seed, the same schedule");
        assert_ne!(a, releases(8, 0, origin), "another seed, another schedule");
        assert_ne!(a, releases(7, 1, origin), "each direction its own");
        let mut held = 0;
        for (ms, r) in a.iter().enumerate() {
            let due = origin + Duration::from_millis(ms as u64);
            assert!(*r >= due && *r - due <= Duration::from_millis(200), "{ms} ms: held {:?}", *r - due);
            held += usize::from(*r > due);
        }
        assert!(a.windows(2).all(|w| w[0] <= w[1]), "bytes keep their order");
        // Stalls of 100 ms on average every 600 ms: about a sixth of the time.
        assert!((2000..5500).contains(&held), "{held} of 20000 ms held");
    }
}
