"""The Python client of ``sgpd``: send trajectory samples, get tau_a and lambda.

- :meth:`Client.solve`: one sample, blocking, with a timeout.
- :meth:`Client.submit` / :meth:`Client.wait`: several requests in flight
  (up to ``MAX_IN_FLIGHT``), answers in any order of waiting.

The protocol is ``docs/wire.md``; the structs, their type names and the
service settings come from :mod:`sgp._wire`, which is generated from the Rust
definitions (``sgp wire --format python``). The hot path writes the request
straight into its shared-memory slot with one ``struct.pack_into`` and reads
the response with one ``struct.unpack_from`` (a copy, taken before the
response sample is released: its memory is recycled at once).

A daemon that dies is not announced by iceoryx2: the pending response just
stays empty. On a timeout the client looks at the nodes of the service,
cleans up dead ones, and reports :class:`~sgp.errors.DaemonGone` when no
server is left, else :class:`~sgp.errors.RequestTimeout`.
"""

from __future__ import annotations

import ctypes
import enum
import importlib.metadata
import itertools
import os
import struct
import time
from dataclasses import dataclass
from typing import Any, Iterable, NamedTuple, Sequence

import iceoryx2 as iox

from . import _wire
from ._wire import Request, RequestHeader, Response, Status
from .errors import (
    ConnectFailed,
    DaemonGone,
    IncompatibleDaemon,
    IpcError,
    NoDaemon,
    NothingInFlight,
    RequestTimeout,
    ResponseMismatch,
    TooManyClients,
    TooManyInFlight,
    UnknownStatus,
    VersionMismatch,
)
from .trajectory import Sample

#: Longest single blocking wait; the client re-checks its deadline after each.
WAIT_SLICE_NS = 20_000_000
#: Shortest blocking wait: iceoryx2 0.10 treats a zero timeout as "forever".
MIN_WAIT_NS = 1_000_000
#: How often the client looks for the daemon while it waits for one (s).
CONNECT_POLL_S = 0.010

_REQ = struct.Struct(Request.FORMAT)
_HDR = struct.Struct(RequestHeader.FORMAT)
_RESP = struct.Struct(Response.FORMAT)
_U64 = (1 << 64) - 1


class WaitMode(str, enum.Enum):
    """How the client waits for its response (the same modes as ``sgpd --wait``)."""

    #: Busy-poll: the lowest latency, a core at 100 % (and the GIL held).
    SPIN = "spin"
    #: Busy-poll for ``spin_us``, then block on the response-ready event.
    HYBRID = "hybrid"
    #: Block on the response-ready event at once.
    EVENT = "event"


def _field_index(cls: type[ctypes.Structure]) -> dict[str, slice]:
    """Where each field lies in the tuple ``struct.unpack`` of ``cls.FORMAT`` gives."""
    out: dict[str, slice] = {}
    k = 0
    for field in cls._fields_:
        name, ctype = field[0], field[1]
        n = getattr(ctype, "_length_", 1)
        out[name] = slice(k, k + n)
        k += n
    return out


# The native calls behind the public wrappers of the bindings, which only add
# type asserts that do not apply to fixed-size payloads (~1 us each). Private
# names, hence the pinned iceoryx2 version and the public fallback.
_NATIVE_LOAN = hasattr(iox.Client, "__loan_uninit")
_ASSUME_INIT = getattr(iox.RequestMutUninit, "__assume_init", iox.RequestMutUninit.assume_init)

_RI = _field_index(Response)
_I_SEQ, _I_TAG, _I_STATUS = _RI["seq"].start, _RI["tag"].start, _RI["status"].start
_I_DETAIL_INDEX, _I_T = _RI["detail_index"].start, _RI["t"].start
_S_TAU, _S_LAMBDA, _S_D, _S_D_DOT = _RI["tau"], _RI["lambda"], _RI["d"], _RI["d_dot"]
_I_CONDITION, _I_DETAIL_VALUE = _RI["condition"].start, _RI["detail_value"].start
_I_SERVICE_NS = _RI["service_ns"].start
_STATUS_BY_CODE: dict[int, Status] = {s.value: s for s in Status}


