//! The stream of `sgp load`: the requests in flight and the check of
//! every answer (sequence, tag, no second answer, bits).

use super::oracle::{same_bits, Oracle};
use std::time::{Duration, Instant};

use hdrhistogram::Histogram;
use sgp_ipc::latency::record;
use sgp_ipc::wire::{flags, ResponseHeader, SampleIn, SampleOut, MAX_IN_FLIGHT, WINDOW};

use crate::exit::Failure;
use sgp_client::client::{Client, SubmitError, WaitError};
use sgp_client::counts::RunCounts;

/// One request in flight.
#[derive(Debug, Clone, Copy)]
pub(super) struct Flight {
    pub(super) seq: u64,
    /// Its samples.
    pub(super) n: usize,
    /// The stream number of its first sample.
    pub(super) first: u64,
    /// Forward kinematics: it said `FK_COLD`.
    pub(super) cold: bool,
    /// Its intended send time.
    pub(super) intended: Instant,
}

pub(super) struct Run {
    pub(super) client: Client,
    pub(super) oracle: Oracle,
    pub(super) window: usize,
    pub(super) timeout: Duration,
    pub(super) reconnect_within: Duration,
    pub(super) report: RunCounts,
    pub(super) requests: u64,
    pub(super) hist: Histogram<u64>,
    /// The stream number of the next sample.
    pub(super) next: u64,
    /// The requests in flight, oldest first: a ring of `MAX_IN_FLIGHT`.
    pub(super) ring: [Option<Flight>; MAX_IN_FLIGHT],
    pub(super) head: usize,
    pub(super) n_in_flight: usize,
    /// The response being checked: its header and a copy of its answers.
    pub(super) got_header: ResponseHeader,
    pub(super) got: Vec<SampleOut>,
    pub(super) first_wrong: Option<String>,
    /// [`Client::server_changes`] at the last answer.
    pub(super) server_changes: u64,
}

impl Run {
    /// Sends one request; false when the daemon went away and could not be reached again.
    pub(super) fn send(&mut self, intended: Instant) -> Result<bool, Failure> {
        let n = self.window;
        let first = self.next;
        let cold = self.oracle.take_start();
        let mut samples = [SampleIn::default(); WINDOW];
        for (j, s) in samples[..n].iter_mut().enumerate() {
            *s = self.oracle.input(first + j as u64);
        }
        self.next += n as u64;
        self.requests += 1;
        self.report.sent += n as u64;
        let request_flags = if cold { flags::FK_COLD } else { 0 };
        match self.client.submit(self.oracle.kind, request_flags, &samples[..n]) {
            Ok(seq) => {
                let pos = (self.head + self.n_in_flight) % MAX_IN_FLIGHT;
                self.ring[pos] = Some(Flight { seq, n, first, cold, intended });
                self.n_in_flight += 1;
                Ok(true)
            }
            Err(SubmitError::DaemonGone { .. }) => {
                // This request and those in flight, which `outage` drops.
                self.report.lost_in_outage += n as u64 + self.samples_in_flight();
                self.outage()
            }
            Err(e) => Err(Failure::runtime(e)),
        }
    }

    /// The samples of the requests in flight.
    pub(super) fn samples_in_flight(&self) -> u64 {
        (0..self.n_in_flight).filter_map(|i| self.ring[(self.head + i) % MAX_IN_FLIGHT]).map(|f| f.n as u64).sum()
    }

    /// Waits for the oldest request in flight and checks its answers (the
    /// expected ones solved now: in the order the daemon solved them).
    pub(super) fn receive(&mut self) -> Result<bool, Failure> {
        let Some(f) = self.ring[self.head].take() else { return Ok(true) };
        self.head = (self.head + 1) % MAX_IN_FLIGHT;
        self.n_in_flight -= 1;
        let n = f.n as u64;
        let (head, got) = (&mut self.got_header, &mut self.got);
        let outcome = self.client.wait_for(f.seq, self.timeout, |h, answers| {
            *head = *h;
            got[..answers.len()].copy_from_slice(answers);
        });
        match outcome {
            Ok(()) => {
                record(&mut self.hist, f.intended.elapsed().as_nanos() as u64);
                let changes = self.client.server_changes();
                if changes != self.server_changes {
                    self.server_changes = changes;
                    self.oracle.new_daemon();
                }
                self.check(&f);
                return Ok(true);
            }
            Err(WaitError::Timeout { .. }) => self.report.lost += n,
            Err(WaitError::Mismatch { .. }) => self.report.misrouted += n,
            Err(WaitError::Duplicate { .. }) => {
                self.report.answered += n;
                self.report.duplicated += n;
            }
            // Another number of answers than samples: none of them is usable.
            Err(WaitError::Count { .. }) => self.report.wrong += n,
            Err(WaitError::DaemonGone { .. }) => {
                self.report.lost_in_outage += n + self.samples_in_flight();
                return self.outage();
            }
            Err(e) => return Err(Failure::runtime(e)),
        }
        self.oracle.lost(&f);
        Ok(true)
    }

    /// Checks the response to `f` (in `got`), counting each sample.
    pub(super) fn check(&mut self, f: &Flight) {
        let h = self.got_header;
        let got = &self.got[..f.n];
        let header_ok = h.kind == self.oracle.kind.code() && h.status == 0;
        let (want, _) = self.oracle.expected(f, &h, got);
        for (j, (g, w)) in got.iter().zip(want).enumerate() {
            self.report.answer(g.status);
            if !(header_ok && same_bits(g, w)) {
                self.report.wrong += 1;
                if self.first_wrong.is_none() {
                    let header = if header_ok { String::new() } else { format!(" (response header {h:?})") };
                    self.first_wrong = Some(format!(
                        "request {}, sample {j} of its window (stream sample {}){header}:\n  got  {g:?}\n  want {w:?}",
                        h.seq,
                        f.first + j as u64
                    ));
                }
            }
        }
    }

    /// The daemon went away: reconnect if allowed. Returns whether to go on.
    pub(super) fn outage(&mut self) -> Result<bool, Failure> {
        self.report.daemon_gone += 1;
        self.ring = [None; MAX_IN_FLIGHT];
        self.n_in_flight = 0;
        if self.reconnect_within.is_zero() {
            return Ok(false);
        }
        let started = Instant::now();
        loop {
            match self.client.reconnect() {
                Ok(()) => {
                    self.report.reconnects += 1;
                    self.oracle.reconnected();
                    return Ok(true);
                }
                Err(e) if started.elapsed() >= self.reconnect_within => {
                    return Err(Failure::runtime(format!("the daemon did not come back: {e}")))
                }
                Err(_) => std::thread::sleep(Duration::from_millis(20)),
            }
        }
    }
}
