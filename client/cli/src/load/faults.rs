//! The fault injectors of `sgp load`: `--never-read` (a client that takes
//! no answer) and `--garbage` (random and noisy requests, each answer
//! checked for the invariants every answer keeps).

use super::oracle::Oracle;
use super::LoadReport;
use std::time::{Duration, Instant};

use sgp_core::Status;
use sgp_ipc::latency::Percentiles;
use sgp_ipc::wire::{flags, Kind, RequestHeader, SampleIn, SampleOut, WINDOW};

use crate::exit::{Failure, OK};
use sgp_client::client::{CallError, Client, SubmitError, WaitError};
use sgp_client::counts::RunCounts;

/// xorshift64*: a small, fast pseudo-random source for the fault injectors.
pub(super) struct Rng(u64);

impl Rng {
    pub(super) fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_f491_4f6c_dd1d)
    }
}

/// `--never-read`: fills the in-flight slots and never takes an answer.
pub(super) fn never_read(client: &mut Client, oracle: &Oracle, window: usize, until: Instant) -> Result<u8, Failure> {
    let samples: Vec<SampleIn> = (0..window as u64).map(|k| oracle.input(k)).collect();
    let request_flags = if oracle.kind == Kind::Fk { flags::FK_COLD } else { 0 };
    let (mut requests, mut sent) = (0u64, 0u64);
    while Instant::now() < until {
        match client.submit(oracle.kind, request_flags, &samples) {
            Ok(_) => {
                requests += 1;
                sent += window as u64;
            }
            Err(SubmitError::TooManyInFlight) => std::thread::sleep(Duration::from_millis(1)),
            Err(e) => return Err(Failure::runtime(e)),
        }
    }
    println!("sent={sent} answered=0 requests={requests} never_read=1");
    Ok(OK)
}

/// Whether a garbage answer keeps the invariants every answer keeps: a
/// known status, `bad_request` exactly when the header is unreadable, the
/// sample's t, finite numbers when ok (lambda zero for fk), zeros when not
/// (but the pose found of `assembly_mode`).
pub(super) fn sane(sent: &SampleIn, r: &SampleOut, header: &RequestHeader, unreadable: bool) -> bool {
    let Some(status) = Status::from_code(r.status) else { return false };
    if r.t.to_bits() != sent.t.to_bits() || unreadable != (status == Status::BadRequest) {
        return false;
    }
    let all = |v: &[f64], p: fn(&f64) -> bool| v.iter().all(p);
    let zero = |v: &f64| *v == 0.0;
    match status {
        Status::Ok => {
            let fk = header.kind == Kind::Fk.code();
            all(&r.a, |v| v.is_finite())
                && all(&r.b, |v| v.is_finite())
                && all(&r.c, |v| v.is_finite())
                && if fk { all(&r.lambda, zero) } else { all(&r.lambda, |v| v.is_finite()) }
        }
        Status::AssemblyMode => all(&r.b, zero) && all(&r.c, zero) && all(&r.lambda, zero),
        _ => all(&r.a, zero) && all(&r.b, zero) && all(&r.c, zero) && all(&r.lambda, zero),
    }
}

/// Special values a garbage sample may carry in one field.
pub(super) const SPECIAL: [f64; 8] = [f64::NAN, f64::INFINITY, f64::NEG_INFINITY, 0.0, -0.0, 1e300, -1e-300, f64::MAX];

