//! Best-effort real-time settings of the request thread: CPU affinity,
//! SCHED_FIFO, mlockall. Each failure is reported (the caller logs it as a
//! warning naming what is missing); none stops the daemon.

use std::io;

/// What could not be set, for a warning.
#[derive(Debug)]
pub struct NotSet {
    /// The setting.
    pub what: String,
    /// The reason, naming the missing permission where that is the cause.
    pub why: String,
}

fn reason(e: io::Error, permission: &str) -> String {
    match e.raw_os_error() {
        Some(libc::EPERM) => format!("{e}: needs {permission}"),
        _ => e.to_string(),
    }
}

/// Restricts the calling thread to the CPUs `cpus` (each < CPU_SETSIZE).
fn set_affinity(what: String, cpus: impl Iterator<Item = usize>) -> Result<(), NotSet> {
    // SAFETY: a zeroed cpu_set_t is the empty set; CPU_SET writes inside it
    // (every index is below CPU_SETSIZE, checked by the callers).
    let rc = unsafe {
        let mut set: libc::cpu_set_t = std::mem::zeroed();
        for c in cpus {
            libc::CPU_SET(c, &mut set);
        }
        libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &set)
    };
    if rc == 0 {
        Ok(())
    } else {
        Err(NotSet { what, why: reason(io::Error::last_os_error(), "CAP_SYS_NICE") })
    }
}

/// Pins the calling thread to `cpu`.
pub fn pin_to_cpu(cpu: usize) -> Result<(), NotSet> {
    let what = format!("CPU affinity {cpu}");
    if cpu >= libc::CPU_SETSIZE as usize {
        return Err(NotSet { what, why: "no such CPU".into() });
    }
    set_affinity(what, std::iter::once(cpu))
}

/// Pins the calling thread to every CPU but `cpu` (for helper threads, so
/// that they never compete with a spinning request thread).
pub fn avoid_cpu(cpu: usize) -> Result<(), NotSet> {
    let n = std::thread::available_parallelism().map_or(1, |n| n.get()).min(libc::CPU_SETSIZE as usize);
    let what = format!("CPU affinity (all but {cpu})");
    if n < 2 {
        return Err(NotSet { what, why: "only one CPU".into() });
    }
    set_affinity(what, (0..n).filter(|&c| c != cpu))
}

/// Makes the calling thread SCHED_FIFO at `priority`.
pub fn set_fifo(priority: i32) -> Result<(), NotSet> {
    let param = libc::sched_param { sched_priority: priority };
    // SAFETY: plain syscall on the calling thread with a valid parameter.
    let rc = unsafe { libc::sched_setscheduler(0, libc::SCHED_FIFO, &param) };
    if rc == 0 {
        Ok(())
    } else {
        Err(NotSet {
            what: format!("SCHED_FIFO priority {priority}"),
            why: reason(io::Error::last_os_error(), "CAP_SYS_NICE or an RLIMIT_RTPRIO of at least that priority"),
        })
    }
}

/// Locks all current and future memory.
pub fn lock_memory() -> Result<(), NotSet> {
    // SAFETY: plain syscall.
    let rc = unsafe { libc::mlockall(libc::MCL_CURRENT | libc::MCL_FUTURE) };
    if rc == 0 {
        Ok(())
    } else {
        let e = io::Error::last_os_error();
        let why = match e.raw_os_error() {
            Some(libc::EPERM) | Some(libc::ENOMEM) => {
                format!("{e}: needs CAP_IPC_LOCK or a larger RLIMIT_MEMLOCK (ulimit -l)")
            }
            _ => e.to_string(),
        };
        Err(NotSet { what: "mlockall".into(), why })
    }
}