class RawResponse(NamedTuple):
    """A copy of one ``sgp.Response.v1``, whatever its status (see docs/wire.md)."""

    seq: int
    tag: int
    status_code: int
    detail_index: int
    t: float
    tau: tuple[float, ...]
    lambda_: tuple[float, ...]
    d: tuple[float, ...]
    d_dot: tuple[float, ...]
    condition: float
    detail_value: float
    service_ns: int


class Solution(NamedTuple):
    """The daemon's answer to one sample.

    When ``status`` is not :attr:`Status.OK`, ``tau``, ``lambda_``, ``d`` and
    ``d_dot`` are all zero, and ``detail_index`` / ``detail_value`` say what
    the status is about (docs/wire.md).
    """

    #: The sample time (s), echoed.
    t: float
    #: The outcome.
    status: Status
    #: Actuator forces tau_1..tau_6 (N, positive extends the limb).
    tau: tuple[float, ...]
    #: Limb forces on the platform, X_B1, Y_B1, Z_B1, ..., Z_B6 (N, world frame).
    lambda_: tuple[float, ...]
    #: Limb lengths d_i (m).
    d: tuple[float, ...]
    #: Limb extension rates d_i' (m/s).
    d_dot: tuple[float, ...]
    #: 1-norm condition number of the platform's 6x6 system (NaN if not reached).
    condition: float
    #: Limb 1..6 for limb statuses, input column for ``non_finite_input``, else 0.
    detail_index: int
    #: The value the status is about (m or rad), else NaN.
    detail_value: float
    #: The daemon's own service time for this request (ns).
    service_ns: int
    #: The request's sequence number.
    seq: int

    @property
    def ok(self) -> bool:
        """Whether the sample was solved."""
        return self.status is Status.OK


_tuple_new = tuple.__new__


def _solution(u: tuple[Any, ...]) -> Solution:
    """The :class:`Solution` of an unpacked ``sgp.Response.v1``."""
    status = _STATUS_BY_CODE.get(u[_I_STATUS])
    if status is None:
        raise UnknownStatus(u[_I_STATUS])
    # tuple.__new__ is what Solution(...) ends in, without its Python frame.
    return _tuple_new(Solution, (
        u[_I_T], status, u[_S_TAU], u[_S_LAMBDA], u[_S_D], u[_S_D_DOT], u[_I_CONDITION],
        u[_I_DETAIL_INDEX], u[_I_DETAIL_VALUE], u[_I_SERVICE_NS], u[_I_SEQ],
    ))


def _raw(u: tuple[Any, ...]) -> RawResponse:
    """The :class:`RawResponse` of an unpacked ``sgp.Response.v1``."""
    return RawResponse(
        u[_I_SEQ], u[_I_TAG], u[_I_STATUS], u[_I_DETAIL_INDEX], u[_I_T],
        u[_S_TAU], u[_S_LAMBDA], u[_S_D], u[_S_D_DOT],
        u[_I_CONDITION], u[_I_DETAIL_VALUE], u[_I_SERVICE_NS],
    )


@dataclass(slots=True)
class _InFlight:
    seq: int
    sent_ns: int
    pending: Any  # iox.PendingResponse


_tags = itertools.count()
_nodes = itertools.count()


def _default_tag() -> int:
    return ((os.getpid() & 0xFFFF_FFFF) << 32) | (next(_tags) & 0xFFFF_FFFF)


def check_iceoryx2_version() -> None:
    """Raises :class:`VersionMismatch` unless the installed iceoryx2 is the
    version the daemon is built with (``_wire.ICEORYX2_VERSION``)."""
    try:
        installed = importlib.metadata.version("iceoryx2")
    except importlib.metadata.PackageNotFoundError as e:  # pragma: no cover - import would fail first
        raise VersionMismatch("", "iceoryx2 not installed") from e
    if installed != _wire.ICEORYX2_VERSION:
        raise VersionMismatch(
            "",
            f"iceoryx2 {installed}",
            f"this environment has iceoryx2 {installed}, but sgpd speaks iceoryx2 "
            f"{_wire.ICEORYX2_VERSION} (services refuse other versions): "
            f"pip install iceoryx2=={_wire.ICEORYX2_VERSION}",
        )


def quiet_iceoryx2() -> None:
    """Sets iceoryx2's log level (process-wide) from ``IOX2_LOG_LEVEL``, or
    to Error when that is unset.

    For applications (``python -m sgp``, the examples call it); the client
    itself leaves iceoryx2's logging alone. iceoryx2's one warning in normal
    use, "No config file was loaded, a config with default values will be
    used.", is by design: every sgp process uses the built-in defaults.
    """
    iox.set_log_level_from_env_or(iox.LogLevel.Error)


