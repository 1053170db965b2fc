"""The example controller runs, keeps its schedule and prints its summary."""

from __future__ import annotations

import re
import subprocess
import sys

from .conftest import DATA, REPO, die_with_parent

EXAMPLE = REPO / "examples" / "python" / "motion_controller.py"


def run(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, str(EXAMPLE), *args], capture_output=True, text=True, timeout=60,
                          preexec_fn=die_with_parent)


def test_the_controller_plays_a_case_and_summarises(start_daemon) -> None:
    d = start_daemon("controller", wait="spin")
    out = run("--service", d.service, "--case", "6", "--seconds", "0.5")
    assert out.returncode in (0, 1), out.stderr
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
    assert (out.returncode == 1) == (misses > 0), text
    assert 0 <= late <= 500
    assert len(text.splitlines()) == 8  # a summary, nothing per cycle


def test_the_controller_plays_a_file(start_daemon) -> None:
    d = start_daemon("controller-file", platform=str(DATA / "desk6.toml"))
    out = run("--service", d.service, "--trajectory", str(DATA / "p1.csv"), "--seconds", "0.2", "--wait", "spin")
    assert out.returncode in (0, 1), out.stderr
    assert "200 cycles" in out.stdout and "statuses: ok " in out.stdout
    assert not re.search(r"statuses: .*(non_finite|stroke|singular|vertical|short)", out.stdout), out.stdout


def test_the_controller_reports_no_daemon() -> None:
    out = run("--service", "sgp-pytest/nobody-here", "--seconds", "0.1")
    assert out.returncode == 4 and "no sgpd serves" in out.stderr
