"""The Python client over Zenoh, through the real ``sgp bridge zenoh`` in
front of the real sgpd, on loopback only (``tcp/127.0.0.1:0``: the bridge
takes a free port and names it in its ready line): every kind's answers
equal the local client's bit for bit, platforms are checked at connect,
and a killed daemon or bridge is reported as such."""

from __future__ import annotations

import re
import subprocess
import time
from pathlib import Path
from typing import Any, Iterator

import pytest

import sgp
from sgp.errors import BridgeGone, DaemonGone, NoBridge, NoDaemon, PlatformMismatch
from sgp.remote import RemoteClient
from sgp.trajectory import Case

from .conftest import DATA, SGP, die_with_parent
from .test_kinds import check_restarted_chain, fk_warm_start

WINDOW = sgp.WINDOW


class Bridge:
    """A real ``sgp bridge zenoh`` serving ``service`` on a free loopback port."""

    def __init__(self, service: str, log: Path, *extra: str) -> None:
        self.log = log
        with open(log, "ab") as f:
            self.proc = subprocess.Popen(
                [str(SGP), "bridge", "zenoh", "--service", service, "--listen", "tcp/127.0.0.1:0", *extra],
                stdout=f, stderr=f, preexec_fn=die_with_parent,
            )
        deadline = time.monotonic() + 20
        needle = re.compile(rb"sgp bridge: ready on `[^`]*` \(pid \d+\): zenoh listening on (tcp/127\.0\.0\.1:\d+)")
        while time.monotonic() < deadline:
            m = needle.search(log.read_bytes())
            if m:
                self.endpoint = m.group(1).decode()
                return
            if self.proc.poll() is not None:
                raise RuntimeError(f"the bridge exited with {self.proc.returncode}:\n{log.read_text()}")
            time.sleep(0.01)
        self.proc.kill()
        raise RuntimeError(f"the bridge was not ready within 20 s:\n{log.read_text()}")

    def kill(self) -> None:
        self.proc.kill()
        self.proc.wait(timeout=10)


@pytest.fixture
def start_bridge(tmp_path: Path) -> Iterator:
    bridges: list[Bridge] = []

    def start(service: str, *extra: str) -> Bridge:
        b = Bridge(service, tmp_path / f"bridge-{len(bridges)}.log", *extra)
        bridges.append(b)
        return b

    yield start
    for b in bridges:
        if b.proc.poll() is None:
            b.kill()


def bits(results: list[Any]) -> list[str]:
    """Every number of every result but its service time and seq (the last
    two fields), by repr: bit for bit, NaN and -0.0 included."""
    out = []
    for r in results:
        for v in r[:-2]:
            if isinstance(v, (tuple, list)):
                out.extend(repr(float(x)) for x in v)
            else:
                out.append(repr(v))
    return out


def test_every_kind_over_zenoh_equals_the_local_client_bit_for_bit(start_daemon, start_bridge) -> None:
    d = start_daemon("zenoh-kinds")
    b = start_bridge(d.service)
    samples = Case(1).samples()
    inverse = [(s.t, s.x, s.xd, s.xdd) for s in samples[:WINDOW]]
    with sgp.Client(d.service, wait="spin") as local, RemoteClient(d.service, b.endpoint) as remote:
        assert remote.platform == local.platform
        # Inverse: one window, and single samples.
        want = local.call_window("inverse", inverse)
        got = remote.call_window("inverse", inverse)
        assert bits(got) == bits(want)
        assert all(r.status is sgp.Status.OK for r in got)
        assert bits([remote.solve(*inverse[5])]) == bits([want[5]])
        # Forward: the inverse answers' forces back in.
        fwd = [(s[0], s[1], s[2], r.tau) for s, r in zip(inverse, want)]
        assert bits(remote.call_window("forward", fwd)) == bits(local.call_window("forward", fwd))
        assert bits([remote.forward(fwd[3][:3], fwd[3][3])]) == bits([local.forward(fwd[3][:3], fwd[3][3])])
        # Forward kinematics: the limb lengths, cold then warm, on each
        # client's own warm start (the bridge keeps one per remote client).
        fk = [(s[0], r.d, r.d_dot, None) for s, r in zip(inverse, want)]
        assert bits(remote.call_window("fk", fk, start="cold")) == bits(local.call_window("fk", fk, start="cold"))
        for k in range(10):
            a = remote.fk(fk[k][0], fk[k][1], fk[k][2])
            e = local.fk(fk[k][0], fk[k][1], fk[k][2])
            assert a.status is sgp.Status.OK
            assert bits([a]) == bits([e]), k
        # Bad numbers get a status, not an error.
        bad = remote.solve(float("nan"), *inverse[0][1:])
        assert bad.status is sgp.Status.NON_FINITE_INPUT
        # Pipelining: MAX_IN_FLIGHT windows in flight, answered in order of waiting.
        seqs = [remote.submit_window("inverse", inverse[k:k + 8]) for k in range(0, 64, 8)]
        for k, seq in zip(range(0, 64, 8), seqs):
            assert bits(remote.wait_window(seq)) == bits(want[k:k + 8])


