"""What goes wrong, and how the client says so: no daemon, an incompatible
struct, a killed or stopped daemon, a daemon that is only slow, misuse."""

from __future__ import annotations

import ctypes
import os
import signal
import time

import pytest

import sgp
from sgp._wire import RequestHeader, ResponseHeader, SampleIn, SampleOut
from sgp.client import make_node, open_request_response
from sgp.trajectory import Case

from .conftest import unique_service

SAMPLE = Case(3).sample(0.1)


def solve(c: sgp.Client, timeout: float = 1.0) -> sgp.Solution:
    return c.solve(SAMPLE.t, SAMPLE.x, SAMPLE.xd, SAMPLE.xdd, timeout=timeout)


def test_no_daemon_is_reported_after_the_connect_timeout() -> None:
    service = unique_service("nobody")
    started = time.monotonic()
    with pytest.raises(sgp.NoDaemon, match=f"no sgpd serves `{service}`"):
        sgp.Client(service, connect_timeout=0.3)
    assert 0.3 <= time.monotonic() - started < 3.0


def struct(name: str, fields: list, type_name: str | None) -> type:
    """A ctypes struct class ``name`` with ``fields`` and, unless None, the
    iceoryx2 type name ``type_name``."""
    body: dict = {"_fields_": fields}
    if type_name is not None:
        body["type_name"] = staticmethod(lambda: type_name)
    return type(name, (ctypes.Structure,), body)


WrongName = struct("WrongName", SampleIn._fields_, "sgp.SampleIn.v1")
WrongSize = struct("WrongSize", SampleIn._fields_ + [("extra", ctypes.c_uint64)], "sgp.SampleIn.v2")
NoTypeName = struct("NoTypeName", SampleIn._fields_, None)
WrongHeader = struct("WrongHeader", RequestHeader._fields_ + [("extra", ctypes.c_uint64)], "sgp.RequestHeader.v2")
# Same size, another field order, another version in the name.
ReorderedResponse = struct("ReorderedResponse", list(reversed(SampleOut._fields_)), "sgp.SampleOut.v3")
# Version 1 had no response header; this one has another name.
OldResponseHeader = struct("OldResponseHeader", ResponseHeader._fields_, "sgp.ResponseHeader.v1")


@pytest.mark.parametrize(
    "types",
    [
        (WrongName, RequestHeader, SampleOut, ResponseHeader),
        (WrongSize, RequestHeader, SampleOut, ResponseHeader),
        (NoTypeName, RequestHeader, SampleOut, ResponseHeader),
        (SampleIn, WrongHeader, SampleOut, ResponseHeader),
        (SampleIn, RequestHeader, ReorderedResponse, ResponseHeader),
        (SampleIn, RequestHeader, SampleOut, OldResponseHeader),
    ],
    ids=["request-name", "request-size", "no-type-name", "header", "response", "response-header"],
)
def test_a_struct_with_another_name_or_size_is_refused(start_daemon, types) -> None:
    d = start_daemon("types")
    node = make_node(f"sgp-pytest-types.{os.getpid()}")
    with pytest.raises(sgp.IncompatibleDaemon, match="IncompatibleRequestOrResponseType") as e:
        open_request_response(node, d.service, *types)
    assert not isinstance(e.value, sgp.VersionMismatch)
    open_request_response(node, d.service)  # the right ones are accepted
    with sgp.Client(d.service, "spin") as c:  # and the daemon still serves
        assert solve(c).ok


def test_fixed_size_payloads_are_refused(start_daemon) -> None:
    """A client that sends one SampleIn, not a slice of them, is not served."""
    d = start_daemon("fixed")
    node = make_node(f"sgp-pytest-fixed.{os.getpid()}")
    with pytest.raises(sgp.IncompatibleDaemon) as e:
        open_request_response(node, d.service, slices=False)
    assert not isinstance(e.value, sgp.VersionMismatch)
    with sgp.Client(d.service, "spin") as c:
        assert solve(c).ok


