//! The state page: a small shared-memory segment beside a service's
//! iceoryx2 ports, created by the daemon, through which the daemon and its
//! clients skip the wake-ups nobody waits for, without a syscall:
//!
//! - `server_spinning`: the daemon is polling its requests right now, so a
//!   client need not notify its request-ready listener after sending.
//! - one slot per client, holding the client's response-ready listener id
//!   and a `blocked` flag the client raises just before it blocks on that
//!   listener: the daemon notifies a client after answering only when its
//!   flag is up (or when it has no slot: a client that does not use the
//!   page, such as the Python client, is always woken).
//! - per slot, the client's round trips (send to receive) as a histogram of
//!   counters ([`RoundTrips`]), which the daemon's housekeeping thread
//!   reads every statistics period: the round-trip percentiles of the live
//!   statistics, without a field on the wire or a word on the request path
//!   (the client adds to its own counters, the daemon only reads).
//!
//! Both flags follow the same handshake (Dekker's): the side that is about
//! to sleep stores its flag, then a `SeqCst` fence, then looks for work once
//! more; the other side publishes its work (sends the request or response
//! through iceoryx2's queues), then a `SeqCst` fence, then loads the flag.
//! With fences on both sides at least one of them sees the other: either
//! the sleeper finds the work, or the worker sees the flag and notifies. No
//! wake-up is lost; a superfluous one only makes a wait return early.
//!
//! The segment is `/dev/shm/sgp_<hash>.state`, the hash (FNV-1a, 64 bit)
//! of the iceoryx2 prefix of this process's root (see
//! [`crate::service::config`]) and the service name. The daemon creates it
//! (or takes over the one a killed daemon left, with its clients' slots) and
//! removes it when it stops; a client maps it at connect time, and without
//! it (an older daemon, another user) simply notifies every time.

use std::ffi::CString;
use std::io;
use std::ptr::NonNull;
use std::sync::atomic::{fence, AtomicU32, AtomicU64, Ordering};

/// Marks an initialized page of this layout ("sgpstat2": with the round
/// trips; a client of the first layout finds no page and notifies always).
pub const STATE_MAGIC: u64 = u64::from_le_bytes(*b"sgpstat2");
/// Client slots in the page (more clients than this are always notified).
pub const STATE_SLOTS: usize = 128;

/// One client's slot.
#[repr(C)]
#[derive(Debug)]
pub struct ClientSlot {
    /// The process holding the slot (0: free; a dead process's slot is
    /// taken over).
    owner_pid: AtomicU32,
    /// 1 while the client is (about to be) blocked on its listener.
    blocked: AtomicU32,
    /// The client's response-ready listener id, low and high halves.
    listener: [AtomicU64; 2],
}

/// Sub-buckets per octave of the round-trip histogram (its buckets are
/// 1/8 of an octave wide: a percentile read at a bucket's middle is within
/// 6.25 % of the value).
pub const RT_SUB: usize = 8;
/// Buckets of the round-trip histogram: [0, 64) ns, then 8 per octave
/// from 64 ns up (the last also holds everything above 2^37 ns).
pub const RT_BUCKETS: usize = 256;

/// The round-trip bucket of `ns` (nanoseconds).
#[inline]
pub fn rt_bucket(ns: u64) -> usize {
    if ns < 64 {
        return 0;
    }
    // The octave [2^(6+o), 2^(7+o)) and the three bits after the leading one.
    let octave = (63 - ns.leading_zeros() - 6) as usize;
    let sub = ((ns >> (octave + 3)) & 7) as usize;
    (1 + octave * RT_SUB + sub).min(RT_BUCKETS - 1)
}

/// The smallest value (ns) of round-trip bucket `b` (b < [`RT_BUCKETS`]).
pub fn rt_bucket_low(b: usize) -> u64 {
    if b == 0 {
        return 0;
    }
    let (octave, sub) = ((b - 1) / RT_SUB, (b - 1) % RT_SUB);
    ((RT_SUB + sub) as u64) << (octave + 3)
}

/// The middle (ns) of round-trip bucket `b`: what a count in it stands for.
pub fn rt_bucket_mid(b: usize) -> u64 {
    if b == 0 {
        return 32;
    }
    let low = rt_bucket_low(b);
    low + (1u64 << ((b - 1) / RT_SUB + 3)) / 2
}