def make_node(name: str) -> Any:
    """This process's iceoryx2 node named ``name``: built-in default config
    (as every sgp process), iceoryx2's own signal handling off."""
    try:
        return (
            iox.NodeBuilder.new()
            .config(iox.config.default())
            .name(iox.NodeName.new(name))
            .signal_handling_mode(iox.SignalHandlingMode.Disabled)
            .create(iox.ServiceType.Ipc)
        )
    except (iox.NodeCreationFailure, iox.SemanticStringError) as e:
        raise ConnectFailed(f"cannot create the iceoryx2 node `{name}`: {e}") from e


# iceoryx2's RequestResponseOpenError variants, by what they mean to a client.
_RETRY = {"DoesNotExist", "IsMarkedForDestruction"}
_VERSION = {"VersionMismatch", "ServiceInCorruptedState"}
_TOO_MANY = {"ExceedsMaxNumberOfNodes"}


def _open_error(service: str, e: Exception) -> Exception:
    reason = str(e)
    if reason in _VERSION:
        return VersionMismatch(
            service,
            reason,
            f"the daemon on `{service}` uses another iceoryx2 version than this client "
            f"({_wire.ICEORYX2_VERSION}), or its service is corrupted: iceoryx2 says {reason} "
            f"(0.10.0 says VersionMismatch, the 0.9.x Python bindings ServiceInCorruptedState)",
        )
    if reason.startswith("Incompatible") or reason.startswith("DoesNotSupport"):
        return IncompatibleDaemon(
            service,
            reason,
            f"the daemon on `{service}` is incompatible with this client "
            f"(wire v{_wire.WIRE_VERSION}, types {Request.type_name()}, "
            f"{RequestHeader.type_name()}, {Response.type_name()}): {reason}",
        )
    if reason in _TOO_MANY:
        return TooManyClients(service, reason)
    return ConnectFailed(f"cannot open service `{service}`: {reason}")


def open_request_response(
    node: Any,
    service: str,
    request: type[ctypes.Structure] = Request,
    header: type[ctypes.Structure] = RequestHeader,
    response: type[ctypes.Structure] = Response,
) -> Any:
    """Opens (never creates) the request-response service ``service`` with the
    wire types and the behaviour flags of ``docs/wire.md``, no limits.

    Raises iceoryx2's ``RequestResponseOpenError`` unchanged when the service
    does not exist (the caller retries), and the matching :class:`SgpError`
    for every other reason. The type parameters exist for the tests (a struct
    with another name or size must be refused).
    """
    try:
        name = iox.ServiceName.new(service)
    except iox.SemanticStringError as e:
        raise ConnectFailed(f"`{service}` is not a valid service name: {e}") from e
    builder = (
        node.service_builder(name)
        .request_response(request, response)
        .request_header(header)
        .enable_fire_and_forget_requests(_wire.ENABLE_FIRE_AND_FORGET_REQUESTS)
        .enable_safe_overflow_for_requests(_wire.ENABLE_SAFE_OVERFLOW_FOR_REQUESTS)
        .enable_safe_overflow_for_responses(_wire.ENABLE_SAFE_OVERFLOW_FOR_RESPONSES)
    )
    try:
        return builder.open()
    except iox.RequestResponseOpenError as e:
        if str(e) in _RETRY:
            raise
        raise _open_error(service, e) from e


