"""The Python client of ``sgpd``: inverse dynamics, forward dynamics and
forward kinematics of a Stewart-Gough platform, one sample or a window of up
to ``WINDOW`` samples per request.

- :meth:`Client.solve`: inverse dynamics of one sample (tau_a, lambda),
  blocking, with a timeout; :meth:`Client.forward`: forward dynamics (x'',
  lambda); :meth:`Client.fk`: forward kinematics (the pose and its rates).
- :meth:`Client.call_window`: one request of up to ``WINDOW`` samples of one
  kind, one answer per sample.
- :meth:`Client.submit` / :meth:`Client.wait` (and
  :meth:`Client.submit_window` / :meth:`Client.wait_window`): several
  requests in flight (up to ``MAX_IN_FLIGHT``), answers in any order of
  waiting.

The protocol is ``docs/wire.md`` (version 2: one request-response service,
a request being a ``RequestHeader`` user header and a slice of ``SampleIn``,
its response a ``ResponseHeader`` and as many ``SampleOut``). The structs,
their type names and the service settings come from :mod:`sgp._wire`, which
is generated from the Rust definitions (``sgp wire --format python``). The
hot path writes the request straight into its shared-memory slot with
``struct.pack_into`` and reads the response with ``struct.unpack_from`` (a
copy, taken before the response sample is released: its memory is recycled
at once).

A daemon that dies is not announced by iceoryx2: the pending response just
stays empty. On a timeout the client looks at the nodes of the service,
cleans up dead ones, and reports :class:`~sgp.errors.DaemonGone` when no
server is left, else :class:`~sgp.errors.RequestTimeout`.
"""

from __future__ import annotations

import ctypes
import enum
import itertools
import os
import struct
import time
from dataclasses import dataclass
from typing import Any, Iterable, Sequence

import iceoryx2 as iox

from . import _wire
from ._wire import Kind, RequestHeader, ResponseHeader, SampleOut
from .answers import (  # noqa: F401 - re-exported: sgp.client's names before the split
    _H_COUNT,
    _H_SEQ,
    _H_SERVICE_NS,
    _H_TAG,
    _RESULT,
    CueSolution,
    FkSolution,
    ForwardSolution,
    RawResponse,
    Solution,
    _cue_solution,
    _fk_solution,
    _forward_solution,
    _raw,
    _solution,
)
from .errors import (
    ConnectFailed,
    DaemonGone,
    IpcError,
    NoDaemon,
    PlatformMismatch,
    PlatformUnknown,
    RequestTimeout,
    ResponseMismatch,
    TooManyClients,
    TooManyInFlight,
)
from .identity import PlatformId
from .iox import (  # noqa: F401 - re-exported: sgp.client's names before the split
    _RETRY,
    ROOT_ENV,
    _open_error,
    check_iceoryx2_version,
    iceoryx2_config,
    make_node,
    open_request_response,
    quiet_iceoryx2,
    served_platform,
    served_platform_by,
)
from .requests import (  # noqa: F401 - re-exported: sgp.client's names before the split
    _HDR,
    _IN,
    _IN_BYTES,
    _OUT,
    _OUT_BYTES,
    _OUT_SIZE,
    _RHDR,
    _U64,
    _ZEROS6,
    WINDOW,
    _default_tag,
    _fk_start,
    _kind,
    _pack_samples,
    take_in_flight,
)
from .trajectory import Sample

#: Longest single blocking wait; the client re-checks its deadline after each.
WAIT_SLICE_NS = 20_000_000
#: Shortest blocking wait: iceoryx2 0.10 treats a zero timeout as "forever".
MIN_WAIT_NS = 1_000_000
#: How often the client looks for the daemon while it waits for one (s).
CONNECT_POLL_S = 0.010


class WaitMode(str, enum.Enum):
    """How the client waits for its response (the same modes as ``sgpd --wait``)."""

    #: Busy-poll: the lowest latency, a core at 100 % (and the GIL held).
    SPIN = "spin"
    #: Busy-poll for ``spin_us``, then block on the response-ready event.
    HYBRID = "hybrid"
    #: Block on the response-ready event at once.
    EVENT = "event"