/// One client's round trips, written by the client only (relaxed atomic
/// adds), read by the daemon's housekeeping: totals since the slot was
/// claimed. They stay after the client gives the slot back (the daemon
/// reads the last of them), until the next client clears them.
#[repr(C)]
#[derive(Debug)]
pub struct RoundTrips {
    /// Which claim of the slot the counters belong to: (pid << 32) | the
    /// claiming process's claim number; 0 while a new claim clears them.
    /// The daemon reads it before and after the counters and keeps the
    /// read only when both are the same and not 0.
    pub epoch: AtomicU64,
    /// Round trips recorded.
    pub count: AtomicU64,
    /// Their sum (ns).
    pub sum_ns: AtomicU64,
    /// The largest since the daemon last took it (the daemon swaps in 0).
    pub max_ns: AtomicU64,
    /// Counts per bucket ([`rt_bucket`]).
    pub buckets: [AtomicU64; RT_BUCKETS],
}

impl RoundTrips {
    /// Zeroes the counters under a new `epoch` (the claim's).
    fn start(&self, epoch: u64) {
        self.epoch.store(0, Ordering::SeqCst);
        self.clear();
        self.epoch.store(epoch, Ordering::SeqCst);
    }

    fn clear(&self) {
        self.count.store(0, Ordering::Relaxed);
        self.sum_ns.store(0, Ordering::Relaxed);
        self.max_ns.store(0, Ordering::Relaxed);
        for b in &self.buckets {
            b.store(0, Ordering::Relaxed);
        }
    }
}

/// The page's layout. The slots come first and stay small: the daemon's
/// request thread scans them after each answer ([`StateMap::wants_wake`]);
/// the round trips, read once a period, lie after them.
#[repr(C)]
#[derive(Debug)]
pub struct StatePage {
    magic: AtomicU64,
    /// 1 while the daemon polls for requests without blocking.
    server_spinning: AtomicU32,
    /// The daemon's process id.
    server_pid: AtomicU32,
    slots: [ClientSlot; STATE_SLOTS],
    round_trips: [RoundTrips; STATE_SLOTS],
}

/// The segment's name for `service` in this process's iceoryx2 root.
pub fn segment_name(service: &str) -> String {
    segment_name_in(&crate::service::config(), service)
}

/// The segment's name for `service` under iceoryx2 configuration `config`.
pub fn segment_name_in(config: &iceoryx2::config::Config, service: &str) -> String {
    let key = format!("{}\u{0}{service}", config.global.prefix);
    let hash = key.bytes().fold(0xcbf2_9ce4_8422_2325u64, |h, b| (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3));
    format!("/sgp_{hash:016x}.state")
}

/// Removes the segment of `service` under `config` (what a killed daemon
/// left), if any.
pub fn unlink_in(config: &iceoryx2::config::Config, service: &str) {
    if let Ok(name) = CString::new(segment_name_in(config, service)) {
        // SAFETY: a valid C string.
        unsafe { libc::shm_unlink(name.as_ptr()) };
    }
}

/// A mapping of the page: the daemon's (which removes the segment when
/// dropped) or a client's.
#[derive(Debug)]
pub struct StateMap {
    page: NonNull<StatePage>,
    /// The segment's name, when this mapping removes it on drop (the daemon's).
    owned: Option<CString>,
}

// SAFETY: the page is only accessed through atomics.
unsafe impl Send for StateMap {}
// SAFETY: as above.
unsafe impl Sync for StateMap {}

fn map(name: &CString, create: bool) -> io::Result<NonNull<StatePage>> {
    let size = std::mem::size_of::<StatePage>();
    let flags = if create { libc::O_CREAT | libc::O_RDWR } else { libc::O_RDWR };
    // SAFETY: a valid C string; the descriptor is closed below.
    let fd = unsafe { libc::shm_open(name.as_ptr(), flags, 0o600) };
    if fd < 0 {
        return Err(io::Error::last_os_error());
    }
    let result = (|| {
        // SAFETY: fd is open; st is plain data filled by fstat.
        let mut st: libc::stat = unsafe { std::mem::zeroed() };
        if unsafe { libc::fstat(fd, &mut st) } != 0 {
            return Err(io::Error::last_os_error());
        }
        if (st.st_size as usize) < size {
            if !create {
                return Err(io::Error::new(io::ErrorKind::InvalidData, "the state page is too small"));
            }
            // SAFETY: fd is open for writing.
            if unsafe { libc::ftruncate(fd, size as libc::off_t) } != 0 {
                return Err(io::Error::last_os_error());
            }
        }
        // SAFETY: mapping `size` bytes of an open, large enough shared object.
        let p = unsafe {
            libc::mmap(std::ptr::null_mut(), size, libc::PROT_READ | libc::PROT_WRITE, libc::MAP_SHARED, fd, 0)
        };
        if p == libc::MAP_FAILED {
            return Err(io::Error::last_os_error());
        }
        NonNull::new(p.cast::<StatePage>()).ok_or_else(|| io::Error::other("mmap returned null"))
    })();
    // SAFETY: fd is open and not used after this.
    unsafe { libc::close(fd) };
    result
}

