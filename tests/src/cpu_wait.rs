//! What the machine, not sgp, made a thread wait: its time runnable but not
//! running (the kernel's run-queue wait) and the time the hypervisor ran
//! another guest on a CPU (steal). A timing test on a loaded 2-core
//! virtual machine subtracts these from a lateness before it compares it
//! with a margin, and prints them beside it: a client that is late because
//! its code waited too long is still caught (a sleeping thread is not on a
//! run queue, and steal is bounded by the host), one that was merely not
//! scheduled is not blamed.

use std::fs::File;
use std::io::{Read, Seek, SeekFrom};

/// The calling thread's run-queue wait, read from
/// `/proc/thread-self/schedstat` (its second field, ns). Open it on the
/// thread that it measures.
#[derive(Debug)]
pub struct RunQueueWait {
    file: Option<File>,
    buf: String,
}

impl RunQueueWait {
    /// For the calling thread; a kernel without schedstat reads as 0.
    pub fn of_this_thread() -> Self {
        Self { file: File::open("/proc/thread-self/schedstat").ok(), buf: String::with_capacity(64) }
    }

    /// The thread's run-queue wait so far (ns); 0 without schedstat.
    pub fn read(&mut self) -> u64 {
        let Some(f) = self.file.as_mut() else { return 0 };
        self.buf.clear();
        if f.seek(SeekFrom::Start(0)).is_err() || f.read_to_string(&mut self.buf).is_err() {
            return 0;
        }
        parse_schedstat(&self.buf).unwrap_or(0)
    }
}

/// The run-queue wait (ns) of a schedstat line `run_ns wait_ns slices`.
fn parse_schedstat(line: &str) -> Option<u64> {
    line.split_whitespace().nth(1)?.parse().ok()
}

/// The steal time of every CPU so far (ticks of 1/`ticks_per_second` s),
/// from `/proc/stat`'s `cpuN` lines (the eighth number); empty when
/// unreadable.
pub fn steal_per_cpu() -> Vec<u64> {
    std::fs::read_to_string("/proc/stat").map(|s| parse_steal(&s)).unwrap_or_default()
}

/// The clock ticks per second of `/proc/stat` (USER_HZ).
pub fn ticks_per_second() -> f64 {
    // SAFETY: sysconf has no preconditions.
    let hz = unsafe { libc::sysconf(libc::_SC_CLK_TCK) };
    if hz > 0 {
        hz as f64
    } else {
        100.0
    }
}

/// The largest steal any one CPU had between two [`steal_per_cpu`]
/// readings (ms): an upper bound of the steal that hit any one thread.
pub fn max_steal_ms(before: &[u64], after: &[u64]) -> f64 {
    let ticks = before.iter().zip(after).map(|(b, a)| a.saturating_sub(*b)).max().unwrap_or(0);
    ticks as f64 * 1e3 / ticks_per_second()
}

fn parse_steal(stat: &str) -> Vec<u64> {
    stat.lines()
        .filter(|l| l.starts_with("cpu") && l.as_bytes().get(3).is_some_and(u8::is_ascii_digit))
        .map(|l| l.split_whitespace().nth(8).and_then(|v| v.parse().ok()).unwrap_or(0))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn schedstat_and_stat_lines_parse() {
        assert_eq!(parse_schedstat("123 4567 8\n"), Some(4567));
        assert_eq!(parse_schedstat("garbage"), None);
        let stat = "cpu  901009 995009 168558 148091 2185 0 1274 145439 0 0\n\
                    cpu0 1 2 3 4 5 6 7 40 0 0\n\
                    cpu1 1 2 3 4 5 6 7 50 0 0\n\
                    intr 1 2 3\n";
        assert_eq!(parse_steal(stat), vec![40, 50]);
        assert_eq!(max_steal_ms(&[40, 50], &[41, 53]), 3.0 * 1e3 / ticks_per_second());
    }

    #[test]
    fn this_machine_has_the_files() {
        // A busy loop on this thread: its run-queue wait never goes down.
        let mut w = RunQueueWait::of_this_thread();
        let a = w.read();
        let b = w.read();
        assert!(b >= a);
        assert!(!steal_per_cpu().is_empty(), "no cpuN lines in /proc/stat");
    }
}