# The native calls behind the public wrappers of the bindings, which only add
# type asserts (~1 us each). Private names, hence the pinned iceoryx2 version
# and the public fallback.
_NATIVE_LOAN = hasattr(iox.Client, "__loan_slice_uninit")
_ASSUME_INIT = getattr(iox.RequestMutUninit, "__assume_init", iox.RequestMutUninit.assume_init)


def _given_back(loan: Any, e: BaseException, what: str) -> BaseException:
    """What to raise when writing a lent request failed with ``e``: the loan
    is given back first; a ``struct.error`` becomes a TypeError saying that
    ``what`` must be numbers (caused by it), anything else is ``e``."""
    loan.delete()
    if isinstance(e, struct.error):
        err = TypeError(f"{what} must be numbers: {e}")
        err.__cause__ = e
        return err
    return e


@dataclass(slots=True)
class _InFlight:
    seq: int
    sent_ns: int
    pending: Any  # iox.PendingResponse
    kind: Kind
    count: int



_nodes = itertools.count()


class Client:
    """A connection to ``sgpd`` on ``service``.

    ``wait``: :class:`WaitMode` (or its name). ``spin_us``: in hybrid mode,
    how long to spin before blocking. ``connect_timeout``: how long to wait
    for a daemon to appear (s). ``tag``: the tag every request carries
    (default: the process id in the upper 32 bits, a counter below).
    ``require_platform``: connect only to a daemon serving this platform, a
    content hash (64 hex digits, ``sgp.platform_hash(path)``) or a
    :class:`~sgp.PlatformId` (``sgp.platform_id(path)``, whose name the
    messages show), compared by hash at every (re)connect: another platform
    raises :class:`PlatformMismatch`, a daemon that names none (``sgpd
    --echo``, another build) :class:`PlatformUnknown`. :attr:`platform` is
    what the daemon serves.

    Not thread-safe: use one client per thread. Raises :class:`NoDaemon`,
    :class:`IncompatibleDaemon` (:class:`VersionMismatch`),
    :class:`TooManyClients`, :class:`PlatformMismatch` (:class:`PlatformUnknown`)
    or :class:`ConnectFailed`.
    """

    def __init__(
        self,
        service: str = _wire.DEFAULT_SERVICE,
        wait: WaitMode | str = WaitMode.HYBRID,
        *,
        spin_us: float = 50.0,
        connect_timeout: float = 2.0,
        tag: int | None = None,
        require_platform: PlatformId | str | None = None,
    ) -> None:
        check_iceoryx2_version()
        self.require_platform = None if require_platform is None else PlatformId.of(require_platform)
        self._serves: str | None = None
        self._platform: PlatformId | None = None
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
        self._server_changes = 0
        self._open()

    # -- connection -----------------------------------------------------

    def _open(self) -> None:
        # A new connection: the daemon's fk warm start for us is unknown,
        # and its first answer comes from a new server, as expected.
        self._fk_in_doubt = True
        self._server: int | None = None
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
        # What it serves (the attributes the daemon created it with), and
        # whether that is what this client requires.
        serves, platform, why = served_platform(rr)
        required = self.require_platform
        if required is not None:
            if platform is None:
                raise PlatformUnknown(self.service, why, required)
            if platform.hash != required.hash:
                raise PlatformMismatch(self.service, platform, required)
        self._serves, self._platform = serves, platform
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
            port = rr.client_builder().initial_max_slice_len(WINDOW).create()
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
        self._listener_lo, self._listener_hi = listener_id & _U64, listener_id >> 64
        self._node, self._rr, self._events = node, rr, events
        self._port, self._notifier, self._listener = port, notifier, listener
        self._loan = getattr(port, "__loan_slice_uninit") if _NATIVE_LOAN else port.loan_slice_uninit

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

    @property
    def server_changes(self) -> int:
        """Answers that came from another daemon than the answer before them:
        a daemon restarted behind the service between two requests, none of
        them lost (the next send reaches the new daemon, no error). Such an fk
        answer started from the default guess: the new daemon had no warm
        start for this client. The first answer after :meth:`reconnect` is
        not counted."""
        return self._server_changes

    def close(self) -> None:
        """Releases the ports (also done when the client is garbage collected)."""
        self._close_ports()

    def __enter__(self) -> Client:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    @property
    def platform(self) -> PlatformId | None:
        """The platform the daemon serves (name and content hash), as its
        service says; None for ``sgpd --echo`` and for a daemon of another
        build (see :attr:`serves`)."""
        return self._platform

    @property
    def serves(self) -> str | None:
        """What the daemon's service says it answers with: ``"physics"``,
        ``"echo"`` (``sgpd --echo``), or None (an sgpd of another build)."""
        return self._serves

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
        the chunks of a port are pooled, so few addresses recur; a chunk
        holds a whole window, whatever the number of samples used)."""
        if len(self._views) > 4096:
            self._views.clear()
        v = memoryview((ctypes.c_ubyte * size).from_address(addr)).cast("B")
        self._views[addr] = v
        return v

    def _loan_request(self, n: int) -> Any:
        if self._port is None:
            raise ConnectFailed("the client is closed (or its last reconnect failed): call reconnect()")
        if not 1 <= n <= WINDOW:
            raise ValueError(f"a request carries 1 to {WINDOW} samples, not {n}")
        try:
            return self._loan(n)
        except iox.LoanError as e:
            raise IpcError("loan", str(e)) from e

    def _send_loan(self, loan: Any, seq: int, kind: int, flags: int, guess: Sequence[float]) -> tuple[Any, int]:
        """Writes the header of loan ``loan`` (its samples written), sends it,
        notifies the daemon. Returns (pending response, send time in ns)."""
        try:
            addr = loan.user_header_ptr
            _HDR.pack_into(
                self._views.get(addr) or self._view(addr, RequestHeader.SIZE), 0,
                self._listener_lo, self._listener_hi, seq, self.tag, kind, flags, *guess,
            )
            req = _ASSUME_INIT(loan)
        except BaseException as e:
            raise _given_back(loan, e, "the fk start pose")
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
        return pending, sent

    def _send(
        self,
        t: float,
        a: Sequence[float],
        b: Sequence[float],
        c: Sequence[float],
        kind: int = Kind.INVERSE,
        flags: int = 0,
        guess: Sequence[float] = _ZEROS6,
    ) -> tuple[int, Any, int]:
        """Writes a one-sample request in place and sends it; notifies the
        daemon. Returns (seq, pending response, send time in ns)."""
        if len(a) != 6 or len(b) != 6 or len(c) != 6:
            raise ValueError(f"the sample's three vectors need 6 numbers each, got {len(a)}, {len(b)}, {len(c)}")
        return self._send_filled(1, lambda view: _IN.pack_into(view, 0, t, *a, *b, *c), "sample's", kind, flags, guess)

    def _send_window(
        self, kind: Kind, samples: Sequence[Sequence[Any]], flags: int, guess: Sequence[float]
    ) -> tuple[int, Any, int, int]:
        """Writes a request of ``samples`` (each t, a, b, c; b or c None: zeros)
        in place and sends it. Returns (seq, pending, send time, count)."""
        n = len(samples)
        seq, pending, sent = self._send_filled(n, lambda view: _pack_samples(view, 0, samples), "samples'", kind, flags, guess)
        return seq, pending, sent, n

    def _send_filled(
        self, n: int, write: Any, what: str, kind: Kind, flags: int, guess: Sequence[float]
    ) -> tuple[int, Any, int]:
        """Lends a request slot of ``n`` samples, ``write(view)`` fills its
        shared memory, and sends it (the slot given back if ``write`` fails:
        a TypeError naming ``what`` for numbers that are not). Returns (seq,
        pending response, send time in ns)."""
        loan = self._loan_request(n)
        try:
            addr = loan.payload_ptr
            write(self._views.get(addr) or self._view(addr, _IN_BYTES))
        except BaseException as e:
            raise _given_back(loan, e, f"the {what} t and vectors")
        seq = self._next_seq
        pending, sent = self._send_loan(loan, seq, kind, flags, guess)
        return seq, pending, sent

    def _receive(self, seq: int, count: int, pending: Any, sent: int, timeout: float) -> tuple[Any, list[tuple[Any, ...]]]:
        """Waits for the response on ``pending`` in the client's wait mode, up
        to ``timeout`` s after ``sent``; returns its header and its ``count``
        answers unpacked (copies), seq, tag and count checked. Releases
        ``pending`` whatever happens."""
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
        views = self._views
        try:
            while True:
                try:
                    resp = receive()
                except iox.ReceiveError as e:
                    raise IpcError("receive", str(e)) from e
                if resp is not None:
                    try:
                        server = resp.header.server_id.value
                        if self._server is not None and server != self._server:
                            self._server_changes += 1
                        self._server = server
                        addr = resp.user_header_ptr
                        h = _RHDR.unpack_from(views.get(addr) or self._view(addr, ResponseHeader.SIZE))
                        # The bindings' slice length is in bytes (their payload is untyped).
                        n = getattr(resp, "__slice_len") // _OUT_SIZE
                        addr = resp.payload_ptr
                        view = views.get(addr) or self._view(addr, _OUT_BYTES)
                        if n == 1:
                            answers = [_OUT.unpack_from(view)]
                        else:
                            size = SampleOut.SIZE
                            unpack = _OUT.unpack_from
                            answers = [unpack(view, k * size) for k in range(min(n, WINDOW))]
                    finally:
                        resp.delete()  # after the copy: the memory is recycled at once
                    if h[_H_SEQ] != seq or h[_H_TAG] != self.tag:
                        raise ResponseMismatch(seq, self.tag, h[_H_SEQ], h[_H_TAG])
                    if n != count or h[_H_COUNT] != count:
                        raise IpcError("receive", f"request {seq} sent {count} samples and got {n} answers "
                                                  f"(header count {h[_H_COUNT]})")
                    return h, answers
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

    def _await(self, seq: int, pending: Any, sent: int, timeout: float) -> tuple[tuple[Any, ...], int]:
        """A one-sample request's answer, unpacked, and the service time (ns)."""
        h, answers = self._receive(seq, 1, pending, sent, timeout)
        return answers[0], h[_H_SERVICE_NS]

    def _push(self, seq: int, pending: Any, sent: int, kind: Kind, count: int) -> None:
        self._in_flight.append(_InFlight(seq, sent, pending, kind, count))

    def _check_room(self) -> None:
        if len(self._in_flight) >= _wire.MAX_IN_FLIGHT:
            raise TooManyInFlight(f"{_wire.MAX_IN_FLIGHT} requests are already in flight: wait first")

    def submit(
        self,
        t: float,
        x: Sequence[float],
        xd: Sequence[float],
        xdd: Sequence[float],
        *,
        skip_lambda: bool = False,
    ) -> int:
        """Sends one inverse-dynamics sample without waiting; returns its
        sequence number, for :meth:`wait`. ``skip_lambda`` asks the daemon to
        leave lambda at zero."""
        self._check_room()
        seq, pending, sent = self._send(t, x, xd, xdd, Kind.INVERSE, _wire.FLAG_SKIP_LAMBDA if skip_lambda else 0)
        self._push(seq, pending, sent, Kind.INVERSE, 1)
        return seq

    def submit_window(
        self,
        kind: Kind | int | str,
        samples: Sequence[Sequence[Any]],
        *,
        skip_lambda: bool = False,
        start: Any = "previous",
    ) -> int:
        """Sends one request of ``samples`` (1 to ``WINDOW``) of ``kind``
        without waiting; returns its sequence number, for :meth:`wait_window`.
        See :meth:`call_window` for the arguments."""
        self._check_room()
        kind, flags, guess = self._window_header(kind, skip_lambda, start)
        seq, pending, sent, n = self._send_window(kind, samples, flags, guess)
        self._push(seq, pending, sent, kind, n)
        return seq

    def _window_header(
        self, kind: Any, skip_lambda: bool, start: Any, reset: bool = False
    ) -> tuple[Kind, int, Sequence[float]]:
        kind = _kind(kind)
        if kind is Kind.FK and start == "previous" and self._fk_in_doubt:
            start = "cold"  # as in fk(): the daemon's warm start is unknown
        flags, guess = _fk_start(start) if kind is Kind.FK else (0, _ZEROS6)
        if skip_lambda:
            flags |= _wire.FLAG_SKIP_LAMBDA
        if reset:
            flags |= _wire.FLAG_CUE_RESET
        return kind, flags, guess

    def _take(self, seq: int | None) -> _InFlight:
        """Removes request ``seq`` (default: the oldest) from the in-flight list."""
        return take_in_flight(self._in_flight, seq)

    def wait_response(self, seq: int | None = None, timeout: float = 1.0) -> RawResponse:
        """Waits for the answer to submitted request ``seq`` (default: the
        oldest in flight), up to ``timeout`` seconds after it was sent, in the
        client's wait mode. Returns a copy of its (first) answer, any status.
        A wait that raises (a timeout, an interrupt) drops its request."""
        f = self._take(seq)
        h, answers = self._receive(f.seq, f.count, f.pending, f.sent_ns, timeout)
        return _raw(answers[0], h)

    def wait(self, seq: int | None = None, timeout: float = 1.0) -> Any:
        """Like :meth:`wait_response`, as a :class:`Solution` (for a
        :meth:`submit` request; :class:`ForwardSolution` or
        :class:`FkSolution` for a one-sample request of those kinds, the list
        of :meth:`wait_window` for a window of several)."""
        f = self._take(seq)
        if f.count != 1 or f.kind is not Kind.INVERSE:
            h, answers = self._receive(f.seq, f.count, f.pending, f.sent_ns, timeout)
            make = _RESULT[f.kind]
            results = [make(u, h[_H_SERVICE_NS], f.seq) for u in answers]
            return results[0] if f.count == 1 else results
        u, service_ns = self._await(f.seq, f.pending, f.sent_ns, timeout)
        return _solution(u, service_ns, f.seq)

    def wait_window(self, seq: int | None = None, timeout: float = 1.0) -> list[Any]:
        """Waits for the answers to request ``seq`` (default: the oldest in
        flight): one result per sample, as :meth:`call_window` returns them."""
        f = self._take(seq)
        h, answers = self._receive(f.seq, f.count, f.pending, f.sent_ns, timeout)
        if f.kind is Kind.FK:
            self._fk_in_doubt = False
        make = _RESULT[f.kind]
        service_ns = h[_H_SERVICE_NS]
        return [make(u, service_ns, f.seq) for u in answers]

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
        """Inverse dynamics of one sample: x = pose (x, y, z in m; phi_x,
        phi_y, phi_z in rad), xd and xdd its time derivatives; waits up to
        ``timeout`` s.

        Returns the :class:`Solution` whatever its status. Raises
        :class:`DaemonGone`, :class:`RequestTimeout`, :class:`UnknownStatus`
        or :class:`IpcError`."""
        seq, pending, sent = self._send(t, x, xd, xdd, Kind.INVERSE, _wire.FLAG_SKIP_LAMBDA if skip_lambda else 0)
        u, service_ns = self._await(seq, pending, sent, timeout)
        return _solution(u, service_ns, seq)

    #: :meth:`solve` under the name of the Rust client's call.
    inverse = solve

    def solve_sample(self, s: Sample, timeout: float = 1.0) -> Solution:
        """:meth:`solve` for a :class:`~sgp.trajectory.Sample`."""
        return self.solve(s.t, s.x, s.xd, s.xdd, timeout)

    def forward(
        self,
        state: Sample | Sequence[Any],
        tau: Sequence[float],
        timeout: float = 1.0,
        *,
        skip_lambda: bool = False,
    ) -> ForwardSolution:
        """Forward dynamics: the platform's acceleration x'' (and lambda)
        under the actuator forces ``tau`` (N) in the state ``state`` (a
        :class:`~sgp.trajectory.Sample` or (t, x, xd[, xdd]); its xdd is not
        sent). Returns the :class:`ForwardSolution` whatever its status."""
        t, x, xd = state[0], state[1], state[2]
        seq, pending, sent = self._send(t, x, xd, tau, Kind.FORWARD, _wire.FLAG_SKIP_LAMBDA if skip_lambda else 0)
        u, service_ns = self._await(seq, pending, sent, timeout)
        return _forward_solution(u, service_ns, seq)

    def fk(
        self,
        t: float,
        d: Sequence[float],
        d_dot: Sequence[float] | None = None,
        d_ddot: Sequence[float] | None = None,
        start: Any = "previous",
        timeout: float = 1.0,
    ) -> FkSolution:
        """Forward kinematics: the pose (and its rates) of the limb lengths
        ``d`` (m) and their rates ``d_dot``, ``d_ddot`` (None: zeros) at time
        ``t``. ``start``: ``'previous'`` (this client's previous fk answer,
        kept by the daemon; cold the first time), ``'cold'`` (the platform's
        home pose, or the derived default) or a pose (x, y, z, phi_x, phi_y,
        phi_z). Returns the :class:`FkSolution` whatever its status.

        After a timeout or a reconnect, ``'previous'`` starts cold: the
        daemon's warm start is unknown then (the timed-out request may or
        may not have been solved)."""
        if start == "previous" and self._fk_in_doubt:
            start = "cold"
        flags, guess = _fk_start(start)
        seq, pending, sent = self._send(
            t, d, _ZEROS6 if d_dot is None else d_dot, _ZEROS6 if d_ddot is None else d_ddot,
            Kind.FK, flags, guess,
        )
        u, service_ns = self._await(seq, pending, sent, timeout)
        self._fk_in_doubt = False
        return _fk_solution(u, service_ns, seq)

    def call_window(
        self,
        kind: Kind | int | str,
        samples: Sequence[Sequence[Any]],
        timeout: float = 1.0,
        *,
        skip_lambda: bool = False,
        start: Any = "previous",
        reset: bool = False,
    ) -> list[Any]:
        """One request of ``samples`` (1 to ``WINDOW``) of ``kind``
        (:class:`~sgp._wire.Kind`, its code, or ``'inverse'``, ``'forward'``,
        ``'fk'``), answered in one response: one result per sample, in order
        (:class:`Solution`, :class:`ForwardSolution` or :class:`FkSolution`,
        any status).

        Each sample is (t, a, b, c): inverse (t, x, xd, xdd) (a
        :class:`~sgp.trajectory.Sample` is one), forward (t, x, xd, tau), fk
        (t, d, d_dot, d_ddot) (b or c None: zeros). ``start`` (fk): where the
        window's first sample starts, as in :meth:`fk`; each later sample
        starts from the one before. ``service_ns`` is the whole window's.
        Cue: each sample (t, (fx, fy, fz, wx, wy, wz), None, None), one
        :class:`CueSolution` each; ``reset`` resets this client's cueing
        state before the first."""
        kind, flags, guess = self._window_header(kind, skip_lambda, start, reset)
        seq, pending, sent, n = self._send_window(kind, samples, flags, guess)
        h, answers = self._receive(seq, n, pending, sent, timeout)
        if kind is Kind.FK:
            self._fk_in_doubt = False
        make = _RESULT[kind]
        service_ns = h[_H_SERVICE_NS]
        return [make(u, service_ns, seq) for u in answers]

    def cue(
        self,
        t: float,
        f: Sequence[float],
        w: Sequence[float],
        reset: bool = False,
        timeout: float = 1.0,
    ) -> CueSolution:
        """Motion cueing of one vehicle sample through this client's cueing
        state in the daemon (docs/wire.md "Motion cueing"): time ``t`` (s,
        each sample the daemon's ``--cue-rate`` step after the previous),
        the specific force ``f`` at the driver's head (m/s^2, vehicle frame,
        (0, 0, g) at rest) and the angular velocity ``w`` (rad/s).
        ``reset``: back to the neutral pose at rest first (with the first
        sample, and after a timeout, when the daemon's state is unknown).
        Returns the :class:`CueSolution` whatever its status."""
        if len(f) != 3 or len(w) != 3:
            raise ValueError(f"f and w need 3 numbers each, got {len(f)}, {len(w)}")
        flags = _wire.FLAG_CUE_RESET if reset else 0
        seq, pending, sent = self._send(t, (*f, *w), _ZEROS6, _ZEROS6, Kind.CUE, flags)
        u, service_ns = self._await(seq, pending, sent, timeout)
        return _cue_solution(u, service_ns, seq)

    # -- failure path ---------------------------------------------------

    def _drop(self, f: _InFlight) -> None:
        self._in_flight.remove(f)
        f.pending.delete()

    def _timed_out(self, seq: int, pending: Any, timeout: float) -> Exception:
        """After a timeout: is the daemon gone, or just slow?"""
        self._fk_in_doubt = True
        if pending.number_of_server_connections == 0 or not self.daemon_alive():
            self._node.try_cleanup_dead_nodes()
            return DaemonGone(self.service)
        return RequestTimeout(seq, timeout)

    def __repr__(self) -> str:
        return (
            f"Client(service={self.service!r}, wait={self.wait_mode.value!r}, "
            f"tag={self.tag:#x}, in_flight={self.in_flight})"
        )


