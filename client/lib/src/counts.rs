//! [`RunCounts`]: what every client run of sgp counts (`sgp load`, `sgp
//! demo`, `sgp bench`, the examples, `scripts/soak.sh` through `sgp load`),
//! in one `key=value` line for scripts ([`fmt::Display`], read back by
//! [`RunCounts::parse_kv`]) and as JSON (serde). [`RunCounts::verdict`] is
//! the one rule of whether a run is valid.

use crate::client::{CallError, WaitError};
use std::fmt;

use serde::{Deserialize, Serialize};
use sgp_core::Status;

/// Number of status codes.
pub const STATUSES: usize = Status::ALL.len();

/// The counts of one client run (or several, added with [`RunCounts::add`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RunCounts {
    /// Requests sent.
    pub sent: u64,
    /// Answers received for their own request (any status).
    pub answered: u64,
    /// Requests with no answer within the timeout while the daemon was alive.
    pub lost: u64,
    /// Second answers to one request.
    pub duplicated: u64,
    /// Answers that carried another request's seq or another client's tag.
    pub misrouted: u64,
    /// Answers whose values differ from what was expected (the offline solve).
    pub wrong: u64,
    /// Requests in flight when the daemon went away (not counted as lost).
    pub lost_in_outage: u64,
    /// Times the daemon went away.
    pub daemon_gone: u64,
    /// Successful reconnects after the daemon went away.
    pub reconnects: u64,
    /// Answers later than the run's deadline (a lost answer counts too).
    pub late_responses: u64,
    /// Paced runs: cycles that started late.
    pub late_starts: u64,
    /// Answers by status, named (`ok`, `non_finite_input`, ...).
    #[serde(with = "by_status_names")]
    pub by_status: [u64; STATUSES],
}

/// Why a run is not valid: some answer was lost, duplicated, mis-routed or
/// wrong. Its exit code is [`sgp_ipc::exit::WRONG_ANSWERS`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("{lost} lost, {duplicated} duplicated, {misrouted} mis-routed, {wrong} wrong answers: the run is not valid")]
pub struct InvalidRun {
    /// Requests lost.
    pub lost: u64,
    /// Second answers.
    pub duplicated: u64,
    /// Mis-routed answers.
    pub misrouted: u64,
    /// Wrong answers.
    pub wrong: u64,
}

impl InvalidRun {
    /// The exit code of an invalid run (5).
    pub const EXIT_CODE: u8 = sgp_ipc::exit::WRONG_ANSWERS;
}

/// Why a `key=value` line is not a [`RunCounts`].
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ParseCountsError {
    /// A field is not `key=value`, or its value not a count.
    #[error("`{0}` is not key=COUNT")]
    Malformed(String),
}

impl RunCounts {
    /// Records an answer with status code `status` (allocation-free).
    #[inline]
    pub fn answer(&mut self, status: u32) {
        self.answered += 1;
        if let Some(c) = self.by_status.get_mut(status as usize) {
            *c += 1;
        }
    }

    /// Records a call that got no usable answer, when it is one these
    /// counts know: a timeout is lost (and late), an answer for another
    /// request mis-routed. Returns false for any other error (the daemon
    /// gone, a send that failed: the caller's to handle).
    pub fn failure(&mut self, e: &CallError) -> bool {
        match e {
            CallError::Wait(WaitError::Timeout { .. }) => {
                self.lost += 1;
                self.late_responses += 1;
            }
            CallError::Wait(WaitError::Mismatch { .. }) => self.misrouted += 1,
            _ => return false,
        }
        true
    }

    /// Answers with status ok.
    pub fn ok(&self) -> u64 {
        self.by_status[Status::Ok.code() as usize]
    }

    /// Answers with a failure status.
    pub fn failed(&self) -> u64 {
        self.by_status.iter().sum::<u64>() - self.ok()
    }

