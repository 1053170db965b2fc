"""Several clients on one daemon at once, each getting its own answers."""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

import sgp
from sgp.trajectory import Case

from .conftest import SGP, _die_with_parent, sgp as run_sgp

# The Rust client runs longer than the Python ones take to start and finish,
# so that all three are served at once (checked below).
SAMPLES = {"py-a": "3000", "py-b": "3000", "rust": "40000"}


def test_two_python_clients_and_one_rust_client_at_once(start_daemon, tmp_path: Path) -> None:
    d = start_daemon("three", wait="hybrid")
    runs = {
        "py-a": [sys.executable, "-m", "sgp", "solve", "--case", "3", "--wait", "spin"],
        "py-b": [sys.executable, "-m", "sgp", "solve", "--case", "5", "--wait", "event"],
        "rust": [str(SGP), "solve", "--case", "7", "--remote"],
    }
    cases = {"py-a": "3", "py-b": "5", "rust": "7"}
    procs = {}
    outs = {}
    for name, args in runs.items():
        outs[name] = tmp_path / f"{name}.csv"
        procs[name] = subprocess.Popen(
            args + ["--samples", SAMPLES[name], "--service", d.service, "--out", str(outs[name])],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, preexec_fn=_die_with_parent,
        )
    ended: dict[str, float] = {}
    deadline = time.monotonic() + 100
    while len(ended) < len(procs):
        assert time.monotonic() < deadline, f"still running: {set(procs) - set(ended)}"
        for name, p in procs.items():
            if name not in ended and p.poll() is not None:
                ended[name] = time.monotonic()
        time.sleep(0.005)
    results = {name: p.communicate() for name, p in procs.items()}
    for name, p in procs.items():
        assert p.returncode == 0, f"{name}: {results[name][1].decode()}"
    for name, case in cases.items():
        offline = run_sgp("solve", "--case", case, "--samples", SAMPLES[name])
        assert offline.returncode == 0
        assert outs[name].read_bytes() == offline.stdout, f"{name} got answers that are not its own"
    # the Rust client was still being served when both Python clients finished

    assert ended["rust"] > max(ended["py-a"], ended["py-b"]), f"the runs did not overlap: {ended}"

def test_two_clients_in_one_process_interleaved(start_daemon) -> None:
    d = start_daemon("interleaved")
    a = sgp.Client(d.service, "spin")
    b = sgp.Client(d.service, "hybrid")
    assert a.tag != b.tag
    ca, cb = Case(1), Case(2)
    got = []
    for k in range(200):
        sa, sb = ca.sample(k * 0.01), cb.sample(k * 0.01)
        qa = a.submit(sa.t, sa.x, sa.xd, sa.xdd)
        qb = b.submit(sb.t, sb.x, sb.xd, sb.xdd)
        rb, ra = b.wait_response(qb), a.wait_response(qa)
        assert (ra.seq, ra.tag, ra.t) == (qa, a.tag, sa.t)
        assert (rb.seq, rb.tag, rb.t) == (qb, b.tag, sb.t)
        got.append((ra.tau, rb.tau))
    for k, (tau_a, tau_b) in enumerate(got):  # the same as one at a time
        assert a.solve_sample(ca.sample(k * 0.01)).tau == tau_a
        assert a.solve_sample(cb.sample(k * 0.01)).tau == tau_b
    a.close()
    b.close()
