"""Several clients on one daemon at once, each getting its own answers."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import sgp
from sgp.trajectory import Case

from .conftest import SGP, die_with_parent, run_sgp

LOOPING_CLIENT = Path(__file__).with_name("looping_client.py")


def test_two_python_clients_and_one_rust_client_at_once(start_daemon, tmp_path: Path) -> None:
    """Two Python clients (spin and event mode) loop over their case; while
    both are in their loop, the Rust client (`sgp solve --remote`) solves its
    case; then the Python clients stop. Everyone's output is the offline
    solve of its own case, bit for bit."""
    d = start_daemon("three", wait="hybrid")
    pys = {}
    for name, wait, case in (("py-a", "spin", 3), ("py-b", "event", 5)):
        out = tmp_path / f"{name}.csv"
        proc = subprocess.Popen(
            [sys.executable, str(LOOPING_CLIENT), d.service, wait, str(case), str(out)],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
            preexec_fn=die_with_parent,
        )
        pys[name] = (proc, case, out)
    for name, (proc, _, _) in pys.items():
        assert proc.stdout is not None
        line = proc.stdout.readline()
        assert line == "running\n", f"{name}: {line!r} {proc.stderr.read() if proc.stderr else ''}"
    # both Python clients are in their loop now
    rust_out = tmp_path / "rust.csv"
    rust = subprocess.run(
        [str(SGP), "solve", "--case", "7", "--samples", "5000", "--remote", "--service", d.service,
         "--out", str(rust_out)],
        capture_output=True, timeout=100, preexec_fn=die_with_parent,
    )
    for name, (proc, _, _) in pys.items():
        assert proc.poll() is None, f"{name} stopped before the Rust client was done"
    assert rust.returncode == 0, rust.stderr.decode()
    for name, (proc, case, out) in pys.items():
        stdout, stderr = proc.communicate(timeout=60)  # closes stdin: stop
        assert proc.returncode == 0, f"{name}: {stderr}"
        passes = int(stdout.split()[-1])
        assert passes >= 2
        offline = run_sgp("solve", "--case", str(case)).stdout.decode().splitlines(keepends=True)
        want = offline[0] + "".join(offline[1:]) * passes
        assert out.read_text() == want, f"{name} got answers that are not its own"
    offline = run_sgp("solve", "--case", "7", "--samples", "5000")
    assert rust_out.read_bytes() == offline.stdout, "the Rust client got answers that are not its own"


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
