"""The in-process solver's speed (``sgp.inverse``) against the Rust window
solver on the same samples, and against the daemon client, in one run
(``scripts/python-native-report.sh`` runs it and prints the table).

Measures, alternating the contenders round by round so that the host's
noise falls on all of them:
- ``sgp.inverse`` on N samples (case 1 repeated; C-ordered float64 arrays;
  ``out=`` preallocated, and without: new arrays each call), 1 and 2
  threads, best of ``--repeat`` calls per round;
- the Rust window solver on the same samples (``window_rate``: solve_window
  in windows of 64, tau, lambda and status stored into preallocated
  arrays), 1 and 2 threads;
- the cost of one call at N = 1 (``--calls`` calls, with ``out=``), and
  the Rust window solver's time for one sample (a window of one);
- the daemon client from Python (``sgp.Client.call_window``, windows of 64,
  and pipelined with ``MAX_IN_FLIGHT`` windows in flight) on the same N
  samples, against a ``sgpd`` this script starts; its answers are checked
  equal to ``sgp.inverse``'s.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time

import numpy as np

import sgp


def load(path: str) -> np.ndarray:
    return np.loadtxt(path, delimiter=",", skiprows=1, dtype=np.float64)


def best_of(f, repeat: int) -> float:
    return best_of_both(f, repeat)[0]


def best_of_both(f, repeat: int) -> tuple[float, float]:
    """The best wall time and the best CPU time of this thread (s): the
    CPU time is what a one-thread call cost, whatever else the host runs."""
    wall, cpu = [], []
    for _ in range(repeat):
        started, c0 = time.perf_counter(), time.thread_time()
        f()
        wall.append(time.perf_counter() - started)
        cpu.append(time.thread_time() - c0)
    return min(wall), min(cpu)


def rust(exe: str, trajectory: str, n: int, threads: str, repeat: int, calls: int = 1) -> list[dict]:
    out = subprocess.run([exe, "--trajectory", trajectory, "--n", str(n), "--threads", threads, "--repeat",
                          str(repeat), "--calls", str(calls)], check=True, capture_output=True, text=True).stdout
    return [json.loads(line) for line in out.splitlines()]


def daemon_rates(sgpd: str, x: np.ndarray, xd: np.ndarray, xdd: np.ndarray, t: np.ndarray,
                 want: np.ndarray) -> dict:
    service = f"sgp-bench-native/{os.getpid()}"
    proc = subprocess.Popen([sgpd, "--service", service, "--wait", "hybrid"], stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)
    try:
        needle = f"sgpd: ready on `{service}`"
        assert proc.stdout is not None
        for line in proc.stdout:
            if needle in line:
                break
        else:
            raise RuntimeError("sgpd exited before it was ready")
        n, w = len(t), sgp.WINDOW
        rows = [(float(t[i]), tuple(x[i]), tuple(xd[i]), tuple(xdd[i])) for i in range(n)]
        windows = [rows[k:k + w] for k in range(0, n, w)]
        sgp.quiet_iceoryx2()
        out: dict = {}
        with sgp.Client(service, wait="hybrid") as c:
            started = time.perf_counter()
            answers = [c.call_window("inverse", win) for win in windows]
            out["call_window_s"] = time.perf_counter() - started
            got = np.array([s.tau for a in answers for s in a])
            out["equal"] = bool(np.array_equal(got, want))
            started = time.perf_counter()
            pending: list[int] = []
            for win in windows:
                if len(pending) == sgp.MAX_IN_FLIGHT:
                    c.wait_window(pending.pop(0))
                pending.append(c.submit_window("inverse", win))
            for seq in pending:
                c.wait_window(seq)
            out["pipelined_s"] = time.perf_counter() - started
        return out
    finally:
        proc.terminate()
        proc.wait(timeout=10)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--trajectory", required=True)
    ap.add_argument("--rust", required=True, help="the window_rate example")
    ap.add_argument("--sgpd", help="sgpd for the daemon client's figures (none: skipped)")
    ap.add_argument("--n", type=int, default=1_000_000)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--calls", type=int, default=200_000, help="calls at N = 1")
    ap.add_argument("--json", help="write every figure here")
    a = ap.parse_args()

    model = sgp.Platform.preset("tsai2000")
    rows = load(a.trajectory)
    reps = -(-a.n // len(rows))
    data = np.tile(rows, (reps, 1))[: a.n]
    t, x, xd, xdd = (np.ascontiguousarray(data[:, 0]), np.ascontiguousarray(data[:, 1:7]),
                     np.ascontiguousarray(data[:, 7:13]), np.ascontiguousarray(data[:, 13:19]))
    out = (np.empty((a.n, 6)), np.empty((a.n, 18)), np.empty(a.n, np.uint32))
    figures: dict[str, list[float]] = {k: [] for k in
                                       ("rust1", "rust2", "py1", "py2", "py1_alloc", "py2_alloc", "rust1_cpu",
                                        "py1_cpu")}
    for _ in range(a.rounds):
        runs = {d["threads"]: d for d in rust(a.rust, a.trajectory, a.n, "1,2", a.repeat)}
        figures["rust1"].append(runs[1]["seconds"])
        figures["rust2"].append(runs[2]["seconds"])
        figures["rust1_cpu"].append(runs[1]["thread_cpu_seconds"])
        wall, cpu = best_of_both(lambda: sgp.inverse(model, x, xd, xdd, t=t, out=out), a.repeat)
        figures["py1_cpu"].append(cpu)
        for k in (1, 2):
            figures[f"py{k}"].append(best_of(lambda: sgp.inverse(model, x, xd, xdd, t=t, out=out, threads=k),
                                             a.repeat))
            figures[f"py{k}_alloc"].append(best_of(lambda: sgp.inverse(model, x, xd, xdd, t=t, threads=k),
                                                   a.repeat))
    assert (out[2] == 0).all()
    # N = 1: a notebook's loop.
    x1, xd1, xdd1, t1 = x[:1].copy(), xd[:1].copy(), xdd[:1].copy(), t[:1].copy()
    o1 = (np.empty((1, 6)), np.empty((1, 18)), np.empty(1, np.uint32))
    per_call = []
    for _ in range(a.rounds):
        started = time.perf_counter()
        for _ in range(a.calls):
            sgp.inverse(model, x1, xd1, xdd1, t=t1, out=o1)
        per_call.append((time.perf_counter() - started) / a.calls)
    alloc_call = best_of(lambda: [sgp.inverse(model, x1, xd1, xdd1) for _ in range(a.calls // 4)], 1) / (a.calls // 4)
    rust_one = min(d["seconds"] for d in rust(a.rust, a.trajectory, 1, "1", a.rounds, a.calls))
    result = {k: min(v) for k, v in figures.items()}
    result.update(n=a.n, simd=sgp.SIMD, per_call_s=min(per_call), per_call_alloc_s=alloc_call, rust_one_s=rust_one)
    if a.sgpd:
        result.update({f"daemon_{k}": v for k, v in daemon_rates(a.sgpd, x, xd, xdd, t, out[0]).items()})
    n = a.n
    print(f"inverse dynamics of N = {n:,} samples (case 1 repeated, tsai2000), window solver build {sgp.SIMD}; "
          f"best of {a.rounds} rounds x {a.repeat} calls (seconds; samples/s)")
    print(f"{'':34} {'1 thread':>22} {'2 threads':>22} {'2 / 1':>7}")
    for label, k in [("Rust window solver (baseline)", "rust"), ("sgp.inverse, out=", "py"),
                     ("sgp.inverse, new arrays", "py_alloc")]:
        k1, k2 = (f"{k}1", f"{k}2") if k != "py_alloc" else ("py1_alloc", "py2_alloc")
        s1, s2 = result[k1], result[k2]
        print(f"{label:34} {s1:9.4f} {n / s1:12,.0f} {s2:9.4f} {n / s2:12,.0f} {s1 / s2:6.2f}x")
    print(f"sgp.inverse out= / Rust, 1 thread: {result['rust1'] / result['py1']:.1%} of Rust's samples/s "
          f"(goal >= 90 %); 2 threads: {result['rust2'] / result['py2']:.1%}; "
          f"sgp.inverse 2 threads / Rust 1 thread: {result['rust1'] / result['py2']:.2f}x (goal >= 1.8x)")
    print(f"one thread, CPU time of the solving thread: Rust {result['rust1_cpu']:.4f} s, sgp.inverse out= "
          f"{result['py1_cpu']:.4f} s: {result['rust1_cpu'] / result['py1_cpu']:.1%} of Rust's samples per CPU second")
    print(f"N = 1: sgp.inverse {result['per_call_s'] * 1e6:.2f} us per call with out= "
          f"({result['per_call_alloc_s'] * 1e6:.2f} us with new arrays); the Rust window solver "
          f"{result['rust_one_s'] * 1e6:.2f} us for one sample: {(result['per_call_s'] - result['rust_one_s']) * 1e6:.2f} "
          f"us of overhead per call ({a.calls:,} calls)")
    if a.sgpd:
        d1, d2 = result["daemon_call_window_s"], result["daemon_pipelined_s"]
        print(f"daemon client (sgp.Client, sgpd --wait hybrid, windows of {sgp.WINDOW}): call_window {d1:.3f} s "
              f"({n / d1:,.0f} samples/s), {sgp.MAX_IN_FLIGHT} in flight {d2:.3f} s ({n / d2:,.0f}/s); "
              f"sgp.inverse 1 thread is {d1 / result['py1']:.0f}x / {d2 / result['py1']:.0f}x faster; "
              f"answers equal: {result['daemon_equal']}")
    if a.json:
        with open(a.json, "w") as f:
            json.dump({"figures": figures, "best": result}, f, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
