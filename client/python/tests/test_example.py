"""The example controller runs, keeps its schedule and prints its summary."""

from __future__ import annotations

import re
import subprocess
import sys

import pytest

from .conftest import DATA, REPO, die_with_parent

EXAMPLE = REPO / "examples" / "python" / "motion_controller.py"


def run(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, str(EXAMPLE), *args], capture_output=True, text=True, timeout=60,
                          preexec_fn=die_with_parent)


def test_the_controller_plays_a_case_and_summarises(start_daemon) -> None:
    d = start_daemon("controller", wait="spin")
    out = run("--service", d.service, "--case", "6", "--seconds", "0.5")
    assert out.returncode in (0, 3), out.stderr
    text = out.stdout
    assert "500 cycles" in text, text
    for label in ("round trip (us):", "daemon service (us):", "release lateness (us):"):
        line = next(line for line in text.splitlines() if line.startswith(label))
        values = dict(re.findall(r"(p50|p90|p99|p99\.9|max) ([0-9.]+)", line))
        assert list(values) == ["p50", "p90", "p99", "p99.9", "max"], line
        assert float(values["p50"]) <= float(values["p99"]) <= float(values["max"]), line
    misses, timeouts = map(int, re.search(r"deadline misses: (\d+) of 500 .*; (\d+) timed out", text).groups())
    late = int(re.search(r"late starts: (\d+) of 500", text).group(1))
    # a request not answered within 10 periods (a loaded machine) is a timeout and a miss
    assert f"statuses: ok {500 - timeouts}\n" in text, text
    assert timeouts <= misses
    assert (out.returncode == 3) == (misses > 0), text
    if misses:
        assert f"motion_controller: {misses} deadline misses in 500 cycles (budget:" in out.stderr, out.stderr
    assert 0 <= late <= 500
    assert len(text.splitlines()) == 8  # a summary, nothing per cycle


def test_the_controller_plays_a_file(start_daemon) -> None:
    d = start_daemon("controller-file", platform=str(DATA / "desk6.toml"))
    out = run("--service", d.service, "--trajectory", str(DATA / "p1.csv"), "--seconds", "0.2", "--wait", "spin")
    assert out.returncode in (0, 3), out.stderr
    assert "200 cycles" in out.stdout and "statuses: ok " in out.stdout
    assert not re.search(r"statuses: .*(non_finite|stroke|singular|vertical|short)", out.stdout), out.stdout


def test_the_controller_reports_no_daemon() -> None:
    out = run("--service", "sgp-pytest/nobody-here", "--seconds", "0.1")
    assert out.returncode == 4 and "no sgpd serves" in out.stderr


# Runs the example with `sgp.Client.solve` wrapped: MODE slow (every 10th
# answer 1.5 periods late), infeasible (every 10th answer out_of_stroke),
# wrong (every 10th answer for another sample's time), mismatch (the 10th
# call raises ResponseMismatch).
DRIVER = """
import runpy, sys, time
import sgp

mode, example = sys.argv[1], sys.argv[2]
real = sgp.Client.solve
calls = 0

def solve(self, t, x, xd, xdd, timeout=1.0, **kw):
    global calls
    calls += 1
    s = real(self, t, x, xd, xdd, timeout, **kw)
    if calls % 10:
        return s
    if mode == "slow":
        end = time.perf_counter() + 0.0015
        while time.perf_counter() < end:
            pass
        return s
    if mode == "infeasible":
        return s._replace(status=sgp.Status.OUT_OF_STROKE)
    if mode == "wrong":
        return s._replace(t=s.t + 1.0)
    raise sgp.ResponseMismatch(calls, 7, calls + 1, 7)

sgp.Client.solve = solve
sys.argv = [example] + sys.argv[3:]
runpy.run_path(example, run_name="__main__")
"""


def run_wrapped(mode: str, *args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-c", DRIVER, mode, str(EXAMPLE), *args], capture_output=True, text=True,
                          timeout=60, preexec_fn=die_with_parent)


@pytest.mark.parametrize("mode, code, reason", [
    ("slow", 3, r"motion_controller: (\d+) deadline misses in 200 cycles \(budget: the answer back within one "
                r"period, 1000 us, of the release; \d+ timed out after 10 periods\)"),
    ("infeasible", 1, r"motion_controller: (\d+) of 200 samples infeasible"),
    ("wrong", 5, r"motion_controller: (\d+) of 200 answers carried another sample's time"),
    ("mismatch", 5, r"error: response for seq \d+ tag 0x7 arrived for request seq \d+ tag 0x7: the run is not valid \(exit 5\)"),
])
def test_the_exit_code_and_its_reason(start_daemon, mode: str, code: int, reason: str) -> None:
    d = start_daemon(f"controller-{mode}", wait="spin")
    out = run_wrapped(mode, "--service", d.service, "--case", "1", "--seconds", "0.2")
    found = re.search(reason, out.stderr)
    assert found, out.stderr
    if mode != "mismatch":
        # every 10th answer (timed-out requests, on a loaded machine, are not counted)
        assert 1 <= int(found.group(1)) <= 200 and (mode != "slow" or int(found.group(1)) >= 20), out.stderr
    # On a loaded machine real misses can come on top (3 wins over 1, 5 over 3).
    assert out.returncode == code or (mode == "infeasible" and out.returncode == 3), (out.returncode, out.stderr)
    assert f"motion_controller: exit {out.returncode}" in out.stderr or mode == "mismatch", out.stderr