    /// The one rule: a run is valid when nothing was lost, duplicated,
    /// mis-routed or wrong (answers with a failure status are valid answers;
    /// requests lost in a daemon outage are counted apart).
    pub fn verdict(&self) -> Result<(), InvalidRun> {
        match self.lost + self.duplicated + self.misrouted + self.wrong {
            0 => Ok(()),
            _ => Err(InvalidRun {
                lost: self.lost,
                duplicated: self.duplicated,
                misrouted: self.misrouted,
                wrong: self.wrong,
            }),
        }
    }

    /// Adds another run's counts.
    pub fn add(&mut self, o: &RunCounts) {
        for (k, v) in o.pairs() {
            let mine = self.get(&k).unwrap_or(0);
            self.set(&k, mine + v);
        }
    }

    /// Every count with its key, in the order of the text line: the fields,
    /// `failed`, then `status_NAME` per status.
    pub fn pairs(&self) -> Vec<(String, u64)> {
        let mut v: Vec<(String, u64)> = [
            ("sent", self.sent),
            ("answered", self.answered),
            ("lost", self.lost),
            ("duplicated", self.duplicated),
            ("misrouted", self.misrouted),
            ("wrong", self.wrong),
            ("lost_in_outage", self.lost_in_outage),
            ("daemon_gone", self.daemon_gone),
            ("reconnects", self.reconnects),
            ("late_responses", self.late_responses),
            ("late_starts", self.late_starts),
        ]
        .into_iter()
        .map(|(k, v)| (k.to_string(), v))
        .collect();
        v.extend(Status::ALL.iter().map(|s| (format!("status_{}", s.name()), self.by_status[s.code() as usize])));
        v
    }

    fn get(&self, key: &str) -> Option<u64> {
        self.pairs().into_iter().find(|(k, _)| k == key).map(|(_, v)| v)
    }

    /// Sets the count `key` (a key of the text line; `failed` is derived and
    /// not settable); false when there is no such count.
    pub fn set(&mut self, key: &str, v: u64) -> bool {
        let slot = match key {
            "sent" => &mut self.sent,
            "answered" => &mut self.answered,
            "lost" => &mut self.lost,
            "duplicated" => &mut self.duplicated,
            "misrouted" => &mut self.misrouted,
            "wrong" => &mut self.wrong,
            "lost_in_outage" => &mut self.lost_in_outage,
            "daemon_gone" => &mut self.daemon_gone,
            "reconnects" => &mut self.reconnects,
            "late_responses" => &mut self.late_responses,
            "late_starts" => &mut self.late_starts,
            _ => match key.strip_prefix("status_").and_then(Status::from_name) {
                Some(s) => &mut self.by_status[s.code() as usize],
                None => return false,
            },
        };
        *slot = v;
        true
    }

    /// Reads the counts of a `key=value` line (as [`fmt::Display`] writes
    /// it). Keys that are not counts (`failed`, `p50_ns`, ...) are skipped
    /// and returned, for the caller's own fields.
    pub fn parse_kv(line: &str) -> Result<(RunCounts, Vec<(String, String)>), ParseCountsError> {
        let mut c = RunCounts::default();
        let mut rest = Vec::new();
        for field in line.split_whitespace() {
            let (k, v) = field.split_once('=').ok_or_else(|| ParseCountsError::Malformed(field.to_string()))?;
            if c.get(k).is_some() {
                let n = v.parse().map_err(|_| ParseCountsError::Malformed(field.to_string()))?;
                c.set(k, n);
            } else {
                rest.push((k.to_string(), v.to_string()));
            }
        }
        Ok((c, rest))
    }
}

/// The `key=value` line: every count, `failed` (answers with a failure
/// status) after `late_starts`, then `status_NAME=N`.
impl fmt::Display for RunCounts {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (i, (k, v)) in self.pairs().into_iter().enumerate() {
            if i > 0 {
                f.write_str(" ")?;
            }
            write!(f, "{k}={v}")?;
            if k == "late_starts" {
                write!(f, " failed={}", self.failed())?;
            }
        }
        Ok(())
    }
}

/// `by_status` in JSON: an object from status name to count.
mod by_status_names {
    use std::collections::BTreeMap;

    use serde::{de::Error, Deserialize, Deserializer, Serialize, Serializer};
    use sgp_core::Status;

    use super::STATUSES;