class Client:
    """A connection to ``sgpd`` on ``service``.

    ``wait``: :class:`WaitMode` (or its name). ``spin_us``: in hybrid mode,
    how long to spin before blocking. ``connect_timeout``: how long to wait
    for a daemon to appear (s). ``tag``: the tag every request carries
    (default: the process id in the upper 32 bits, a counter below).

    Not thread-safe: use one client per thread. Raises :class:`NoDaemon`,
    :class:`IncompatibleDaemon` (:class:`VersionMismatch`),
    :class:`TooManyClients` or :class:`ConnectFailed`.
    """

    def __init__(
        self,
        service: str = _wire.DEFAULT_SERVICE,
        wait: WaitMode | str = WaitMode.HYBRID,
        *,
        spin_us: float = 50.0,
        connect_timeout: float = 2.0,
        tag: int | None = None,
    ) -> None:
        check_iceoryx2_version()
        self.service = service
        self.wait_mode = WaitMode(wait)
        if not spin_us >= 0:
            raise ValueError(f"spin_us must be >= 0, got {spin_us}")
        self._spin_ns = int(spin_us * 1000)
        self.connect_timeout = connect_timeout
        self.tag = _default_tag() if tag is None else tag
        if not 0 <= self.tag <= _U64:
            raise ValueError(f"tag must be a u64, got {self.tag}")
        self._next_seq = 1
        self._in_flight: list[_InFlight] = []
        self._views: dict[int, memoryview] = {}
        self._port: Any = None
        self._open()

    # -- connection -----------------------------------------------------

    def _open(self) -> None:
        self._close_ports()
        self._views.clear()
        node = make_node(f"sgp-py-client.{os.getpid()}.{next(_nodes)}")
        started = time.monotonic()

        def expired() -> bool:
            return time.monotonic() - started >= self.connect_timeout

        def no_daemon() -> NoDaemon:
            return NoDaemon(self.service, time.monotonic() - started)

        while True:
            try:
                rr = open_request_response(node, self.service)
                if rr.dynamic_config.number_of_servers > 0:
                    break
            except iox.RequestResponseOpenError:
                pass  # does not exist (yet): wait for a daemon
            if expired():
                raise no_daemon()
            # A dead daemon's service lingers until someone cleans up.
            node.try_cleanup_dead_nodes()
            time.sleep(CONNECT_POLL_S)
        events: list[Any] = []
        for name in (
            self.service + _wire.REQUEST_READY_SUFFIX,
            self.service + _wire.RESPONSE_READY_SUFFIX,
        ):
            while True:
                try:
                    events.append(node.service_builder(iox.ServiceName.new(name)).event().open())
                    break
                except iox.EventOpenError as e:
                    if str(e) not in _RETRY:
                        raise ConnectFailed(f"cannot open event service `{name}`: {e}") from e
                    if expired():
                        raise no_daemon() from e
                    time.sleep(CONNECT_POLL_S)
        try:
            port = rr.client_builder().create()
        except iox.ClientCreateError as e:
            if "ExceedsMaxSupportedClients" in str(e):
                raise TooManyClients(self.service, str(e)) from e
            raise ConnectFailed(f"cannot create the client port on `{self.service}`: {e}") from e
        try:
            notifier = events[0].notifier_builder().create()
        except iox.NotifierCreateError as e:
            raise ConnectFailed(f"cannot create the request-ready notifier on `{self.service}`: {e}") from e
        listener = None
        if self.wait_mode is not WaitMode.SPIN:
            try:
                listener = events[1].listener_builder().create()
            except iox.ListenerCreateError as e:
                raise ConnectFailed(
                    f"cannot create the response-ready listener on `{self.service}`: {e}"
                ) from e
        listener_id = listener.id.value if listener is not None else 0
        self._header = _HDR.pack(listener_id & _U64, listener_id >> 64)
        self._node, self._rr, self._events = node, rr, events
        self._port, self._notifier, self._listener = port, notifier, listener
        self._loan = getattr(port, "__loan_uninit") if _NATIVE_LOAN else port.loan_uninit

    def _close_ports(self) -> None:
        for f in self._in_flight:
            f.pending.delete()
        self._in_flight.clear()
        if self._port is None:
            return
        if self._listener is not None:
            self._listener.delete()
        self._notifier.delete()
        self._port.delete()
        self._port = self._notifier = self._listener = None
        self._rr = self._node = None
        self._events = []

    def reconnect(self) -> None:
        """Drops everything in flight and connects again (to a restarted
        daemon), waiting up to the connect timeout. Sequence numbers go on."""
        self._open()

    def close(self) -> None:
        """Releases the ports (also done when the client is garbage collected)."""
        self._close_ports()

    def __enter__(self) -> Client:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    @property
    def in_flight(self) -> list[int]:
        """The sequence numbers in flight."""
        return [f.seq for f in self._in_flight]

    def cancel(self, seqs: Iterable[int] | None = None) -> None:
        """Drops requests in flight (default: all); their answers are
        discarded when they come. Unknown sequence numbers are ignored."""
        wanted = None if seqs is None else set(seqs)
        for f in list(self._in_flight):
            if wanted is None or f.seq in wanted:
                self._drop(f)

    def daemon_alive(self) -> bool:
        """Whether a live daemon holds the service's server port. Cleans up
        dead nodes first when there are any (not for the hot path: it lists
        nodes)."""
        if self._port is None:
            raise ConnectFailed("the client is closed (or its last reconnect failed): call reconnect()")
        if self._rr.dynamic_config.number_of_servers == 0:
            return False
        if any(isinstance(s, iox.NodeState.Dead) for s in self._rr.nodes):
            self._node.try_cleanup_dead_nodes()
        return self._rr.dynamic_config.number_of_servers > 0

    # -- hot path -------------------------------------------------------

    def _view(self, addr: int, size: int) -> memoryview:
        """A memoryview of ``size`` bytes of shared memory at ``addr`` (cached:
        the chunks of a port are pooled, so few addresses recur)."""
        if len(self._views) > 4096:
            self._views.clear()
        v = memoryview((ctypes.c_ubyte * size).from_address(addr)).cast("B")
        self._views[addr] = v
        return v

    def _send(
        self, t: float, x: Sequence[float], xd: Sequence[float], xdd: Sequence[float], flags: int
    ) -> tuple[int, Any, int]:
        """Writes one request in place and sends it; notifies the daemon.
        Returns (seq, pending response, send time in ns)."""
        if len(x) != 6 or len(xd) != 6 or len(xdd) != 6:
            raise ValueError(f"x, xd, xdd need 6 numbers each, got {len(x)}, {len(xd)}, {len(xdd)}")
        if self._port is None:
            raise ConnectFailed("the client is closed (or its last reconnect failed): call reconnect()")
        seq = self._next_seq
        views = self._views
        try:
            loan = self._loan()
        except iox.LoanError as e:
            raise IpcError("loan", str(e)) from e
        try:
            addr = loan.payload_ptr
            _REQ.pack_into(
                views.get(addr) or self._view(addr, Request.SIZE), 0,
                seq, self.tag, t, *x, *xd, *xdd, flags, 0,
            )
            addr = loan.user_header_ptr
            (views.get(addr) or self._view(addr, RequestHeader.SIZE))[:] = self._header
            req = _ASSUME_INIT(loan)
        except struct.error as e:
            loan.delete()
            raise TypeError(f"t, x, xd, xdd must be numbers: {e}") from e
        except BaseException:
            loan.delete()
            raise
        try:
            pending = req.send()
        except iox.RequestSendError as e:
            if "ExceedsMaxActiveRequests" in str(e):
                raise TooManyInFlight(f"{_wire.MAX_IN_FLIGHT} requests are already in flight: wait first") from e
            raise IpcError("send", str(e)) from e
        sent = time.perf_counter_ns()
        self._next_seq = seq + 1
        if pending.number_of_server_connections == 0:
            pending.delete()
            raise DaemonGone(self.service)
        try:
            self._notifier.notify()
        except iox.NotifierNotifyError as e:
            pending.delete()
            raise IpcError("notify", str(e)) from e
        return seq, pending, sent

    def _await(self, seq: int, pending: Any, sent: int, timeout: float) -> tuple[Any, ...]:
        """Waits for the response on ``pending`` in the client's wait mode, up
        to ``timeout`` s after ``sent``; returns it unpacked (a copy), seq and
        tag checked. Releases ``pending`` whatever happens."""
        deadline = sent + int(timeout * 1e9)
        mode = self.wait_mode
        if mode is WaitMode.SPIN:
            spin_until = deadline
        elif mode is WaitMode.HYBRID:
            spin_until = sent + self._spin_ns
        else:
            spin_until = sent
        listener = self._listener
        clock = time.perf_counter_ns
        receive = pending.receive
        try:
            while True:
                try:
                    resp = receive()
                except iox.ReceiveError as e:
                    raise IpcError("receive", str(e)) from e
                if resp is not None:
                    try:
                        addr = resp.payload_ptr
                        u = _RESP.unpack_from(self._views.get(addr) or self._view(addr, Response.SIZE))
                    finally:
                        resp.delete()  # after the copy: the memory is recycled at once
                    if u[_I_SEQ] != seq or u[_I_TAG] != self.tag:
                        raise ResponseMismatch(seq, self.tag, u[_I_SEQ], u[_I_TAG])
                    return u
                now = clock()
                if now >= deadline:
                    raise self._timed_out(seq, pending, timeout)
                if listener is not None and now >= spin_until:
                    wait_ns = min(max(deadline - now, MIN_WAIT_NS), WAIT_SLICE_NS)
                    try:
                        # A wake-up can be stale (an earlier answer): poll again either way.
                        listener.timed_wait(iox.Duration.from_nanos(wait_ns))
                    except iox.ListenerWaitError as e:
                        raise IpcError("wait", str(e)) from e
        finally:
            pending.delete()

    def submit(
        self,
        t: float,
        x: Sequence[float],
        xd: Sequence[float],
        xdd: Sequence[float],
        *,
        skip_lambda: bool = False,
    ) -> int:
        """Sends one sample without waiting; returns its sequence number, for
        :meth:`wait`. ``skip_lambda`` asks the daemon to leave lambda at zero."""
        if len(self._in_flight) >= _wire.MAX_IN_FLIGHT:
            raise TooManyInFlight(f"{_wire.MAX_IN_FLIGHT} requests are already in flight: wait first")
        seq, pending, sent = self._send(t, x, xd, xdd, _wire.FLAG_SKIP_LAMBDA if skip_lambda else 0)
        self._in_flight.append(_InFlight(seq, sent, pending))
        return seq

    def _take(self, seq: int | None) -> _InFlight:
        """Removes request ``seq`` (default: the oldest) from the in-flight list."""
        if not self._in_flight:
            raise NothingInFlight("no request in flight")
        if seq is None:
            return self._in_flight.pop(0)
        for k, f in enumerate(self._in_flight):
            if f.seq == seq:
                return self._in_flight.pop(k)
        raise NothingInFlight(f"request {seq} is not in flight")

    def wait_response(self, seq: int | None = None, timeout: float = 1.0) -> RawResponse:
        """Waits for the answer to submitted request ``seq`` (default: the
        oldest in flight), up to ``timeout`` seconds after it was sent, in the
        client's wait mode. Returns a copy of the whole response, any status.
        A wait that raises (a timeout, an interrupt) drops its request."""
        f = self._take(seq)
        return _raw(self._await(f.seq, f.pending, f.sent_ns, timeout))

    def wait(self, seq: int | None = None, timeout: float = 1.0) -> Solution:
        """Like :meth:`wait_response`, as a :class:`Solution`."""
        f = self._take(seq)
        return _solution(self._await(f.seq, f.pending, f.sent_ns, timeout))

    def solve(
        self,
        t: float,
        x: Sequence[float],
        xd: Sequence[float],
        xdd: Sequence[float],
        timeout: float = 1.0,
        *,
        skip_lambda: bool = False,
    ) -> Solution:
        """Solves one sample: x = pose (x, y, z in m; phi_x, phi_y, phi_z in
        rad), xd and xdd its time derivatives; waits up to ``timeout`` s.

        Returns the :class:`Solution` whatever its status. Raises
        :class:`DaemonGone`, :class:`RequestTimeout`, :class:`UnknownStatus`
        or :class:`IpcError`."""
        seq, pending, sent = self._send(t, x, xd, xdd, _wire.FLAG_SKIP_LAMBDA if skip_lambda else 0)
        return _solution(self._await(seq, pending, sent, timeout))

    def solve_sample(self, s: Sample, timeout: float = 1.0) -> Solution:
        """:meth:`solve` for a :class:`~sgp.trajectory.Sample`."""
        return self.solve(s.t, s.x, s.xd, s.xdd, timeout)

    # -- failure path ---------------------------------------------------

    def _drop(self, f: _InFlight) -> None:
        self._in_flight.remove(f)
        f.pending.delete()

    def _timed_out(self, seq: int, pending: Any, timeout: float) -> Exception:
        """After a timeout: is the daemon gone, or just slow?"""
        if pending.number_of_server_connections == 0 or not self.daemon_alive():
            self._node.try_cleanup_dead_nodes()
            return DaemonGone(self.service)
        return RequestTimeout(seq, timeout)

    def __repr__(self) -> str:
        return (
            f"Client(service={self.service!r}, wait={self.wait_mode.value!r}, "
            f"tag={self.tag:#x}, in_flight={self.in_flight})"
        )