/// One garbage sample: random bytes (one time in four), else `base` (a
/// real input of the request's kind) with relative noise of a random
/// scale (2^-52 .. 2^4) on every number, and one time in eight one number
/// replaced by a [`SPECIAL`] value.
pub(super) fn garbage_sample(rng: &mut Rng, base: &SampleIn) -> SampleIn {
    let mut s = *base;
    if rng.next().is_multiple_of(4) {
        s.t = f64::from_bits(rng.next());
        for k in 0..6 {
            s.a[k] = f64::from_bits(rng.next());
            s.b[k] = f64::from_bits(rng.next());
            s.c[k] = f64::from_bits(rng.next());
        }
        return s;
    }
    let scale = (-((rng.next() % 57) as i32) + 4) as f64;
    let noise = |v: &mut f64, rng: &mut Rng| {
        let u = (rng.next() >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0;
        *v *= 1.0 + u * scale.exp2();
    };
    for k in 0..6 {
        noise(&mut s.a[k], rng);
        noise(&mut s.b[k], rng);
        noise(&mut s.c[k], rng);
    }
    if rng.next().is_multiple_of(8) {
        let v = SPECIAL[(rng.next() % SPECIAL.len() as u64) as usize];
        let field = (rng.next() % 19) as usize;
        match field {
            0 => s.t = v,
            1..=6 => s.a[field - 1] = v,
            7..=12 => s.b[field - 7] = v,
            _ => s.c[field - 13] = v,
        }
    }
    s
}

/// `--garbage`: garbage requests ([`garbage_sample`] on `pool`, the real
/// inputs of each kind), each answer checked for its invariants.
pub(super) fn garbage(
    client: &mut Client,
    pool: &[Vec<SampleIn>; 4],
    n: u64,
    until: Option<Instant>,
    timeout: Duration,
    max_window: usize,
    json: bool,
) -> Result<u8, Failure> {
    let mut rng = Rng(0x9e37_79b9_7f4a_7c15 ^ std::process::id() as u64);
    let mut report = RunCounts::default();
    let mut requests = 0u64;
    let started = Instant::now();
    let mut samples = [SampleIn::default(); WINDOW];
    loop {
        if until.map_or(requests >= n, |t| Instant::now() >= t) {
            break;
        }
        let len = 1 + (rng.next() % max_window as u64) as usize;
        let (kind_bits, flag_bits) = (rng.next(), rng.next());
        // Kind codes 1..=4 (inverse, forward, fk, cue) in pool order.
        let known = (kind_bits >> 8) % pool.len() as u64;
        let inputs = &pool[known as usize];
        let from = (rng.next() % inputs.len() as u64) as usize;
        for (j, s) in samples[..len].iter_mut().enumerate() {
            *s = garbage_sample(&mut rng, &inputs[(from + j) % inputs.len()]);
        }
        let mut header = RequestHeader {
            // Mostly a known kind, sometimes any code.
            kind: if kind_bits % 16 == 0 { (kind_bits >> 32) as u32 } else { 1 + known as u32 },
            // Mostly valid flags; one time in 16 any bits, one in 16 both
            // forward-kinematics starts (both refused as bad_request).
            flags: match flag_bits % 16 {
                0 => (flag_bits >> 32) as u32,
                1 => flags::FK_GUESS | flags::FK_COLD,
                _ => {
                    let f = (flag_bits >> 8) as u32 & flags::KNOWN;
                    if f & (flags::FK_GUESS | flags::FK_COLD) == flags::FK_GUESS | flags::FK_COLD {
                        f & !flags::FK_COLD
                    } else {
                        f
                    }
                }
            },
            ..RequestHeader::default()
        };
        for g in &mut header.guess {
            *g = f64::from_bits(rng.next());
        }
        let both = flags::FK_GUESS | flags::FK_COLD;
        let unreadable =
            Kind::from_code(header.kind).is_none() || header.flags & !flags::KNOWN != 0 || header.flags & both == both;
        let sent = &samples[..len];
        let fill = |h: &mut RequestHeader, r: &mut [SampleIn]| {
            h.kind = header.kind;
            h.flags = header.flags;
            h.guess = header.guess;
            r.copy_from_slice(sent);
        };
        report.sent += len as u64;
        requests += 1;
        let checked = client.call_in_place(len, fill, timeout, |h, answers| {
            let head_ok = (h.status == Status::BadRequest.code()) == unreadable && h.kind == header.kind;
            let mut bad = 0u64;
            for (s, r) in sent.iter().zip(answers) {
                report.answer(r.status);
                bad += !(head_ok && sane(s, r, &header, unreadable)) as u64;
            }
            bad
        });
        let len = len as u64;
        match checked {
            Ok(bad) => report.wrong += bad,
            Err(CallError::Wait(WaitError::Timeout { .. })) => report.lost += len,
            Err(CallError::Wait(WaitError::Mismatch { .. })) => report.misrouted += len,
            Err(CallError::Wait(WaitError::Duplicate { .. })) => {
                report.answered += len;
                report.duplicated += len;
            }
            Err(CallError::Wait(WaitError::Count { .. })) => report.wrong += len,
            Err(e) => return Err(Failure::runtime(e)),
        }
    }
    let report = LoadReport {
        counts: report,
        requests,
        kind: "garbage",
        window: max_window,
        round_trip: Percentiles::default(),
        elapsed_s: started.elapsed().as_secs_f64(),
    };
    report.print(json)?;
    Ok(report.exit_code())
}