fn name_of(service: &str) -> io::Result<CString> {
    CString::new(segment_name(service)).map_err(|_| io::Error::new(io::ErrorKind::InvalidInput, "NUL in the name"))
}

/// Whether process `pid` is alive (a slot of a dead one may be taken over).
fn alive(pid: u32) -> bool {
    // SAFETY: signal 0 only checks for the process.
    let r = unsafe { libc::kill(pid as libc::pid_t, 0) };
    r == 0 || io::Error::last_os_error().raw_os_error() != Some(libc::ESRCH)
}

impl StateMap {
    /// The daemon's side: creates the page of `service` (a fresh one is
    /// zero-filled by the kernel; one a killed daemon left keeps its
    /// clients' slots), marks it, not spinning.
    pub fn create(service: &str) -> io::Result<Self> {
        let name = name_of(service)?;
        let page = map(&name, true)?;
        let me = Self { page, owned: Some(name) };
        let p = me.page();
        p.server_spinning.store(0, Ordering::SeqCst);
        p.server_pid.store(std::process::id(), Ordering::Relaxed);
        p.magic.store(STATE_MAGIC, Ordering::SeqCst);
        Ok(me)
    }

    /// A client's side: maps the page of `service` that its daemon created.
    pub fn open(service: &str) -> io::Result<Self> {
        let page = map(&name_of(service)?, false)?;
        let me = Self { page, owned: None };
        if me.page().magic.load(Ordering::SeqCst) != STATE_MAGIC {
            return Err(io::Error::new(io::ErrorKind::InvalidData, "the state page has another layout"));
        }
        Ok(me)
    }

    fn page(&self) -> &StatePage {
        // SAFETY: a live mapping of a StatePage (only atomics in it).
        unsafe { self.page.as_ref() }
    }

    /// The daemon: whether it is polling (true) or about to block (false).
    /// Before blocking, store false and then look for requests once more
    /// (the store is followed by a `SeqCst` fence).
    #[inline]
    pub fn set_spinning(&self, spinning: bool) {
        self.page().server_spinning.store(spinning as u32, Ordering::SeqCst);
        fence(Ordering::SeqCst);
    }

    /// A client, after sending: whether the daemon polls right now (then it
    /// needs no request-ready notify). A `SeqCst` fence comes first.
    #[inline]
    pub fn server_spinning(&self) -> bool {
        fence(Ordering::SeqCst);
        self.page().server_spinning.load(Ordering::SeqCst) == 1
    }

    /// A client: takes a slot for its response-ready listener `listener`
    /// (a free one, or one whose process is gone). None when all are taken.
    ///
    /// A slot whose round trips the daemon has read to the end (epoch 0:
    /// [`StateMap::retire_round_trips`]) goes first, so that a new claim
    /// does not clear counts the daemon has not read yet.
    pub fn claim(&self, listener: u128) -> Option<usize> {
        let pid = std::process::id();
        let p = self.page();
        let order = (0..STATE_SLOTS)
            .filter(|&i| p.round_trips[i].epoch.load(Ordering::Acquire) == 0)
            .chain((0..STATE_SLOTS).filter(|&i| p.round_trips[i].epoch.load(Ordering::Acquire) != 0));
        for i in order {
            let s = &p.slots[i];
            let owner = s.owner_pid.load(Ordering::Acquire);
            if (owner == 0 || !alive(owner))
                && s.owner_pid.compare_exchange(owner, pid, Ordering::AcqRel, Ordering::Acquire).is_ok()
            {
                s.blocked.store(0, Ordering::SeqCst);
                static CLAIMS: AtomicU32 = AtomicU32::new(0);
                let epoch = u64::from(pid) << 32 | u64::from(CLAIMS.fetch_add(1, Ordering::Relaxed).wrapping_add(1));
                self.page().round_trips[i].start(epoch);
                s.listener[0].store(listener as u64, Ordering::SeqCst);
                s.listener[1].store((listener >> 64) as u64, Ordering::SeqCst);
                return Some(i);
            }
        }
        None
    }