    pub fn serialize<S: Serializer>(v: &[u64; STATUSES], s: S) -> Result<S::Ok, S::Error> {
        let m: BTreeMap<&str, u64> = Status::ALL.iter().map(|st| (st.name(), v[st.code() as usize])).collect();
        m.serialize(s)
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<[u64; STATUSES], D::Error> {
        let m = BTreeMap::<String, u64>::deserialize(d)?;
        let mut v = [0; STATUSES];
        for (name, n) in m {
            let st = Status::from_name(&name).ok_or_else(|| D::Error::custom(format!("unknown status `{name}`")))?;
            v[st.code() as usize] = n;
        }
        Ok(v)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> RunCounts {
        let mut c = RunCounts { sent: 10, late_starts: 2, ..RunCounts::default() };
        for s in [0, 0, 0, 1, 3] {
            c.answer(s);
        }
        c
    }

    #[test]
    fn a_failure_counts_as_lost_or_misrouted_or_is_the_callers() {
        use std::time::Duration;
        let mut c = RunCounts::default();
        assert!(c.failure(&CallError::Wait(WaitError::Timeout { seq: 1, after: Duration::from_millis(1) })));
        assert!(c.failure(&CallError::Wait(WaitError::Mismatch { seq: 2, tag: 3, got_seq: 4, got_tag: 5 })));
        assert!(!c.failure(&CallError::Wait(WaitError::DaemonGone { service: "s".into() })));
        assert!(!c.failure(&CallError::Submit(crate::client::SubmitError::TooManyInFlight)));
        assert_eq!((c.lost, c.late_responses, c.misrouted), (1, 1, 1));
        assert_eq!(c, RunCounts { lost: 1, late_responses: 1, misrouted: 1, ..RunCounts::default() });
    }

    #[test]
    fn the_line_has_the_keys_scripts_read_and_reads_back() {
        let c = sample();
        let line = c.to_string();
        for key in ["sent=10 ", "answered=5 ", "lost=0 ", "duplicated=0 ", "misrouted=0 ", "wrong=0 ", "daemon_gone=0 "]
        {
            assert!(line.contains(key), "{key} in {line}");
        }
        assert!(line.contains("failed=2 ") && line.contains("status_ok=3 ") && line.contains("status_out_of_stroke=1"));
        assert!(line.contains("status_non_finite_input=1"), "{line}");
        let (back, rest) = RunCounts::parse_kv(&format!("{line} p50_ns=7")).unwrap();
        assert_eq!(back, c);
        assert_eq!(rest, vec![("failed".to_string(), "2".to_string()), ("p50_ns".to_string(), "7".to_string())]);
        assert!(RunCounts::parse_kv("sent=x").is_err());
    }

    #[test]
    fn the_verdict_fails_on_lost_duplicated_misrouted_or_wrong_only() {
        let c = sample();
        assert!(c.verdict().is_ok(), "failure statuses are valid answers");
        assert!(RunCounts { lost_in_outage: 3, ..c }.verdict().is_ok());
        for bad in [
            RunCounts { lost: 1, ..c },
            RunCounts { duplicated: 1, ..c },
            RunCounts { misrouted: 1, ..c },
            RunCounts { wrong: 1, ..c },
        ] {
            let e = bad.verdict().unwrap_err();
            assert!(e.to_string().contains("not valid"));
        }
        assert_eq!(InvalidRun::EXIT_CODE, 5);
    }

    #[test]
    fn json_names_the_statuses_and_reads_back() {
        let c = sample();
        let json = serde_json::to_string(&c).unwrap();
        assert!(json.contains("\"by_status\":{") && json.contains("\"out_of_stroke\":1"), "{json}");
        assert_eq!(serde_json::from_str::<RunCounts>(&json).unwrap(), c);
        assert!(serde_json::from_str::<RunCounts>(r#"{"by_status":{"nonsense":1}}"#).is_err());
    }

    #[test]
    fn counts_add() {
        let mut a = sample();
        a.add(&sample());
        assert_eq!((a.sent, a.answered, a.ok(), a.failed(), a.late_starts), (20, 10, 6, 4, 4));
    }
}
