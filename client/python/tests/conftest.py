"""Shared fixtures: the real ``sgpd`` and ``sgp`` binaries, unique service
names, a watchdog per test, and daemons that die with the test run."""

from __future__ import annotations

import ctypes
import faulthandler
import itertools
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Iterator

import pytest

REPO = Path(__file__).resolve().parents[3]
DATA = REPO / "tests" / "data"
#: Every test is killed (with a traceback of every thread) after this long.
WATCHDOG_S = float(os.environ.get("SGP_TEST_WATCHDOG_S", "120"))

_services = itertools.count()


def binary(name: str) -> Path:
    """``$SGPD`` / ``$SGP``, else the repository's target/release build."""
    env = os.environ.get(name.upper())
    path = Path(env) if env else REPO / "target" / "release" / name
    if not path.is_file():
        raise RuntimeError(f"{path} not found: run `cargo build --release` first (or set ${name.upper()})")
    return path


SGPD = binary("sgpd")
SGP = binary("sgp")


def unique_service(label: str) -> str:
    """A service name no other test (or test run) uses."""
    return f"sgp-pytest/{os.getpid()}/{next(_services)}/{label}"


def die_with_parent() -> None:
    # PR_SET_PDEATHSIG = 1: the child gets SIGKILL when this process dies,
    # so that a test run killed by its watchdog leaves no daemon behind.
    ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGKILL)


class Daemon:
    """A real ``sgpd`` child process serving ``service``."""

    def __init__(self, service: str, log: Path, wait: str = "hybrid", platform: str | None = None,
                 extra: tuple[str, ...] = ()) -> None:
        self.service = service
        self.log = log
        args = [str(SGPD), "--service", service, "--wait", wait, *extra]
        if platform is not None:
            args += ["--platform", platform]
        self._args = args
        self.proc: subprocess.Popen[bytes] | None = None
        self.killed = False
        self.start()

    def start(self, ready_timeout: float = 15.0) -> None:
        """Starts it and waits until it reports ready."""
        self.killed = False
        with open(self.log, "ab") as log:
            self.proc = subprocess.Popen(self._args, stdout=log, stderr=log, preexec_fn=die_with_parent)
        deadline = time.monotonic() + ready_timeout
        needle = f"sgpd: ready on `{self.service}` (pid {self.proc.pid})".encode()
        while time.monotonic() < deadline:
            if needle in self.log.read_bytes():
                return
            if self.proc.poll() is not None:
                raise RuntimeError(f"sgpd exited with {self.proc.returncode}:\n{self.log.read_text()}")
            time.sleep(0.01)
        self.kill()
        raise RuntimeError(f"sgpd not ready within {ready_timeout} s:\n{self.log.read_text()}")

    def kill(self) -> None:
        """SIGKILL, as a crash would."""
        assert self.proc is not None
        self.proc.kill()
        self.proc.wait(timeout=10)
        self.killed = True

    def stop(self) -> int:
        """SIGINT, then SIGKILL after 5 s; returns the exit code."""
        assert self.proc is not None
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGINT)
            try:
                self.proc.wait(timeout=5)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(timeout=10)
        return self.proc.returncode


@pytest.fixture(autouse=True)
def watchdog() -> Iterator[None]:
    """No test can hang: after WATCHDOG_S the run is aborted with tracebacks."""
    faulthandler.dump_traceback_later(WATCHDOG_S, exit=True)
    yield
    faulthandler.cancel_dump_traceback_later()


@pytest.fixture
def start_daemon(tmp_path: Path) -> Iterator:
    """``start_daemon(label, wait=..., platform=...)`` -> a running :class:`Daemon`;
    every daemon is stopped after the test."""
    daemons: list[Daemon] = []

    def start(label: str = "d", wait: str = "hybrid", platform: str | None = None,
              extra: tuple[str, ...] = ()) -> Daemon:
        d = Daemon(unique_service(label), tmp_path / f"sgpd-{len(daemons)}.log", wait, platform, extra)
        daemons.append(d)
        return d

    yield start
    failed = []
    for d in daemons:
        code = d.stop()
        if not d.killed and code != 0:
            failed.append(f"sgpd on {d.service} exited with {code}:\n{d.log.read_text()}")
    assert not failed, "\n".join(failed)


def run_sgp(*args: str, timeout: float = 60.0) -> subprocess.CompletedProcess[bytes]:
    """Runs the real ``sgp`` binary."""
    return subprocess.run([str(SGP), *args], capture_output=True, timeout=timeout, preexec_fn=die_with_parent)


def python_sgp(*args: str, timeout: float = 60.0) -> subprocess.CompletedProcess[bytes]:
    """Runs ``python -m sgp`` in this environment."""
    return subprocess.run([sys.executable, "-m", "sgp", *args], capture_output=True, timeout=timeout,
                          preexec_fn=die_with_parent)
