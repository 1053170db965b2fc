"""The absolute-deadline periodic loop of a motion controller, as the Rust
client's ``sgp_client::pacing``: each cycle is released at its own instant
(start + k * period), never a period after the last one finished, so that
lateness does not accumulate."""

from __future__ import annotations

import time

#: How long before a release the wait stops sleeping and spins (ns): a sleep
#: may end late by a scheduler tick, a spin ends on time.
SPIN_LEAD_NS = 200_000


def wait_until(release_ns: int, lead_ns: int = SPIN_LEAD_NS, clock=time.perf_counter_ns) -> int:
    """Waits until ``clock()`` (ns) reaches ``release_ns``: sleeps until
    ``lead_ns`` before it, then spins. Returns ``clock()`` at the release
    (at or after ``release_ns``; at once when that is past)."""
    now = clock()
    if release_ns - now > lead_ns:
        time.sleep((release_ns - now - lead_ns) / 1e9)
    now = clock()
    while now < release_ns:
        now = clock()
    return now
