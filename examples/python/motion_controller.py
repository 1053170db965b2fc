#!/usr/bin/env python3
"""A 1 kHz motion controller that gets its feed-forward forces from sgpd.

Every period it takes the next sample of a trajectory (one of the paper's
seven, played in a loop, or a trajectory CSV), asks the daemon for the
actuator forces tau_a (and the joint forces lambda), and would hand them to
the drives. It keeps an absolute-deadline schedule: cycle k is released at
start + k * period; the loop sleeps until shortly before the release and
spins the rest, so that the sleep's wake-up jitter does not delay the cycle.

Nothing is printed per cycle; at the end, a summary: round-trip percentiles,
deadline misses (the answer not back within the period after the release),
cycles that started late, the statuses, the daemon's own service time.

    sgpd --wait spin &
    python examples/python/motion_controller.py --case 3 --seconds 10

Exit codes (the project's table, shared/ipc/src/exit.rs; the reason goes to
stderr whenever the code is not 0):

    0  every answer solved and back within its deadline
    1  some samples infeasible (a status other than ok)
    2  bad usage or input (options, trajectory file)
    3  deadline misses: the latency budget, one period after each release,
       was exceeded (answers later than 10 periods count, as timed out)
    4  could not run: no daemon on the service, or the daemon went away
    5  an answer mis-routed or wrong (another request's seq/tag, or another
       sample's time): the run is not valid

When several apply, the first of 5, 3, 1 is the exit code (all are printed).
"""

from __future__ import annotations

import argparse
import gc
import sys
import time
from collections import Counter

import sgp
from sgp.csvio import read_trajectory
from sgp.latency import format_summary_us
from sgp.pacing import wait_until
from sgp.trajectory import CASE_DURATION, Case, Sample


# Exit codes: shared/ipc/src/exit.rs (3 is "a latency budget exceeded").
OK, INFEASIBLE, BAD_INPUT, DEADLINE_MISSED, RUNTIME, WRONG_ANSWERS = 0, 1, 2, 3, 4, 5


