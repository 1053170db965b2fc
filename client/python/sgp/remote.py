"""The daemon's calls over Zenoh, through ``sgp bridge zenoh`` (optional
extra: ``pip install -e client/python[zenoh]``, which brings
``eclipse-zenoh``). See ``docs/remote.md``.

:class:`RemoteClient` has the calls of :class:`sgp.Client` (``solve``,
``forward``, ``fk``, ``call_window``, ``submit_window`` / ``wait_window``)
and gives the same answers bit for bit; its errors are of the same kinds:
:class:`~sgp.errors.RequestTimeout`, :class:`~sgp.errors.BridgeGone` (no
bridge any more), :class:`~sgp.errors.DaemonGone` (no daemon behind the
bridge), and at connect :class:`~sgp.errors.NoBridge`,
:class:`~sgp.errors.NoDaemon`, :class:`~sgp.errors.PlatformMismatch`.

Each query's payload is the request message (its ``RequestHeader`` and its
``SampleIn`` structs, little-endian, as ``docs/wire.md``), its attachment
this client's 16-byte id (the bridge keeps one daemon connection per id, so
forward kinematics is warm-started along this client's own answers); each
reply is the response message. The configuration turns Zenoh's multicast
scouting and gossip off and names the endpoint (a Zenoh client, listening
on nothing).
"""

from __future__ import annotations

import json
import os
import queue
import re
import time
from dataclasses import dataclass
from typing import Any, Sequence

import zenoh

from . import _wire
from ._wire import Kind, RequestHeader, ResponseHeader, SampleIn, SampleOut
from .answers import _H_COUNT, _H_SEQ, _H_SERVICE_NS, _H_TAG, _RESULT, _fk_solution, _forward_solution, _solution
from .requests import _HDR, _OUT, _RHDR, _ZEROS6, WINDOW, _default_tag, _fk_start, _kind, _pack_samples, take_in_flight
from .iox import served_platform_by
from .errors import (
    BridgeGone,
    BridgeRefused,
    DaemonGone,
    IncompatibleDaemon,
    NoBridge,
    NoDaemon,
    PlatformMismatch,
    PlatformUnknown,
    RequestTimeout,
    ResponseMismatch,
    TooManyInFlight,
)
from .identity import PlatformId
from .trajectory import Sample

#: The first chunk of every key expression.
KEY_ROOT = "sgp"
#: How often ``connect`` asks for the platform while it waits (s).
CONNECT_POLL_S = 0.02
#: How long Zenoh itself keeps a query open (the call's own timeout is shorter).
ZENOH_QUERY_TIMEOUT_S = 30.0
#: Bytes of an answer's attachment: the iceoryx2 ids of the daemon's server
#: port that answered and of the bridge's connection, u128 little-endian each.
SESSION_LEN = 32

_KINDS = (Kind.INVERSE, Kind.FORWARD, Kind.FK)
_KIND_NAME = {Kind.INVERSE: "inverse", Kind.FORWARD: "forward", Kind.FK: "fk"}
_DONE = object()


def kind_key(service: str, kind: Kind) -> str:
    """``sgp/<service>/<kind>``: where requests of ``kind`` go."""
    return f"{KEY_ROOT}/{service}/{_KIND_NAME[kind]}"


def platform_key(service: str) -> str:
    """``sgp/<service>/platform``: the platform description."""
    return f"{KEY_ROOT}/{service}/platform"


# The Rust source location Zenoh's errors end with (" at /root/.cargo/.../orchestrator.rs:388.").
_SOURCE_LOCATION = re.compile(r"\s+at\s+\S+\.rs:\d+\.?\s*$")


def zenoh_reason(e: BaseException) -> str:
    """A Zenoh error's message without the Rust source location it ends with."""
    return _SOURCE_LOCATION.sub("", str(e))


def config(endpoint: str, connect_timeout: float, config_file: str | None = None) -> zenoh.Config:
    """A Zenoh client configuration for the bridge at ``endpoint``: no
    listening, no multicast scouting, no gossip (as the Rust client's)."""
    cfg = zenoh.Config.from_file(config_file) if config_file else zenoh.Config()
    cfg.insert_json5("mode", '"client"')
    cfg.insert_json5("listen/endpoints", "[]")
    cfg.insert_json5("connect/endpoints", json.dumps([endpoint]))
    cfg.insert_json5("connect/timeout_ms", str(max(1, int(connect_timeout * 1000))))
    cfg.insert_json5("connect/exit_on_failure", "true")
    cfg.insert_json5("connect/retry", '{"period_init_ms": 50, "period_max_ms": 1000, "period_increase_factor": 2}')
    cfg.insert_json5("scouting/multicast/enabled", "false")
    cfg.insert_json5("scouting/gossip/enabled", "false")
    # A keep-alive every 250 ms on an idle link (40 per 10 s lease, as the
    # Rust client and the bridge: client/lib/src/remote/config.rs), unless
    # the file set its own: after a short link cut a fresh write brings the
    # TCP connection back at once (docs/remote.md, "Across hosts").
    if json.loads(cfg.get_json("transport/link/tx/keep_alive")) in (4, "4"):
        cfg.insert_json5("transport/link/tx/keep_alive", "40")
    return cfg


