//! A once-per-second progress line on stderr for long runs, drawn only
//! when stderr is a terminal.

use std::io::{IsTerminal, Write};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering::Relaxed};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// What "done" means.
#[derive(Debug, Clone, Copy)]
pub enum Total {
    /// This many requests over all clients and targets.
    Requests(u64),
    /// About this long.
    Time(Duration),
}

/// The progress line's thread.
#[derive(Debug)]
pub struct Progress {
    stop: Arc<AtomicBool>,
    handle: Option<JoinHandle<()>>,
}

fn bar(fraction: f64) -> String {
    let n = (fraction.clamp(0.0, 1.0) * 30.0).round() as usize;
    format!("[{}{}] {:3.0}%", "#".repeat(n), "-".repeat(30 - n), fraction.clamp(0.0, 1.0) * 100.0)
}

impl Progress {
    /// Starts the line (when stderr is a terminal). `done[i]`: requests
    /// completed by client i.
    pub fn start(done: Vec<Arc<AtomicU64>>, total: Total) -> Self {
        let stop = Arc::new(AtomicBool::new(false));
        if !std::io::stderr().is_terminal() {
            return Self { stop, handle: None };
        }
        let s = stop.clone();
        let handle = std::thread::spawn(move || {
            let started = Instant::now();
            let mut next = started + Duration::from_secs(1);
            loop {
                // One wake-up a second (the clients may share this CPU); `finish` unparks at once.
                std::thread::park_timeout(next.saturating_duration_since(Instant::now()));
                if s.load(Relaxed) {
                    break;
                }
                if Instant::now() < next {
                    continue;
                }
                next += Duration::from_secs(1);
                let n: u64 = done.iter().map(|d| d.load(Relaxed)).sum();
                let elapsed = started.elapsed().as_secs_f64();
                let (fraction, what) = match total {
                    Total::Requests(t) => (n as f64 / t.max(1) as f64, format!("{n}/{t} requests")),
                    Total::Time(d) => (elapsed / d.as_secs_f64(), format!("{n} requests")),
                };
                let _ = write!(std::io::stderr(), "\r\x1b[Kbench {} {what}, {elapsed:.0} s", bar(fraction));
            }
            let _ = write!(std::io::stderr(), "\r\x1b[K");
        });
        Self { stop, handle: Some(handle) }
    }

    /// Stops and clears the line.
    pub fn finish(self) {
        drop(self);
    }
}

impl Drop for Progress {
    fn drop(&mut self) {
        self.stop.store(true, Relaxed);
        if let Some(h) = self.handle.take() {
            h.thread().unpark();
            let _ = h.join();
        }
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_bar_is_clamped() {
        assert_eq!(super::bar(0.5), format!("[{}{}]  50%", "#".repeat(15), "-".repeat(15)));
        assert_eq!(super::bar(7.0), format!("[{}] 100%", "#".repeat(30)));
    }
}
