//! What the local client ([`crate::client::Client`], over iceoryx2) and the
//! remote one (`crate::remote::RemoteClient`, over Zenoh) do alike with a
//! request, written once: the closures that fill a request and read its
//! response in place ([`Fill`], [`Read`]), the slots of the requests in
//! flight ([`Slots`]), the header's last words before a send
//! ([`seal`]: seq, tag, the forward-kinematics cold-start rule), the
//! copy of one response ([`Answer`]), where forward kinematics starts
//! ([`FkStart`]), and the methods made of a client's `submit_in_place` and
//! `wait_for` ([`client_calls!`]).

use sgp_ipc::service::MAX_IN_FLIGHT;
use sgp_ipc::wire::{flags, Kind, RequestHeader, ResponseHeader, SampleIn, SampleOut, WINDOW};

/// What fills a request in place: it gets the header (set `kind`, `flags`,
/// `guess`; seq, tag and the listener are the client's) and the samples
/// (zeroed). Every `FnOnce(&mut RequestHeader, &mut [SampleIn])` is one.
pub trait Fill: FnOnce(&mut RequestHeader, &mut [SampleIn]) {}
impl<F: FnOnce(&mut RequestHeader, &mut [SampleIn])> Fill for F {}

/// What reads a response where it lies (its header and one answer per
/// sample sent). Every `FnOnce(&ResponseHeader, &[SampleOut]) -> R` is one.
pub trait Read<R>: FnOnce(&ResponseHeader, &[SampleOut]) -> R {}
impl<R, F: FnOnce(&ResponseHeader, &[SampleOut]) -> R> Read<R> for F {}

/// The [`Fill`] of a request of `kind` with `request_flags`, its samples
/// copied from `samples`.
pub fn copying(kind: Kind, request_flags: u32, samples: &[SampleIn]) -> impl Fill + '_ {
    move |h: &mut RequestHeader, out: &mut [SampleIn]| {
        h.kind = kind.code();
        h.flags = request_flags;
        out.copy_from_slice(samples);
    }
}

/// A request in flight: its sequence number is its name.
pub(crate) trait Flight {
    /// The request's sequence number.
    fn seq(&self) -> u64;
}

/// Why a request cannot be sent before anything is lent or sent.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum NoRoom {
    /// 1 to [`WINDOW`] samples, not this many.
    WindowSize(usize),
    /// [`MAX_IN_FLIGHT`] requests are in flight.
    Full,
}

/// The requests in flight, one slot each (up to [`MAX_IN_FLIGHT`]).
pub(crate) struct Slots<T>(pub(crate) [Option<T>; MAX_IN_FLIGHT]);

impl<T: Flight> Slots<T> {
    /// No request in flight.
    pub(crate) fn new() -> Self {
        Self(std::array::from_fn(|_| None))
    }

    /// A free slot for a request of `n` samples.
    pub(crate) fn room(&self, n: usize) -> Result<usize, NoRoom> {
        if n == 0 || n > WINDOW {
            return Err(NoRoom::WindowSize(n));
        }
        self.0.iter().position(Option::is_none).ok_or(NoRoom::Full)
    }

    /// The slot of request `seq`.
    pub(crate) fn find(&self, seq: u64) -> Option<usize> {
        self.0.iter().position(|f| f.as_ref().is_some_and(|f| f.seq() == seq))
    }

    /// The requests in flight.
    pub(crate) fn iter(&self) -> impl Iterator<Item = &T> {
        self.0.iter().flatten()
    }

    /// Their sequence numbers.
    pub(crate) fn seqs(&self) -> Vec<u64> {
        self.iter().map(T::seq).collect()
    }

    /// The oldest one's.
    pub(crate) fn oldest(&self) -> Option<u64> {
        self.iter().map(T::seq).min()
    }
}

