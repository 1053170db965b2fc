//! The server's wake-ups: a client that blocks on its response-ready
//! listener puts that listener's id in its request header, and the server
//! notifies exactly that listener after answering. Looking a listener up
//! walks every listener inside iceoryx2, so the keys are cached
//! (preallocated, allocation-free once warm) and a listener that cannot be
//! found is not looked up again for a while.

use std::time::{Duration, Instant};

use iceoryx2::port::notifier::{ListenerKey, Notifier};
use iceoryx2::prelude::{ipc, CallbackProgression};
use sgp_core::alloc_count::foreign;

/// A listener that could not be found is not looked up again for this long
/// (each lookup walks every listener inside iceoryx2, which logs about the
/// half-gone ones of killed clients).
const UNREACHABLE_RETRY: Duration = Duration::from_millis(100);

/// Listener id -> key cache for waking single clients. Preallocated; a
/// client's first request costs one lookup (inside iceoryx2).
#[derive(Debug)]
pub struct Wakers {
    keys: Vec<(u128, ListenerKey)>,
    unreachable: Vec<(u128, Instant)>,
}

impl Wakers {
    /// A cache for `capacity` listeners.
    pub fn new(capacity: usize) -> Self {
        Self { keys: Vec::with_capacity(capacity), unreachable: Vec::with_capacity(capacity) }
    }

    /// Wakes the listener `id`. Returns false when it cannot be reached.
    pub fn wake(&mut self, notifier: &Notifier<ipc::Service>, id: u128) -> bool {
        if let Some(pos) = self.unreachable.iter().position(|(k, _)| *k == id) {
            if self.unreachable[pos].1.elapsed() < UNREACHABLE_RETRY {
                return false;
            }
            self.unreachable.swap_remove(pos);
        }
        for _ in 0..2 {
            if let Some(pos) = self.keys.iter().position(|(k, _)| *k == id) {
                let key = self.keys[pos].1;
                if foreign(|| notifier.notify_single_listener(&key)).is_ok() {
                    return true;
                }
                self.keys.swap_remove(pos); // that listener is gone
            }
            if self.keys.len() == self.keys.capacity() {
                self.keys.clear(); // stale entries of clients that left; rebuilt lazily
            }
            let keys = &mut self.keys;
            let mut found = false;
            foreign(|| {
                notifier.for_each_listener(|m, details| {
                    if details.listener_id.value() == id {
                        keys.push((id, m.listener_key()));
                        found = true;
                        CallbackProgression::Stop
                    } else {
                        CallbackProgression::Continue
                    }
                })
            });
            if !found {
                if self.unreachable.len() == self.unreachable.capacity() {
                    self.unreachable.clear();
                }
                self.unreachable.push((id, Instant::now()));
                return false;
            }
        }
        false
    }
}
