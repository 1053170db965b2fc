#!/usr/bin/env python3
"""Round trip of the Python client against the Rust client, one daemon, one run.

Starts ``sgpd`` (unless ``--service`` names a running one), then for each
wait mode runs the Python client (``sgp.Client.solve``, closed loop) and the
Rust client (``client/examples/rust_roundtrip.rs``) against it, alternating,
and prints both sets of percentiles and the ratio Python / Rust. A benchmark,
not a test: it asserts nothing about the numbers.

    cargo build --release && cargo build --release -p sgp-client --example rust_roundtrip
    client/python/.venv/bin/python client/python/bench.py --requests 50000
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import signal
import subprocess
import sys
import time
from pathlib import Path

import sgp
from sgp.latency import summary_us
from sgp.pacing import wait_until
from sgp.trajectory import Case

REPO = Path(__file__).resolve().parents[2]
COLUMNS = ("p50", "p90", "p99", "p99.9", "max")


SPIN_LEAD_NS = 300_000


def python_roundtrip(service: str, wait: str, requests: int, warmup: int, period_us: int) -> dict[str, float]:
    """The Python client's round trip, as the Rust example measures it
    (closed loop, or paced every ``period_us`` like the example controller)."""
    samples = Case(3).samples(201)
    rtt = [0] * requests
    service_ns = [0] * requests
    clock = time.perf_counter_ns
    period_ns = period_us * 1000
    with sgp.Client(service, wait) as c:
        solve = c.solve
        started = time.perf_counter()
        start_ns = clock()
        for k in range(warmup + requests):
            s = samples[k % 201]
            if period_ns:
                wait_until(start_ns + k * period_ns, SPIN_LEAD_NS, clock)
            t0 = clock()
            sol = solve(s.t, s.x, s.xd, s.xdd, 1.0)
            t1 = clock()
            if not sol.ok:
                raise RuntimeError(f"sample {k} answered {sol.status.label}")
            if k >= warmup:
                rtt[k - warmup] = t1 - t0
                service_ns[k - warmup] = sol.service_ns
        wall = time.perf_counter() - started
    out = summary_us(rtt)
    out["service_p50"] = summary_us(service_ns)["p50"]
    out["rate"] = (warmup + requests) / wall
    return out


def rust_roundtrip(binary: Path, service: str, wait: str, requests: int, warmup: int, period_us: int,
                   cpu: int | None) -> dict[str, float]:
    """Runs the Rust example (on ``cpu`` if given); returns its JSON line."""
    out = subprocess.run(
        [str(binary), "--service", service, "--wait", wait, "--requests", str(requests), "--warmup", str(warmup),
         "--period-us", str(period_us)],
        capture_output=True, text=True, timeout=600,
        preexec_fn=None if cpu is None else lambda: os.sched_setaffinity(0, {cpu}),
    )
    if out.returncode != 0:
        raise RuntimeError(f"rust_roundtrip failed: {out.stderr.strip()}")
    return json.loads(out.stdout)


def start_daemon(sgpd: Path, service: str, wait: str, cpu: int | None) -> subprocess.Popen[bytes]:
    pin = [] if cpu is None else ["--cpu", str(cpu)]
    proc = subprocess.Popen([str(sgpd), "--service", service, "--wait", wait, *pin],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    assert proc.stderr is not None
    line = proc.stderr.readline().decode()
    while "ready" not in line:
        if not line:
            raise RuntimeError(f"sgpd exited: {proc.wait()}")
        line = proc.stderr.readline().decode()
    return proc


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--requests", type=int, default=50_000)
    p.add_argument("--warmup", type=int, default=5_000)
    p.add_argument("--modes", default="spin,hybrid", help="client wait modes, comma separated")
    p.add_argument("--rounds", type=int, default=1, help="alternate Python and Rust this many times per mode")
    p.add_argument("--daemon-wait", default="hybrid", choices=["spin", "hybrid", "event"])
    p.add_argument("--service", help="use this running daemon instead of starting one")
    p.add_argument("--pin", action="store_true", help="daemon on CPU 0, both clients on CPU 1")
    p.add_argument("--period-us", type=int, default=0,
                   help="pace the requests, one every PERIOD us like the example controller (0: closed loop)")
    p.add_argument("--rust-bin", type=Path, default=REPO / "target" / "release" / "examples" / "rust_roundtrip")
    a = p.parse_args()
    sgp.quiet_iceoryx2()
    if not a.rust_bin.is_file():
        print(f"error: {a.rust_bin} not found; build it with "
              "`cargo build --release -p sgp-client --example rust_roundtrip`", file=sys.stderr)
        return 2
    daemon = None
    service = a.service
    if service is None:
        service = f"sgp-bench/{os.getpid()}"
        sgpd = Path(os.environ.get("SGPD", REPO / "target" / "release" / "sgpd"))
        daemon = start_daemon(sgpd, service, a.daemon_wait, 0 if a.pin else None)
    client_cpu = 1 if a.pin else None
    if client_cpu is not None:
        os.sched_setaffinity(0, {client_cpu})
    try:
        rows = []
        for mode in a.modes.split(","):
            for r in range(a.rounds):
                py = python_roundtrip(service, mode, a.requests, a.warmup, a.period_us)
                rs = rust_roundtrip(a.rust_bin, service, mode, a.requests, a.warmup, a.period_us, client_cpu)
                rows.append((mode, r, py, rs))
    finally:
        if daemon is not None:
            daemon.send_signal(signal.SIGINT)
            daemon.wait(timeout=10)

    load = os.getloadavg()
    pacing = f"one every {a.period_us} us" if a.period_us else "closed loop"
    print(f"# {a.requests} requests per run after {a.warmup} warm-up, {pacing}, daemon --wait "
          f"{a.daemon_wait if daemon else '(running)'}{', pinned' if a.pin else ''}; "
          f"Python {platform.python_version()}, "
          f"{os.cpu_count()} CPUs, load {load[0]:.2f} {load[1]:.2f}")
    print("| client wait | client | " + " | ".join(COLUMNS) + " | daemon p50 | requests/s |")
    print("|---|---|" + "---|" * len(COLUMNS) + "---|---|")
    for mode, _, py, rs in rows:
        for name, m in (("Python", py), ("Rust", rs)):
            cells = " | ".join(f"{m[c]:.2f}" for c in COLUMNS)
            print(f"| {mode} | {name} | {cells} | {m['service_p50']:.2f} | {m['rate']:.0f} |")
        ratio = " | ".join(f"{py[c] / rs[c]:.2f}x" for c in COLUMNS)
        print(f"| {mode} | Python / Rust | {ratio} | | |")
    print("(microseconds)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