    /// A client: gives its slot back.
    pub fn release(&self, slot: usize) {
        if let Some(s) = self.page().slots.get(slot) {
            s.listener[0].store(0, Ordering::SeqCst);
            s.listener[1].store(0, Ordering::SeqCst);
            s.blocked.store(0, Ordering::SeqCst);
            s.owner_pid.store(0, Ordering::Release);
        }
    }

    /// A client: raises (before blocking; then look for the response once
    /// more) or lowers its `blocked` flag. A `SeqCst` fence follows.
    #[inline]
    pub fn set_blocked(&self, slot: usize, blocked: bool) {
        if let Some(s) = self.page().slots.get(slot) {
            s.blocked.store(blocked as u32, Ordering::SeqCst);
            fence(Ordering::SeqCst);
        }
    }

    /// A client: one round trip of `ns` (nanoseconds) in slot `slot`'s
    /// histogram. Relaxed adds to memory only this client writes; no fence.
    #[inline]
    pub fn record_round_trip(&self, slot: usize, ns: u64) {
        if let Some(r) = self.page().round_trips.get(slot) {
            r.count.fetch_add(1, Ordering::Relaxed);
            r.sum_ns.fetch_add(ns, Ordering::Relaxed);
            r.max_ns.fetch_max(ns, Ordering::Relaxed);
            r.buckets[rt_bucket(ns)].fetch_add(1, Ordering::Relaxed);
        }
    }

    /// The daemon's housekeeping: slot `slot`'s round trips (read
    /// [`RoundTrips::epoch`] before and after the counters).
    pub fn round_trips(&self, slot: usize) -> &RoundTrips {
        &self.page().round_trips[slot]
    }

    /// The daemon's housekeeping, after reading slot `slot`'s round trips of
    /// `epoch`: when the slot's client is gone (the slot free, or its
    /// process dead) they are final: marks them read (epoch 0) unless a
    /// new claim came meanwhile. Returns whether it did.
    pub fn retire_round_trips(&self, slot: usize, epoch: u64) -> bool {
        let p = self.page();
        let owner = p.slots[slot].owner_pid.load(Ordering::Acquire);
        (owner == 0 || !alive(owner))
            && p.round_trips[slot].epoch.compare_exchange(epoch, 0, Ordering::AcqRel, Ordering::Acquire).is_ok()
    }

    /// The daemon, after sending a response to the client whose listener is
    /// `listener`: whether to notify it (its flag is up, or it has no slot).
    /// A `SeqCst` fence comes first. Allocation-free.
    #[inline]
    pub fn wants_wake(&self, listener: u128) -> bool {
        fence(Ordering::SeqCst);
        let (lo, hi) = (listener as u64, (listener >> 64) as u64);
        for s in &self.page().slots {
            if s.listener[0].load(Ordering::SeqCst) == lo && s.listener[1].load(Ordering::SeqCst) == hi {
                return s.blocked.load(Ordering::SeqCst) == 1;
            }
        }
        true
    }
}

impl Drop for StateMap {
    fn drop(&mut self) {
        if let Some(name) = &self.owned {
            // Clients mapping it still notify (never spinning), then find a
            // new page when they reconnect.
            self.page().server_spinning.store(0, Ordering::SeqCst);
            // SAFETY: a valid C string.
            unsafe { libc::shm_unlink(name.as_ptr()) };
        }
        // SAFETY: unmapping our own mapping of this size.
        unsafe { libc::munmap(self.page.as_ptr().cast(), std::mem::size_of::<StatePage>()) };
    }
}

/// What the daemon's loop does after a poll that found no request.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Idle {
    /// Poll again (the page says it polls).
    Spin,
    /// The page now says it will block: poll once more before blocking.
    Recheck,
    /// Block on the request-ready listener (a wait slice at most).
    Block,
}