/// The header's last words before a send, after the caller's [`Fill`]: a
/// forward-kinematics request that would start from the daemon's warm start
/// starts cold while that is in doubt (docs/wire.md, "Kinds": the one place
/// this rule lives, for both clients and every caller); then the client's
/// listener, seq and tag.
pub(crate) fn seal(h: &mut RequestHeader, fk_in_doubt: bool, listener_id: [u64; 2], seq: u64, tag: u64) {
    let starts = flags::FK_GUESS | flags::FK_COLD;
    if fk_in_doubt && h.kind == Kind::Fk.code() && h.flags & starts == 0 {
        h.flags |= flags::FK_COLD;
    }
    h.listener_id = listener_id;
    h.seq = seq;
    h.tag = tag;
}

/// Whether the daemon's warm start for this client is in doubt after an
/// outcome: a failure (timeout, bad answer) puts it in doubt, a
/// forward-kinematics answer settles it.
pub(crate) fn fk_in_doubt_after(in_doubt: bool, failed: bool, fk_answered: bool) -> bool {
    failed || (in_doubt && !fk_answered)
}

/// A new tag: the process id in the upper 32 bits, a per-process counter
/// below (every client of this process, local or remote, gets its own).
pub(crate) fn default_tag() -> u64 {
    use std::sync::atomic::{AtomicU32, Ordering};
    static COUNTER: AtomicU32 = AtomicU32::new(0);
    ((std::process::id() as u64) << 32) | COUNTER.fetch_add(1, Ordering::Relaxed) as u64
}

/// Where forward kinematics starts the first sample of a request.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum FkStart {
    /// This client's previous answer (the daemon keeps it; cold the first
    /// time). After a timeout, a failed answer or a reconnect, the client
    /// sends such requests cold instead until a forward-kinematics answer
    /// arrives ([`seal`]): the daemon's state is unknown then
    /// (`docs/wire.md`, "Kinds").
    Previous,
    /// Cold: the platform's home pose, or the derived default.
    Cold,
    /// This pose [x, y, z (m), phi_x, phi_y, phi_z (rad)].
    Guess([f64; 6]),
}

impl FkStart {
    /// The header's flags and guess for this start.
    pub(crate) fn apply(self, h: &mut RequestHeader) {
        match self {
            FkStart::Previous => {}
            FkStart::Cold => h.flags |= flags::FK_COLD,
            FkStart::Guess(x) => {
                h.flags |= flags::FK_GUESS;
                h.guess = x;
            }
        }
    }
}

/// A copy of one response: its header and its answers.
#[derive(Debug, Clone)]
pub struct Answer {
    /// The response header.
    pub header: ResponseHeader,
    len: usize,
    samples: [SampleOut; WINDOW],
}

impl Answer {
    /// A copy of `header` and `samples` (at most [`WINDOW`]).
    pub fn of(header: &ResponseHeader, samples: &[SampleOut]) -> Self {
        let mut out = Self { header: *header, len: samples.len().min(WINDOW), samples: [SampleOut::default(); WINDOW] };
        out.samples[..out.len].copy_from_slice(&samples[..out.len]);
        out
    }

    /// The answers, one per sample sent.
    pub fn samples(&self) -> &[SampleOut] {
        &self.samples[..self.len]
    }
}