def build_trajectory(a: argparse.Namespace, rate: float) -> list[Sample]:
    """All samples, computed before the loop starts (no work in the loop but the call)."""
    period = 1.0 / rate
    cycles = round(a.seconds * rate)
    if a.trajectory:
        with open(a.trajectory, newline="", encoding="utf-8") as f:
            samples = list(read_trajectory(f, a.trajectory))
        return [samples[k % len(samples)] for k in range(cycles)]
    case = Case(a.case)
    # The case is periodic (2 pi / omega): play it in a loop, time wrapped.
    return [case.sample((k * period) % CASE_DURATION) for k in range(cycles)]


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    src = p.add_mutually_exclusive_group()
    src.add_argument("--case", type=int, default=3, choices=range(1, 8), metavar="1..7",
                     help="one of the paper's seven trajectories (default 3)")
    src.add_argument("--trajectory", metavar="FILE.csv", help="a trajectory CSV, one row per cycle")
    p.add_argument("--service", default=sgp.DEFAULT_SERVICE)
    p.add_argument("--rate", type=float, default=1000.0, help="control rate (Hz, default 1000)")
    p.add_argument("--seconds", type=float, default=5.0, help="how long to run (default 5)")
    p.add_argument("--wait", default="spin", choices=[m.value for m in sgp.WaitMode],
                   help="how to wait for each answer (default spin: the loop sleeps between cycles anyway)")
    p.add_argument("--spin-us", type=float, default=50.0,
                   help="hybrid wait: spin this long before blocking (default 50)")
    p.add_argument("--spin-lead-us", type=float, default=300.0,
                   help="stop sleeping this long before each release and spin (default 300)")
    p.add_argument("--late-us", type=float, default=50.0,
                   help="a cycle that starts more than this after its release is late (default 50)")
    a = p.parse_args()
    sgp.quiet_iceoryx2()
    if not (a.rate > 0 and a.seconds > 0):
        p.error("--rate and --seconds must be > 0")

    period_ns = round(1e9 / a.rate)
    try:
        samples = build_trajectory(a, a.rate)
    except (OSError, sgp.TrajectoryError) as e:
        print(f"error: {e}", file=sys.stderr)
        return BAD_INPUT
    try:
        client = sgp.Client(a.service, a.wait, spin_us=a.spin_us)
    except sgp.SgpError as e:
        print(f"error: {e}", file=sys.stderr)
        return RUNTIME

    n = len(samples)
    rtt_ns = [0] * n
    service_ns = [0] * n
    lateness_ns = [0] * n
    statuses: Counter[sgp.Status] = Counter()
    misses = late = timeouts = wrong = 0
    peak_tau = 0.0
    lead_ns = int(a.spin_lead_us * 1e3)
    late_ns = int(a.late_us * 1e3)
    clock = time.perf_counter_ns
    solve = client.solve
    timeout = 10 * period_ns / 1e9  # wait past the deadline, to measure how late the answer is

    gc.disable()  # no collector pauses inside the loop (the loop allocates little)
    start = clock() + 10 * period_ns
    try:
        for k, s in enumerate(samples):
            release = start + k * period_ns
            wait_until(release, lead_ns, clock)
            t0 = clock()
            lateness_ns[k] = t0 - release
            if t0 - release > late_ns:
                late += 1
            try:
                sol = solve(s.t, s.x, s.xd, s.xdd, timeout)
            except sgp.RequestTimeout:
                timeouts += 1
                misses += 1
                rtt_ns[k] = clock() - t0
                continue
            t1 = clock()
            rtt_ns[k] = t1 - t0
            service_ns[k] = sol.service_ns
            if t1 - release > period_ns:
                misses += 1
            if sol.t != s.t:
                wrong += 1  # the answer to another sample
                continue
            statuses[sol.status] += 1
            if sol.ok:
                # Here a real controller sends sol.tau to the drives as feed-forward.
                peak_tau = max(peak_tau, max(abs(v) for v in sol.tau))
    except sgp.ResponseMismatch as e:
        print(f"error: {e}: the run is not valid (exit {WRONG_ANSWERS})", file=sys.stderr)
        return WRONG_ANSWERS
    except sgp.SgpError as e:
        print(f"error: {e}", file=sys.stderr)
        return RUNTIME
    finally:
        gc.enable()
        client.close()

    wall = (clock() - start) / 1e9
    source = a.trajectory or f"case {a.case} ({Case(a.case).title})"
    print(f"motion controller: {source} at {a.rate:g} Hz for {wall:.2f} s, "
          f"{n} cycles, client wait {a.wait}, service `{a.service}`")
    print(f"round trip (us):      {format_summary_us(rtt_ns)}")
    print(f"daemon service (us):  {format_summary_us([v for v in service_ns if v] or [0])}")
    print(f"release lateness (us): {format_summary_us(lateness_ns)}")
    print(f"deadline misses: {misses} of {n} (answer not back within {period_ns / 1e3:g} us of the "
          f"release; {timeouts} timed out)")
    print(f"late starts: {late} of {n} (started more than {a.late_us:g} us after the release)")
    print("statuses: " + ", ".join(f"{st.label} {c}" for st, c in sorted(statuses.items())))
    print(f"peak |tau|: {peak_tau:.1f} N")
    infeasible = sum(c for st, c in statuses.items() if st is not sgp.Status.OK)
    return verdict(n, wrong, misses, timeouts, period_ns, infeasible)


def verdict(n: int, wrong: int, misses: int, timeouts: int, period_ns: int, infeasible: int) -> int:
    """The exit code; each reason for a non-zero one printed to stderr."""
    codes = []
    if wrong:
        print(f"motion_controller: {wrong} of {n} answers carried another sample's time "
              f"(wrong answers: the run is not valid)", file=sys.stderr)
        codes.append(WRONG_ANSWERS)
    if misses:
        print(f"motion_controller: {misses} deadline misses in {n} cycles (budget: the answer back within "
              f"one period, {period_ns / 1e3:g} us, of the release; {timeouts} timed out after 10 periods)",
              file=sys.stderr)
        codes.append(DEADLINE_MISSED)
    if infeasible:
        print(f"motion_controller: {infeasible} of {n} samples infeasible (see the statuses)", file=sys.stderr)
        codes.append(INFEASIBLE)
    if codes:
        print(f"motion_controller: exit {codes[0]}", file=sys.stderr)
    return codes[0] if codes else OK


if __name__ == "__main__":
    sys.exit(main())