@pytest.mark.parametrize("wait", ["spin", "hybrid", "event"])
def test_a_killed_daemon_is_reported_gone_within_the_timeout(start_daemon, wait: str) -> None:
    d = start_daemon("killed")
    c = sgp.Client(d.service, wait)
    assert solve(c).ok
    d.kill()
    timeout = 0.2
    started = time.monotonic()
    with pytest.raises(sgp.DaemonGone, match=f"`{d.service}` is gone"):
        solve(c, timeout)
    # the timeout, plus the node listing and the clean-up after the dead daemon
    assert time.monotonic() - started < timeout + 1.0
    # after the clean-up, the next send sees no server at once
    started = time.monotonic()
    with pytest.raises(sgp.DaemonGone):
        solve(c, 5.0)
    assert time.monotonic() - started < 0.5
    # a restarted daemon is reached by the same client
    d.start()
    deadline = time.monotonic() + 10
    while True:
        try:
            assert solve(c).ok
            break
        except sgp.DaemonGone:
            assert time.monotonic() < deadline, "the restarted daemon was not reached"
            time.sleep(0.05)
    c.close()


def test_a_stopped_daemon_is_gone_and_reconnect_waits_for_the_next(start_daemon) -> None:
    d = start_daemon("stopped")
    c = sgp.Client(d.service, "hybrid", connect_timeout=0.3)
    assert solve(c).ok
    assert d.stop() == 0  # SIGINT: a clean shutdown
    with pytest.raises(sgp.DaemonGone):
        solve(c, 0.2)
    with pytest.raises(sgp.NoDaemon):
        c.reconnect()
    d.start()
    c.connect_timeout = 10.0
    c.reconnect()
    assert solve(c).ok
    c.close()


def test_a_frozen_daemon_is_a_timeout_not_gone(start_daemon) -> None:
    d = start_daemon("frozen")
    c = sgp.Client(d.service, "hybrid")
    assert solve(c).ok
    assert d.proc is not None
    os.kill(d.proc.pid, signal.SIGSTOP)
    try:
        started = time.monotonic()
        with pytest.raises(sgp.RequestTimeout, match="the daemon is alive") as e:
            solve(c, 0.1)
        assert isinstance(e.value, TimeoutError)
        assert 0.1 <= time.monotonic() - started < 1.0
    finally:
        os.kill(d.proc.pid, signal.SIGCONT)
    # the late answer to the abandoned request is not mistaken for the next one
    for _ in range(20):
        assert solve(c).ok
    c.close()


def test_in_flight_limits_and_misuse(start_daemon) -> None:
    d = start_daemon("inflight")
    with sgp.Client(d.service, "spin") as c:
        with pytest.raises(sgp.NothingInFlight):
            c.wait()
        seqs = [c.submit(SAMPLE.t + k, SAMPLE.x, SAMPLE.xd, SAMPLE.xdd) for k in range(sgp.MAX_IN_FLIGHT)]
        assert c.in_flight == seqs
        with pytest.raises(sgp.TooManyInFlight):
            c.submit(SAMPLE.t, SAMPLE.x, SAMPLE.xd, SAMPLE.xdd)
        # answers in any order of waiting, each its own
        for seq in reversed(seqs):
            s = c.wait(seq)
            assert s.seq == seq and s.t == SAMPLE.t + (seq - seqs[0]) and s.ok
        with pytest.raises(sgp.NothingInFlight):
            c.wait(seqs[0])
        c.submit(SAMPLE.t, SAMPLE.x, SAMPLE.xd, SAMPLE.xdd)
        c.cancel()
        assert c.in_flight == []
        with pytest.raises(TypeError):
            c.solve(0.0, ["a"] * 6, [0.0] * 6, [0.0] * 6)
        assert solve(c).ok  # the refused loan was released
    with pytest.raises(sgp.ConnectFailed, match="closed"):
        solve(c)
    with pytest.raises(sgp.ConnectFailed, match="closed"):
        c.daemon_alive()
    with pytest.raises(ValueError):
        sgp.Client(d.service, "sometimes")


def test_too_many_clients(start_daemon) -> None:
    d = start_daemon("full", extra=("--max-clients", "2"))
    a = sgp.Client(d.service, "spin")
    b = sgp.Client(d.service, "hybrid")
    with pytest.raises(sgp.TooManyClients):
        sgp.Client(d.service, "spin")
    assert solve(a).ok and solve(b).ok
    a.close()
    b.close()