/// The methods every client makes of its own `submit_in_place(n, fill)`
/// and `wait_for(seq, timeout, read)` (and its in-flight [`Slots`], field
/// `in_flight`): `in_flight`, `submit`, `wait`, `call_in_place`, and the
/// [`crate::calls::Calls`] primitive. `impl[generics] Type, errors of
/// submit, wait, call`.
macro_rules! client_calls {
    (impl[$($gen:tt)*] $client:ty, $submit:ty, $wait:ty, $call:ty) => {
        impl<$($gen)*> $client {
            /// The sequence numbers in flight.
            pub fn in_flight(&self) -> Vec<u64> {
                self.in_flight.seqs()
            }

            /// Sends one request: `samples` (1 to `WINDOW`) of `kind`,
            /// with `flags`. Returns its sequence number.
            pub fn submit(&mut self, kind: Kind, request_flags: u32, samples: &[SampleIn]) -> Result<u64, $submit> {
                self.submit_in_place(samples.len(), $crate::in_flight::copying(kind, request_flags, samples))
            }

            /// Waits for the oldest request in flight; returns a copy of its response.
            pub fn wait(&mut self, timeout: Duration) -> Result<Answer, $wait> {
                let seq = self.in_flight.oldest().ok_or(<$wait>::NothingInFlight)?;
                self.wait_for(seq, timeout, Answer::of)
            }

            /// The hot-path form: `fill` writes the request of `n` samples,
            /// `read` reads the response where it lies.
            pub fn call_in_place<R>(&mut self, n: usize, fill: impl Fill, timeout: Duration, read: impl Read<R>) -> Result<R, $call> {
                let seq = self.submit_in_place(n, fill)?;
                Ok(self.wait_for(seq, timeout, read)?)
            }
        }

        impl<$($gen)*> $crate::calls::Calls for $client {
            type Error = $call;

            fn call_in_place<R>(&mut self, n: usize, fill: impl Fill, timeout: Duration, read: impl Read<R>) -> Result<R, $call> {
                <$client>::call_in_place(self, n, fill, timeout, read)
            }
        }
    };
}
pub(crate) use client_calls;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn seal_sends_a_warm_fk_request_cold_only_in_doubt() {
        let fk = |start_flags| RequestHeader { kind: Kind::Fk.code(), flags: start_flags, ..Default::default() };
        for (h0, in_doubt, cold) in [
            (fk(0), true, true),
            (fk(0), false, false),
            (fk(flags::FK_GUESS), true, false),
            (RequestHeader { kind: Kind::Inverse.code(), ..Default::default() }, true, false),
        ] {
            let mut h = h0;
            seal(&mut h, in_doubt, [7, 8], 3, 9);
            assert_eq!(h.flags & flags::FK_COLD != 0, cold, "{h0:?} in doubt {in_doubt}");
            assert_eq!((h.listener_id, h.seq, h.tag), ([7, 8], 3, 9));
        }
        assert!(fk_in_doubt_after(false, true, false));
        assert!(!fk_in_doubt_after(true, false, true));
        assert!(fk_in_doubt_after(true, false, false));
        assert!(!fk_in_doubt_after(false, false, false));
    }

    impl Flight for u64 {
        fn seq(&self) -> u64 {
            *self
        }
    }

    /// Free slots are reused, a request is found by its seq, and the
    /// oldest (`wait`'s) is the smallest seq in flight wherever its slot is.
    #[test]
    fn slots_find_requests_and_the_oldest_is_the_first_sent() {
        let mut slots = Slots::<u64>::new();
        assert_eq!(slots.oldest(), None);
        assert_eq!(slots.room(0), Err(NoRoom::WindowSize(0)));
        assert_eq!(slots.room(WINDOW + 1), Err(NoRoom::WindowSize(WINDOW + 1)));
        for seq in [5, 6, 7] {
            let k = slots.room(1).unwrap();
            slots.0[k] = Some(seq);
        }
        // 5 answered: its slot, the first, takes 8.
        slots.0[slots.find(5).unwrap()] = None;
        let k = slots.room(WINDOW).unwrap();
        assert_eq!(k, 0);
        slots.0[k] = Some(8);
        assert_eq!((slots.find(8), slots.find(7), slots.find(5)), (Some(0), Some(2), None));
        assert_eq!(slots.oldest(), Some(6));
        assert_eq!(slots.seqs(), vec![8, 6, 7]);
        while let Ok(k) = slots.room(1) {
            slots.0[k] = Some(100 + k as u64);
        }
        assert_eq!(slots.room(1), Err(NoRoom::Full));
        assert_eq!(slots.iter().count(), MAX_IN_FLIGHT);
    }
}