def test_platform_is_checked_at_connect_and_errors_name_what_is_missing(start_daemon, start_bridge) -> None:
    d = start_daemon("zenoh-platform", platform=str(DATA / "desk6.toml"))
    b = start_bridge(d.service)
    with pytest.raises(PlatformMismatch) as e:
        RemoteClient(d.service, b.endpoint, require_platform=sgp.platform_id(DATA / "tsai2000.toml"))
    assert "desk6" in str(e.value) and "tsai2000" in str(e.value)
    with RemoteClient(d.service, b.endpoint, require_platform=sgp.platform_id(DATA / "desk6.toml")) as c:
        assert c.platform.name == "desk6"
    with pytest.raises(NoBridge):
        RemoteClient("nobody-serves-this", b.endpoint, connect_timeout=0.3)
    with pytest.raises(NoBridge) as e:
        RemoteClient(d.service, "tcp/127.0.0.1:9", connect_timeout=0.3)
    # The reason is Zenoh's, without the Rust source location it ends with.
    assert "tcp/127.0.0.1:9" in e.value.reason and ".rs:" not in str(e.value), str(e.value)
    d.kill()
    with pytest.raises(NoDaemon):
        RemoteClient(d.service, b.endpoint, connect_timeout=0.3)


def test_a_daemon_restarted_behind_the_bridge_between_two_requests_is_counted(start_daemon, start_bridge) -> None:
    """A daemon killed and restarted behind a live bridge between two fk
    calls, none in flight: the next call is answered with no error,
    ``server_changes`` counts it (the answer's attachment names another
    daemon session), and its answers are the chain started cold there."""
    d = start_daemon("zenoh-fk-restart")
    b = start_bridge(d.service)
    with RemoteClient(d.service, b.endpoint) as c:
        inputs = fk_warm_start(c)
        assert c.server_changes == 0
        d.kill()
        d.start()
        check_restarted_chain(c, inputs)


def test_a_killed_daemon_then_a_killed_bridge_are_reported(start_daemon, start_bridge) -> None:
    d = start_daemon("zenoh-kills")
    b = start_bridge(d.service, "--daemon-timeout-ms", "100")
    s = Case(1).samples()[0]
    with RemoteClient(d.service, b.endpoint) as c:
        first = c.solve_sample(s)
        d.kill()
        with pytest.raises(DaemonGone):
            c.solve_sample(s, timeout=5.0)
        d.start()
        deadline = time.monotonic() + 10
        while True:
            try:
                again = c.solve_sample(s, timeout=5.0)
                break
            except DaemonGone:
                assert time.monotonic() < deadline, "not served again"
                time.sleep(0.05)
        assert bits([again]) == bits([first])
        # The session sees the closed link within a millisecond on a quiet
        # host; 2 s leaves room for a loaded one (CI once took over 0.5 s).
        b.kill()
        started = time.monotonic()
        with pytest.raises(BridgeGone):
            c.solve_sample(s, timeout=2.0)
        assert time.monotonic() - started < 2.0 + 0.25


def test_the_configuration_sends_a_keep_alive_every_250_ms_unless_a_file_says_otherwise(tmp_path: Path) -> None:
    from sgp import remote

    cfg = remote.config("tcp/127.0.0.1:7447", 1.0)
    assert cfg.get_json("transport/link/tx/keep_alive") == "40"
    assert cfg.get_json("scouting/multicast/enabled") == "false"
    own = tmp_path / "zenoh.json5"
    own.write_text("{ transport: { link: { tx: { keep_alive: 8 } } } }\n")
    assert remote.config("tcp/127.0.0.1:7447", 1.0, str(own)).get_json("transport/link/tx/keep_alive") == "8"