/// The daemon's side of the request handshake: keeps the page's
/// `server_spinning` flag in step with what the loop does.
#[derive(Debug, Default)]
pub struct Idler {
    spinning: bool,
}

impl Idler {
    /// A loop that has not polled yet (the flag is down).
    pub fn new() -> Self {
        Self::default()
    }

    /// After a poll found nothing: `blocks` is the wait policy's verdict.
    /// The first time it says block, the flag is lowered and [`Idle::Recheck`]
    /// returned: the loop must poll once more (a client that sent just
    /// before saw the flag still up and did not notify).
    #[inline]
    pub fn step(&mut self, state: &StateMap, blocks: bool) -> Idle {
        match (blocks, self.spinning) {
            (true, true) => {
                state.set_spinning(false);
                self.spinning = false;
                Idle::Recheck
            }
            (true, false) => Idle::Block,
            (false, spinning) => {
                if !spinning {
                    state.set_spinning(true);
                    self.spinning = true;
                }
                Idle::Spin
            }
        }
    }
}

/// A client's side of the page: its mapping and its slot (given back when
/// dropped). Without a page (an older daemon) or a slot (all taken), the
/// client notifies and is notified every time, as if the daemon never spun.
#[derive(Debug)]
pub struct ClientState {
    map: StateMap,
    slot: Option<usize>,
}

impl ClientState {
    /// Maps the page of `service`; takes a slot, with `listener` when the
    /// client blocks on one (a spinning client, listener 0, is never
    /// notified: its slot holds its round trips only).
    pub fn open(service: &str, listener: Option<u128>) -> io::Result<Self> {
        let map = StateMap::open(service)?;
        let slot = map.claim(listener.unwrap_or(0));
        Ok(Self { map, slot })
    }

    /// After a response: its round trip (ns) into this client's slot.
    #[inline]
    pub fn record_round_trip(&self, ns: u64) {
        if let Some(k) = self.slot {
            self.map.record_round_trip(k, ns);
        }
    }

    /// After sending: whether the daemon polls right now (no notify needed).
    #[inline]
    pub fn server_spinning(&self) -> bool {
        self.map.server_spinning()
    }

    /// Raises (before blocking; then look for the response once more) or
    /// lowers this client's `blocked` flag. False when it has no slot (the
    /// daemon then notifies it anyway).
    #[inline]
    pub fn set_blocked(&self, blocked: bool) -> bool {
        match self.slot {
            Some(k) => {
                self.map.set_blocked(k, blocked);
                true
            }
            None => false,
        }
    }

    /// Its slot, if it has one.
    pub fn slot(&self) -> Option<usize> {
        self.slot
    }
}