def _bridge_error(payload: bytes) -> tuple[str, str] | None:
    """(code, message) of one of the bridge's error replies, or None."""
    try:
        j = json.loads(payload)
    except (ValueError, UnicodeDecodeError):
        return None
    if isinstance(j, dict) and isinstance(j.get("error"), str):
        return j["error"], str(j.get("message", ""))
    return None


@dataclass(slots=True)
class _InFlight:
    seq: int
    sent_ns: int
    kind: Kind
    count: int
    replies: "queue.SimpleQueue[Any]"


class RemoteClient:
    """A connection to a daemon through ``sgp bridge zenoh`` at ``endpoint``
    (for instance ``tcp/127.0.0.1:7447``) serving ``service``.

    ``require_platform`` (a hash or :class:`~sgp.PlatformId`): connect only
    to a daemon serving it. ``config_file``: a Zenoh configuration (JSON5)
    for what the endpoint does not say (TLS, ...). Not thread-safe: one
    client per thread.
    """

    def __init__(
        self,
        service: str = _wire.DEFAULT_SERVICE,
        endpoint: str = "tcp/127.0.0.1:7447",
        *,
        connect_timeout: float = 2.0,
        tag: int | None = None,
        require_platform: PlatformId | str | None = None,
        config_file: str | None = None,
    ) -> None:
        self.service = service
        self.endpoint = endpoint
        self.tag = _default_tag() if tag is None else tag
        self.require_platform = None if require_platform is None else PlatformId.of(require_platform)
        self._next_seq = 1
        self._in_flight: list[_InFlight] = []
        # As the local client's: "previous" starts cold until an fk answer.
        self._fk_in_doubt = True
        # The last answer's attachment (the daemon session that answered).
        self._session_of_last: bytes | None = None
        self._server_changes = 0
        started = time.monotonic()
        try:
            self._session = zenoh.open(config(endpoint, connect_timeout, config_file))
        except zenoh.ZError as e:
            raise NoBridge(service, endpoint, zenoh_reason(e)) from e
        try:
            self._serves, self._platform = self._describe(started, connect_timeout)
            self._check_platform()
            self._queriers = {
                k: self._session.declare_querier(kind_key(service, k), timeout=ZENOH_QUERY_TIMEOUT_S) for k in _KINDS
            }
        except BaseException:
            self._session.close()
            raise
        # This client's id (random: unique across processes and hosts).
        self._id = os.urandom(16)

    # -- connection -----------------------------------------------------

    def _describe(self, started: float, connect_timeout: float) -> tuple[str | None, PlatformId | None]:
        """Asks for the platform until a bridge with a daemon answers."""
        key = platform_key(self.service)
        while True:
            left = max(connect_timeout - (time.monotonic() - started), CONNECT_POLL_S)
            got = None
            for reply in self._session.get(key, timeout=left):
                got = reply
                break
            expired = time.monotonic() - started >= connect_timeout
            if got is not None and got.ok is not None:
                try:
                    desc = json.loads(got.ok.payload.to_bytes())
                except ValueError as e:
                    raise IncompatibleDaemon(self.service, "description", f"the bridge's description is not JSON: {e}") from e
                version = desc.get("sgp.wire.version")
                if version != str(_wire.WIRE_VERSION):
                    raise IncompatibleDaemon(
                        self.service, "wire version",
                        f"the bridge relays wire v{version}, this client speaks v{_wire.WIRE_VERSION}",
                    )
                serves, platform, why = served_platform_by(desc.get)
                self._why = why
                return serves, platform
            if got is not None and got.err is not None:
                err = _bridge_error(got.err.payload.to_bytes())
                if err is not None and err[0] == "daemon_unavailable":
                    if expired:
                        raise NoDaemon(self.service, time.monotonic() - started)
                elif expired:
                    raise NoBridge(self.service, self.endpoint, f"the platform query got {got.err.payload.to_string()!r}")
            elif expired:
                raise NoBridge(self.service, self.endpoint, f"nothing answers `{key}`")
            time.sleep(CONNECT_POLL_S)

    def _check_platform(self) -> None:
        required = self.require_platform
        if required is None:
            return
        if self._platform is None:
            raise PlatformUnknown(self.service, self._why, required)
        if self._platform.hash != required.hash:
            raise PlatformMismatch(self.service, self._platform, required,
                                   f"the daemon behind the bridge on `{self.service}` serves {self._platform}, "
                                   f"not {required}, which this client requires")

    @property
    def platform(self) -> PlatformId | None:
        """The platform the daemon behind the bridge serves (None for ``sgpd --echo``)."""
        return self._platform

    @property
    def server_changes(self) -> int:
        """Answers that came through another daemon session than the answer
        before them, as :attr:`sgp.Client.server_changes` counts: a daemon
        restarted behind the bridge between two requests (no error), or a
        new connection of the bridge to the daemon for this client. Such an
        fk answer started from the default guess. Read from each answer's
        attachment (``SESSION_LEN`` bytes: the answering server port's id,
        then the bridge connection's, ``docs/remote.md``)."""
        return self._server_changes

    @property
    def in_flight(self) -> list[int]:
        """The sequence numbers in flight."""
        return [f.seq for f in self._in_flight]

    def close(self) -> None:
        """Closes the Zenoh session."""
        if not self._session.is_closed():
            self._session.close()

    def __enter__(self) -> RemoteClient:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # -- requests -------------------------------------------------------

    def _send(self, kind: Kind, samples: Sequence[Sequence[Any]], flags: int, guess: Sequence[float]) -> _InFlight:
        n = len(samples)
        if not 1 <= n <= WINDOW:
            raise ValueError(f"a request carries 1 to {WINDOW} samples, not {n}")
        if len(self._in_flight) >= _wire.MAX_IN_FLIGHT:
            raise TooManyInFlight(f"{_wire.MAX_IN_FLIGHT} requests are already in flight: wait first")
        if kind is Kind.FK and self._fk_in_doubt and flags & (_wire.FLAG_FK_COLD | _wire.FLAG_FK_GUESS) == 0:
            flags |= _wire.FLAG_FK_COLD
        seq = self._next_seq
        buf = bytearray(RequestHeader.SIZE + n * SampleIn.SIZE)
        _HDR.pack_into(buf, 0, 0, 0, seq, self.tag, kind, flags, *guess)
        _pack_samples(buf, RequestHeader.SIZE, samples)
        replies: queue.SimpleQueue[Any] = queue.SimpleQueue()
        self._queriers[kind].get(
            zenoh.handlers.Callback(replies.put, lambda: replies.put(_DONE)),
            payload=bytes(buf),
            attachment=self._id,
        )
        self._next_seq = seq + 1
        f = _InFlight(seq, time.perf_counter_ns(), kind, n, replies)
        self._in_flight.append(f)
        return f

    def _take(self, seq: int | None) -> _InFlight:
        return take_in_flight(self._in_flight, seq)  # type: ignore[no-any-return]

    def _receive(self, f: _InFlight, timeout: float) -> tuple[tuple[Any, ...], list[tuple[Any, ...]]]:
        try:
            h, answers = self._receive_inner(f, timeout)
        except BaseException:
            self._fk_in_doubt = True
            raise
        if f.kind is Kind.FK:
            self._fk_in_doubt = False
        return h, answers

    def _receive_inner(self, f: _InFlight, timeout: float) -> tuple[tuple[Any, ...], list[tuple[Any, ...]]]:
        left = timeout - (time.perf_counter_ns() - f.sent_ns) / 1e9
        try:
            reply = f.replies.get(timeout=max(left, 0.0))
        except queue.Empty:
            reply = None
        if reply is None or reply is _DONE:
            if self._queriers[f.kind].matching_status.matching:
                raise RequestTimeout(f.seq, timeout)
            raise BridgeGone(self.service, f.seq)
        if reply.err is not None:
            payload = reply.err.payload.to_bytes()
            err = _bridge_error(payload)
            if err is None:
                if payload == b"Timeout":
                    raise RequestTimeout(f.seq, timeout)
                raise BridgeRefused(f.seq, "error", payload.decode("utf-8", "replace"))
            if err[0] == "daemon_unavailable":
                raise DaemonGone(self.service, f"the bridge has no daemon serving `{self.service}`: {err[1]}")
            raise BridgeRefused(f.seq, *err)
        data = reply.ok.payload.to_bytes()
        n = (len(data) - ResponseHeader.SIZE) // SampleOut.SIZE
        if len(data) != ResponseHeader.SIZE + n * SampleOut.SIZE or n != f.count:
            raise BridgeRefused(f.seq, "reply", f"{len(data)} bytes are not the response to {f.count} samples")
        h = _RHDR.unpack_from(data)
        if h[_H_SEQ] != f.seq or h[_H_TAG] != self.tag:
            raise ResponseMismatch(f.seq, self.tag, h[_H_SEQ], h[_H_TAG])
        if h[_H_COUNT] != f.count:
            raise BridgeRefused(f.seq, "reply", f"the header counts {h[_H_COUNT]} answers for {f.count} samples")
        answers = [_OUT.unpack_from(data, ResponseHeader.SIZE + k * SampleOut.SIZE) for k in range(n)]
        attachment = reply.ok.attachment
        session = None if attachment is None else attachment.to_bytes()
        if session is not None and len(session) == SESSION_LEN:
            if self._session_of_last is not None and session != self._session_of_last:
                self._server_changes += 1
            self._session_of_last = session
        return h, answers

    def submit_window(
        self, kind: Kind | int | str, samples: Sequence[Sequence[Any]], *, skip_lambda: bool = False,
        start: Any = "previous",
    ) -> int:
        """Sends one request of ``samples`` of ``kind`` without waiting; returns its seq."""
        kind = _kind(kind)
        flags, guess = _fk_start(start) if kind is Kind.FK else (0, _ZEROS6)
        if skip_lambda:
            flags |= _wire.FLAG_SKIP_LAMBDA
        return self._send(kind, samples, flags, guess).seq

    def wait_window(self, seq: int | None = None, timeout: float = 1.0) -> list[Any]:
        """The answers to request ``seq`` (default: the oldest in flight)."""
        f = self._take(seq)
        h, answers = self._receive(f, timeout)
        make = _RESULT[f.kind]
        return [make(u, h[_H_SERVICE_NS], f.seq) for u in answers]

    def call_window(
        self, kind: Kind | int | str, samples: Sequence[Sequence[Any]], timeout: float = 1.0, *,
        skip_lambda: bool = False, start: Any = "previous",
    ) -> list[Any]:
        """One request of up to ``WINDOW`` samples, as :meth:`sgp.Client.call_window`."""
        seq = self.submit_window(kind, samples, skip_lambda=skip_lambda, start=start)
        return self.wait_window(seq, timeout)

    def solve(self, t: float, x: Sequence[float], xd: Sequence[float], xdd: Sequence[float],
              timeout: float = 1.0, *, skip_lambda: bool = False) -> Any:
        """Inverse dynamics of one sample, as :meth:`sgp.Client.solve`."""
        flags = _wire.FLAG_SKIP_LAMBDA if skip_lambda else 0
        f = self._take(self._send(Kind.INVERSE, [(t, x, xd, xdd)], flags, _ZEROS6).seq)
        h, answers = self._receive(f, timeout)
        return _solution(answers[0], h[_H_SERVICE_NS], f.seq)

    inverse = solve

    def solve_sample(self, s: Sample, timeout: float = 1.0) -> Any:
        """:meth:`solve` for a :class:`~sgp.trajectory.Sample`."""
        return self.solve(s.t, s.x, s.xd, s.xdd, timeout)

    def forward(self, state: Sample | Sequence[Any], tau: Sequence[float], timeout: float = 1.0, *,
                skip_lambda: bool = False) -> Any:
        """Forward dynamics, as :meth:`sgp.Client.forward`."""
        flags = _wire.FLAG_SKIP_LAMBDA if skip_lambda else 0
        f = self._take(self._send(Kind.FORWARD, [(state[0], state[1], state[2], tau)], flags, _ZEROS6).seq)
        h, answers = self._receive(f, timeout)
        return _forward_solution(answers[0], h[_H_SERVICE_NS], f.seq)

    def fk(self, t: float, d: Sequence[float], d_dot: Sequence[float] | None = None,
           d_ddot: Sequence[float] | None = None, start: Any = "previous", timeout: float = 1.0) -> Any:
        """Forward kinematics, as :meth:`sgp.Client.fk` (warm-started along
        this client's own answers, cold after a timeout until an answer)."""
        flags, guess = _fk_start(start)
        f = self._take(self._send(Kind.FK, [(t, d, d_dot, d_ddot)], flags, guess).seq)
        h, answers = self._receive(f, timeout)
        return _fk_solution(answers[0], h[_H_SERVICE_NS], f.seq)

    def __repr__(self) -> str:
        return f"RemoteClient(service={self.service!r}, endpoint={self.endpoint!r}, tag={self.tag:#x})"