impl Drop for ClientState {
    fn drop(&mut self) {
        if let Some(k) = self.slot {
            self.map.release(k);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn service(name: &str) -> String {
        format!("sgp-test/state/{}/{name}", std::process::id())
    }

    #[test]
    fn the_slots_fit_in_a_page_and_names_differ_by_service() {
        // What the request thread scans: the header and the slots.
        assert!(std::mem::offset_of!(StatePage, round_trips) <= 4096);
        assert_ne!(segment_name("a"), segment_name("b"));
        assert!(segment_name("sgp/inverse-dynamics").starts_with("/sgp_"));
    }

    #[test]
    fn the_flags_cross_between_mappings() {
        let s = service("flags");
        assert!(StateMap::open(&s).is_err(), "no page before the daemon");
        let daemon = StateMap::create(&s).unwrap();
        let client = StateMap::open(&s).unwrap();
        assert!(!client.server_spinning());
        daemon.set_spinning(true);
        assert!(client.server_spinning());
        let listener = 0x1234_5678_9abc_def0_1122_3344_5566_7788u128;
        // No slot: always woken.
        assert!(daemon.wants_wake(listener));
        let slot = client.claim(listener).unwrap();
        assert!(!daemon.wants_wake(listener), "a spinning client is not woken");
        client.set_blocked(slot, true);
        assert!(daemon.wants_wake(listener));
        assert!(daemon.wants_wake(listener ^ 1), "another listener has no slot");
        client.set_blocked(slot, false);
        assert!(!daemon.wants_wake(listener));
        // A second client of this process gets another slot; a released one is reused.
        let other = client.claim(7).unwrap();
        assert_ne!(other, slot);
        client.release(slot);
        assert!(daemon.wants_wake(listener));
        // (Once the daemon has read its round trips to the end.)
        assert!(daemon.retire_round_trips(slot, client.round_trips(slot).epoch.load(Ordering::SeqCst)));
        assert_eq!(client.claim(9), Some(slot));
        drop(daemon);
        assert!(!client.server_spinning(), "a stopped daemon does not spin");
        assert!(StateMap::open(&s).is_err(), "the daemon removed it");
    }

    /// The request handshake under contention, in one process: a "daemon"
    /// thread polls a one-slot queue through [`Idler`] and blocks (on a
    /// notified flag, for at most 2 ms) after a few empty polls; a "client"
    /// thread puts a numbered request in and notifies unless the page says
    /// the daemon polls (then it records the number as skipped). A lost
    /// wake-up is a block that timed out with a request in the queue whose
    /// notify the client skipped: no one would ever wake the daemon for it.
    /// (A request whose notify is merely late, its client preempted between
    /// the send and the notify on a loaded machine, is not one.) Hundreds
    /// of thousands of hand-overs, each side at full speed.
    #[test]
    fn no_wake_up_is_lost_at_the_hand_over() {
        use std::sync::atomic::AtomicBool;
        use std::sync::Arc;
        use std::time::{Duration, Instant};
        let s = service("handshake");
        let daemon = Arc::new(StateMap::create(&s).unwrap());
        let client = StateMap::open(&s).unwrap();
        // The queue holds the number of the request in it (0: empty).
        let queue = Arc::new(AtomicU64::new(0));
        let skipped_notify = Arc::new(AtomicU64::new(0));
        let notified = Arc::new(AtomicBool::new(false));
        let stop = Arc::new(AtomicBool::new(false));
        let blocks_seen = Arc::new(AtomicU64::new(0));
        let server = {
            let (daemon, queue, notified, stop) = (daemon.clone(), queue.clone(), notified.clone(), stop.clone());
            let blocks_seen = blocks_seen.clone();
            let skipped_notify = skipped_notify.clone();
            std::thread::spawn(move || {
                let mut idler = Idler::new();
                let (mut idle, mut lost, mut blocks, mut skipped_checks) = (0u32, 0u64, 0u64, 0u64);
                while !stop.load(Ordering::SeqCst) {
                    if queue.swap(0, Ordering::SeqCst) != 0 {
                        idle = 0;
                        continue;
                    }
                    idle += 1;
                    match idler.step(&daemon, idle > 3) {
                        Idle::Spin => std::hint::spin_loop(),
                        Idle::Recheck => skipped_checks += 1,
                        Idle::Block => {
                            blocks += 1;
                            blocks_seen.store(blocks, Ordering::Relaxed);
                            let until = Instant::now() + Duration::from_millis(2);
                            let woken = loop {
                                if notified.swap(false, Ordering::SeqCst) {
                                    break true;
                                }
                                if Instant::now() >= until {
                                    break false;
                                }
                                std::hint::spin_loop();
                            };
                            let waiting = queue.load(Ordering::SeqCst);
                            if !woken && waiting != 0 && skipped_notify.load(Ordering::SeqCst) == waiting {
                                lost += 1;
                            }
                        }
                    }
                }
                (lost, blocks, skipped_checks)
            })
        };
        let (mut sent, mut skipped) = (0u64, 0u64);
        // At least 600 ms, and on until both sides of the hand-over have
        // been reached often (a loaded machine may starve a thread for a
        // while), 30 s at most.
        let started = Instant::now();
        let reached = |sent: u64, skipped: u64| {
            skipped > 100 && sent - skipped > 100 && blocks_seen.load(Ordering::Relaxed) > 100
        };
        while started.elapsed() < Duration::from_millis(600)
            || (!reached(sent, skipped) && started.elapsed() < Duration::from_secs(30))
        {
            // One request at a time: wait until the previous one was taken.
            while queue.load(Ordering::SeqCst) != 0 {
                std::hint::spin_loop();
            }
            sent += 1;
            queue.store(sent, Ordering::SeqCst);
            if client.server_spinning() {
                skipped += 1;
                skipped_notify.store(sent, Ordering::SeqCst);
            } else {
                notified.store(true, Ordering::SeqCst);
            }
            // Vary the gap so that requests land on every phase of the hand-over.
            for _ in 0..(sent % 64) {
                std::hint::spin_loop();
            }
        }
        stop.store(true, Ordering::SeqCst);
        notified.store(true, Ordering::SeqCst);
        let (lost, blocks, rechecks) = server.join().unwrap();
        eprintln!("{sent} requests, {skipped} notifies skipped, {blocks} blocks, {rechecks} rechecks: {lost} lost");
        assert!(skipped > 0 && skipped < sent && blocks > 100, "both sides of the hand-over must be reached");
        assert_eq!(lost, 0, "{lost} wake-ups lost");
    }

    #[test]
    fn a_dead_process_slot_is_taken_over() {
        let s = service("dead");
        let daemon = StateMap::create(&s).unwrap();
        // A process that has exited: its slot is free for the next client.
        let mut child = std::process::Command::new("true").spawn().unwrap();
        let dead = child.id();
        child.wait().unwrap();
        let p = daemon.page();
        p.slots[0].owner_pid.store(dead, Ordering::SeqCst);
        p.slots[0].listener[0].store(5, Ordering::SeqCst);
        p.slots[1].owner_pid.store(std::process::id(), Ordering::SeqCst);
        assert_eq!(daemon.claim(11), Some(0));
        assert_eq!(daemon.claim(12), Some(2), "a live process's slot is kept");
    }

    #[test]
    fn round_trips_fall_in_eighth_octave_buckets() {
        assert_eq!((rt_bucket(0), rt_bucket(63), rt_bucket(64), rt_bucket(71), rt_bucket(72)), (0, 0, 1, 1, 2));
        assert_eq!(rt_bucket(127), 8);
        assert_eq!(rt_bucket(128), 9);
        assert_eq!(rt_bucket(u64::MAX), RT_BUCKETS - 1);
        // Every value lies in [low, next low) of its bucket, and the middle
        // within 6.25 % of it.
        let mut v = 1u64;
        while v < 1 << 36 {
            let b = rt_bucket(v);
            assert!(rt_bucket_low(b) <= v && v < rt_bucket_low(b + 1), "{v} in bucket {b}");
            if v >= 64 {
                assert!((rt_bucket_mid(b) as f64 - v as f64).abs() <= 0.0625 * v as f64, "{v}");
            }
            v = v + v / 7 + 1;
        }
        // docs/wire.md, "The state page".
        assert_eq!(std::mem::offset_of!(StatePage, round_trips), 3088);
        assert_eq!(std::mem::size_of::<RoundTrips>(), 2080);
        let s = service("rt");
        let daemon = StateMap::create(&s).unwrap();
        let client = ClientState::open(&s, None).unwrap();
        let k = client.slot().expect("a spinning client has a slot for its round trips");
        assert!(daemon.wants_wake(0x55), "a slot of listener 0 is no one's");
        for ns in [1_000, 2_000, 3_000] {
            client.record_round_trip(ns);
        }
        let r = daemon.round_trips(k);
        let epoch = r.epoch.load(Ordering::SeqCst);
        assert_eq!(epoch >> 32, u64::from(std::process::id()));
        assert_eq!((r.count.load(Ordering::Relaxed), r.sum_ns.load(Ordering::Relaxed)), (3, 6_000));
        assert_eq!(r.max_ns.swap(0, Ordering::Relaxed), 3_000);
        assert_eq!(r.buckets[rt_bucket(2_000)].load(Ordering::Relaxed), 1);
        assert!(!daemon.retire_round_trips(k, epoch), "its client is still there");
        drop(client);
        assert_eq!(r.count.load(Ordering::Relaxed), 3, "kept after the release, for the daemon's last read");
        // Unread counts are not cleared by the next claim: it goes elsewhere.
        let other = ClientState::open(&s, None).unwrap();
        assert_ne!(other.slot(), Some(k));
        assert_eq!(r.count.load(Ordering::Relaxed), 3);
        assert!(daemon.retire_round_trips(k, epoch), "read to the end, its client gone");
        let again = ClientState::open(&s, None).unwrap();
        assert_eq!(again.slot(), Some(k), "a retired slot is claimed first");
        assert_ne!(r.epoch.load(Ordering::SeqCst), 0, "a new claim, a new epoch");
        assert_eq!(r.count.load(Ordering::Relaxed), 0, "cleared by the new claim");
    }
}
