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
import importlib.metadata
import itertools
import math
import os
import struct
import time
from dataclasses import dataclass
from typing import Any, Iterable, NamedTuple, Sequence

import iceoryx2 as iox

from . import _wire
from ._wire import Kind, RequestHeader, ResponseHeader, SampleIn, SampleOut, Status
from .errors import (
    ConnectFailed,
    DaemonGone,
    IncompatibleDaemon,
    IpcError,
    NoDaemon,
    NothingInFlight,
    PlatformMismatch,
    PlatformUnknown,
    RequestTimeout,
    ResponseMismatch,
    TooManyClients,
    TooManyInFlight,
    UnknownStatus,
    VersionMismatch,
)
from .identity import HASH_SCHEME, PlatformId
from .trajectory import Sample

#: Longest single blocking wait; the client re-checks its deadline after each.
WAIT_SLICE_NS = 20_000_000
#: Shortest blocking wait: iceoryx2 0.10 treats a zero timeout as "forever".
MIN_WAIT_NS = 1_000_000
#: How often the client looks for the daemon while it waits for one (s).
CONNECT_POLL_S = 0.010
#: The most samples one request carries.
WINDOW = _wire.WINDOW

_IN = struct.Struct(SampleIn.FORMAT)
_HDR = struct.Struct(RequestHeader.FORMAT)
_OUT = struct.Struct(SampleOut.FORMAT)
_RHDR = struct.Struct(ResponseHeader.FORMAT)
_U64 = (1 << 64) - 1
_ZEROS6 = (0.0,) * 6
# The largest request and response payloads (a port's chunks hold WINDOW samples).
_IN_BYTES = SampleIn.SIZE * WINDOW
_OUT_BYTES = SampleOut.SIZE * WINDOW
_OUT_SIZE = SampleOut.SIZE


def _pack_samples(buf: Any, offset: int, samples: Sequence[Any]) -> None:
    """Writes ``samples`` (each (t, a, b, c); b or c None: zeros) as
    ``SampleIn`` structs into ``buf`` from byte ``offset`` on: the shared
    memory of a loan (the local client) or a query's bytes (the remote one).
    Raises ValueError naming the sample that is not (t, 6, 6, 6 numbers)."""
    pack = _IN.pack_into
    size = SampleIn.SIZE
    for k, s in enumerate(samples):
        if len(s) != 4:
            raise ValueError(f"sample {k}: expected (t, a, b, c), got {len(s)} items")
        t, a, b, c = s
        b = _ZEROS6 if b is None else b
        c = _ZEROS6 if c is None else c
        if len(a) != 6 or len(b) != 6 or len(c) != 6:
            raise ValueError(f"sample {k}: the three vectors need 6 numbers each, got {len(a)}, {len(b)}, {len(c)}")
        pack(buf, offset + k * size, t, *a, *b, *c)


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
# type asserts (~1 us each). Private names, hence the pinned iceoryx2 version
# and the public fallback.
_NATIVE_LOAN = hasattr(iox.Client, "__loan_slice_uninit")
_ASSUME_INIT = getattr(iox.RequestMutUninit, "__assume_init", iox.RequestMutUninit.assume_init)

_OI = _field_index(SampleOut)
_I_STATUS, _I_DETAIL_INDEX, _I_T = _OI["status"].start, _OI["detail_index"].start, _OI["t"].start
_S_A, _S_B, _S_C, _S_LAMBDA = _OI["a"], _OI["b"], _OI["c"], _OI["lambda"]
_I_CONDITION, _I_DETAIL_VALUE = _OI["condition"].start, _OI["detail_value"].start
_I_EXTRA, _I_ITERATIONS, _I_WARNINGS = _OI["extra"].start, _OI["iterations"].start, _OI["warnings"].start
_HI = _field_index(ResponseHeader)
_H_SEQ, _H_TAG, _H_KIND = _HI["seq"].start, _HI["tag"].start, _HI["kind"].start
_H_STATUS, _H_COUNT, _H_SERVICE_NS = _HI["status"].start, _HI["count"].start, _HI["service_ns"].start
_STATUS_BY_CODE: dict[int, Status] = {s.value: s for s in Status}
_KIND_BY_NAME: dict[str, Kind] = {k.name.lower(): k for k in Kind}


class RawResponse(NamedTuple):
    """A copy of the answer to one sample, whatever its status, with its
    response header's seq, tag and service time (see docs/wire.md).

    For inverse dynamics ``tau``, ``d``, ``d_dot`` are the answer's ``a``,
    ``b``, ``c``; for the other kinds they hold what ``a``, ``b``, ``c``
    mean there (forward: x'', zeros, zeros; fk: x, x', x'')."""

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
    #: forward: the scaled mass matrix's condition; fk: the length residual (m); else NaN.
    extra: float = math.nan
    #: fk: Newton steps taken; else 0.
    iterations: int = 0
    #: The request kind code.
    kind: int = 1


class Solution(NamedTuple):
    """The daemon's answer to one inverse-dynamics sample.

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
    #: The daemon's own service time for this request (ns; for a window, the whole window's).
    service_ns: int
    #: The request's sequence number.
    seq: int

    @property
    def ok(self) -> bool:
        """Whether the sample was solved."""
        return self.status is Status.OK


class ForwardSolution(NamedTuple):
    """The daemon's answer to one forward-dynamics sample (x, x', tau -> x'').

    When ``status`` is not :attr:`Status.OK`, ``xdd`` and ``lambda_`` are zero."""

    #: The sample time (s), echoed.
    t: float
    #: The outcome.
    status: Status
    #: The pose's second derivative x'' (m/s^2, rad/s^2, roll-pitch-yaw).
    xdd: tuple[float, ...]
    #: Limb forces on the platform (N, world frame), as in :class:`Solution`.
    lambda_: tuple[float, ...]
    #: 1-norm condition number of the platform's 6x6 system.
    condition: float
    #: 1-norm condition number of the scaled actuator-space mass matrix.
    mass_condition: float
    #: What the status is about (docs/wire.md), else 0.
    detail_index: int
    #: The value the status is about, else NaN.
    detail_value: float
    #: The daemon's own service time for this request (ns).
    service_ns: int
    #: The request's sequence number.
    seq: int

    @property
    def ok(self) -> bool:
        """Whether the sample was solved."""
        return self.status is Status.OK


class FkSolution(NamedTuple):
    """The daemon's answer to one forward-kinematics sample (d, d', d'' ->
    x, x', x''). When ``status`` is not :attr:`Status.OK`, ``x``, ``xd`` and
    ``xdd`` are zero (``assembly_mode``: ``x`` is the pose found)."""

    #: The sample time (s), echoed.
    t: float
    #: The outcome.
    status: Status
    #: The pose (x, y, z in m; phi_x, phi_y, phi_z in rad).
    x: tuple[float, ...]
    #: Its first time derivative (zeros when d' was zero).
    xd: tuple[float, ...]
    #: Its second time derivative.
    xdd: tuple[float, ...]
    #: 1-norm condition number of the scaled Jacobian at the answer.
    condition: float
    #: The largest length residual max_i |d_i(x) - d_i| (m).
    residual: float
    #: Newton steps taken.
    iterations: int
    #: What the status is about (docs/wire.md), else 0.
    detail_index: int
    #: The value the status is about, else NaN.
    detail_value: float
    #: The daemon's own service time for this request (ns).
    service_ns: int
    #: The request's sequence number.
    seq: int

    @property
    def ok(self) -> bool:
        """Whether the sample was solved."""
        return self.status is Status.OK


class CueSolution(NamedTuple):
    """The daemon's answer to one motion-cueing sample (a vehicle sample ->
    the next platform sample; docs/wire.md "Motion cueing"): the columns
    ``sgp cue`` writes.

    ``cued`` False: the sample was refused (``status`` says why:
    ``non_finite_input``, ``bad_time_step``, ``no_neutral``, ...) and the
    daemon kept this client's state; then everything but ``t``, ``status``
    and the details is zero (``kappa`` NaN). ``cued`` True with a status
    other than ``ok``: the platform sample's inverse solve failed (``tau``
    and ``d`` zero), the motion is still given."""

    #: The sample time (s), echoed.
    t: float
    #: The outcome: ok, the solve's failure, or why the sample was not cued.
    status: Status
    #: Whether the sample was cued (the state advanced).
    cued: bool
    #: The platform's pose (x, y, z in m; phi_x, phi_y, phi_z in rad).
    x: tuple[float, ...]
    #: Its first time derivative.
    xd: tuple[float, ...]
    #: Its second time derivative.
    xdd: tuple[float, ...]
    #: Actuator forces tau_1..tau_6 (N).
    tau: tuple[float, ...]
    #: Limb lengths d_1..d_6 (m).
    d: tuple[float, ...]
    #: Specific force delivered at the head (m/s^2, platform frame).
    f_d: tuple[float, ...]
    #: The platform's angular velocity (rad/s, platform frame).
    omega_d: tuple[float, ...]
    #: The governor's cut kappa in [0, 1] (1: none); NaN when not cued.
    kappa: float
    #: The cue flags: ``_wire.CUE_FLAG_NAMES`` bits (tilt_clipped, governed, held).
    cue_flags: int
    #: The design limits broken: ``_wire.WARNING_NAMES`` bits.
    warnings: int
    #: 1-norm condition number of the platform's 6x6 system (NaN if not reached).
    condition: float
    #: What the status (or the first warning) is about (docs/wire.md), else 0.
    detail_index: int
    #: The value the status (or the first warning) is about, else NaN.
    detail_value: float
    #: The daemon's own service time for this request (ns).
    service_ns: int
    #: The request's sequence number.
    seq: int

    @property
    def ok(self) -> bool:
        """Whether the sample was cued and its platform sample solved."""
        return self.cued and self.status is Status.OK


_tuple_new = tuple.__new__


def _status(code: int) -> Status:
    status = _STATUS_BY_CODE.get(code)
    if status is None:
        raise UnknownStatus(code)
    return status


def _solution(u: tuple[Any, ...], service_ns: int = 0, seq: int = 0) -> Solution:
    """The :class:`Solution` of an unpacked ``sgp.SampleOut.v2`` (inverse)."""
    status = _STATUS_BY_CODE.get(u[_I_STATUS])
    if status is None:
        raise UnknownStatus(u[_I_STATUS])
    # tuple.__new__ is what Solution(...) ends in, without its Python frame.
    return _tuple_new(Solution, (
        u[_I_T], status, u[_S_A], u[_S_LAMBDA], u[_S_B], u[_S_C], u[_I_CONDITION],
        u[_I_DETAIL_INDEX], u[_I_DETAIL_VALUE], service_ns, seq,
    ))


def _forward_solution(u: tuple[Any, ...], service_ns: int = 0, seq: int = 0) -> ForwardSolution:
    """The :class:`ForwardSolution` of an unpacked ``sgp.SampleOut.v2``."""
    return _tuple_new(ForwardSolution, (
        u[_I_T], _status(u[_I_STATUS]), u[_S_A], u[_S_LAMBDA], u[_I_CONDITION], u[_I_EXTRA],
        u[_I_DETAIL_INDEX], u[_I_DETAIL_VALUE], service_ns, seq,
    ))


def _fk_solution(u: tuple[Any, ...], service_ns: int = 0, seq: int = 0) -> FkSolution:
    """The :class:`FkSolution` of an unpacked ``sgp.SampleOut.v2``."""
    return _tuple_new(FkSolution, (
        u[_I_T], _status(u[_I_STATUS]), u[_S_A], u[_S_B], u[_S_C], u[_I_CONDITION], u[_I_EXTRA],
        u[_I_ITERATIONS], u[_I_DETAIL_INDEX], u[_I_DETAIL_VALUE], service_ns, seq,
    ))


def _cue_solution(u: tuple[Any, ...], service_ns: int = 0, seq: int = 0) -> CueSolution:
    """The :class:`CueSolution` of an unpacked ``sgp.SampleOut.v2`` (cue)."""
    lam = u[_S_LAMBDA]
    kappa = u[_I_EXTRA]
    return _tuple_new(CueSolution, (
        u[_I_T], _status(u[_I_STATUS]), not math.isnan(kappa), u[_S_A], u[_S_B], u[_S_C],
        lam[_wire.CUE_TAU:_wire.CUE_TAU + 6], lam[_wire.CUE_D:_wire.CUE_D + 6],
        lam[_wire.CUE_F_D:_wire.CUE_F_D + 3], lam[_wire.CUE_OMEGA_D:_wire.CUE_OMEGA_D + 3],
        kappa, u[_I_ITERATIONS], u[_I_WARNINGS], u[_I_CONDITION],
        u[_I_DETAIL_INDEX], u[_I_DETAIL_VALUE], service_ns, seq,
    ))


#: The result type of each kind's answers.
_RESULT = {Kind.INVERSE: _solution, Kind.FORWARD: _forward_solution, Kind.FK: _fk_solution, Kind.CUE: _cue_solution}


def _raw(u: tuple[Any, ...], h: tuple[Any, ...]) -> RawResponse:
    """The :class:`RawResponse` of an unpacked ``sgp.SampleOut.v2`` and its
    unpacked ``sgp.ResponseHeader.v2``."""
    return RawResponse(
        h[_H_SEQ], h[_H_TAG], u[_I_STATUS], u[_I_DETAIL_INDEX], u[_I_T],
        u[_S_A], u[_S_LAMBDA], u[_S_B], u[_S_C],
        u[_I_CONDITION], u[_I_DETAIL_VALUE], h[_H_SERVICE_NS],
        u[_I_EXTRA], u[_I_ITERATIONS], h[_H_KIND],
    )


def _kind(kind: Kind | int | str) -> Kind:
    """``kind`` as a :class:`Kind` (a Kind, its code or its name)."""
    if isinstance(kind, str):
        try:
            return _KIND_BY_NAME[kind.lower()]
        except KeyError:
            raise ValueError(f"unknown kind {kind!r}: inverse, forward, fk or cue") from None
    return Kind(kind)


def _fk_start(start: Any) -> tuple[int, Sequence[float]]:
    """The header flags and guess of an fk ``start``: ``'previous'``,
    ``'cold'`` or a pose of 6 numbers."""
    if isinstance(start, str):
        if start == "previous":
            return 0, _ZEROS6
        if start == "cold":
            return _wire.FLAG_FK_COLD, _ZEROS6
        raise ValueError(f"start must be 'previous', 'cold' or a pose of 6 numbers, got {start!r}")
    if start is None:
        return 0, _ZEROS6
    guess = tuple(start)
    if len(guess) != 6:
        raise ValueError(f"a start pose needs 6 numbers x, y, z, phi_x, phi_y, phi_z, got {len(guess)}")
    return _wire.FLAG_FK_GUESS, guess


@dataclass(slots=True)
class _InFlight:
    seq: int
    sent_ns: int
    pending: Any  # iox.PendingResponse
    kind: Kind
    count: int


_tags = itertools.count()
_nodes = itertools.count()


def take_in_flight(in_flight: list[Any], seq: int | None) -> Any:
    """Removes request ``seq`` (default: the oldest) from ``in_flight`` (a
    list of records with a ``seq``, oldest first) and returns it; the local
    and the remote client keep theirs so."""
    if not in_flight:
        raise NothingInFlight("no request in flight")
    if seq is None:
        return in_flight.pop(0)
    for k, f in enumerate(in_flight):
        if f.seq == seq:
            return in_flight.pop(k)
    raise NothingInFlight(f"request {seq} is not in flight")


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


#: The environment variable that gives sgp's processes their own iceoryx2
#: root, as in the Rust processes (``sgp_ipc::service::ROOT_ENV``).
ROOT_ENV = "SGP_IOX2_ROOT"


def iceoryx2_config() -> Any:
    """The iceoryx2 configuration of every sgp process, the same as the Rust
    ``sgp_ipc::service::config``: iceoryx2's built-in defaults (root
    ``/tmp/iceoryx2/``, shared-memory prefix ``iox2_``), or, with
    ``SGP_IOX2_ROOT`` set to an absolute directory, that directory as the
    root and ``iox2_`` followed by the FNV-1a hash of it (8 hex digits) and
    ``_`` as the prefix, so that a Python client reaches a daemon started
    with the same value and no other. A value that is not an absolute path
    raises :class:`ConnectFailed` naming the variable."""
    config = iox.config.default()
    root = os.environ.get(ROOT_ENV, "")
    if not root:
        return config
    directory = root if root.endswith("/") else root + "/"
    if not directory.startswith("/"):
        raise ConnectFailed(f"{ROOT_ENV}={root!r} is not an absolute directory path iceoryx2 accepts")
    h = 0x811C9DC5
    for b in directory.encode():
        h = ((h ^ b) * 0x01000193) & 0xFFFFFFFF
    try:
        config.global_cfg.root_path = iox.Path.new(directory)
        config.global_cfg.prefix = iox.FileName.new(f"iox2_{h:08x}_")
    except iox.SemanticStringError as e:
        raise ConnectFailed(f"{ROOT_ENV}={root!r} is not an absolute directory path iceoryx2 accepts: {e}") from e
    return config


def make_node(name: str) -> Any:
    """This process's iceoryx2 node named ``name``, in the configuration of
    every sgp process (:func:`iceoryx2_config`), iceoryx2's own signal
    handling off."""
    try:
        return (
            iox.NodeBuilder.new()
            .config(iceoryx2_config())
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
            f"(wire v{_wire.WIRE_VERSION}, types [{SampleIn.type_name()}] + {RequestHeader.type_name()} -> "
            f"[{SampleOut.type_name()}] + {ResponseHeader.type_name()}): {reason}",
        )
    if reason in _TOO_MANY:
        return TooManyClients(service, reason)
    return ConnectFailed(f"cannot open service `{service}`: {reason}")


def open_request_response(
    node: Any,
    service: str,
    request: type[ctypes.Structure] = SampleIn,
    header: type[ctypes.Structure] = RequestHeader,
    response: type[ctypes.Structure] = SampleOut,
    response_header: type[ctypes.Structure] = ResponseHeader,
    *,
    slices: bool = True,
) -> Any:
    """Opens (never creates) the request-response service ``service`` with the
    wire types and the behaviour flags of ``docs/wire.md``, no limits: the
    payloads are slices of ``request`` and ``response`` (``slices=False``:
    one of each, as version 1 had), the user headers ``header`` and
    ``response_header``.

    Raises iceoryx2's ``RequestResponseOpenError`` unchanged when the service
    does not exist (the caller retries), and the matching :class:`SgpError`
    for every other reason. The type parameters exist for the tests (a struct
    with another name or size must be refused).
    """
    try:
        name = iox.ServiceName.new(service)
    except iox.SemanticStringError as e:
        raise ConnectFailed(f"`{service}` is not a valid service name: {e}") from e
    req_type, resp_type = (iox.Slice[request], iox.Slice[response]) if slices else (request, response)
    builder = (
        node.service_builder(name)
        .request_response(req_type, resp_type)
        .request_header(header)
        .response_header(response_header)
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


def _attribute(attributes: Any, key: str) -> str | None:
    """The first value of ``key`` in an iceoryx2 ``AttributeSet``, or None."""
    values = attributes.key_values(iox.AttributeKey.new(key))
    return values[0].to_string() if values else None


def served_platform(rr: Any) -> tuple[str | None, PlatformId | None, str]:
    """What the request-response service ``rr`` says its daemon serves (its
    attributes, docs/wire.md "Services"): (the ``sgp.serves`` value, the
    platform or None, why there is none). The Rust twin is
    ``sgp_ipc::attributes::served``."""
    attributes = rr.attributes
    return served_platform_by(lambda key: _attribute(attributes, key))


def served_platform_by(get: Any) -> tuple[str | None, PlatformId | None, str]:
    """:func:`served_platform` by the values ``get(key)`` gives for the
    attribute keys: a service's attributes, or the same pairs as the Zenoh
    bridge relays them (:mod:`sgp.remote`). Rust: ``attributes::served_by``."""
    serves = get(_wire.ATTR_SERVES)
    if serves is None:
        return None, None, (
            f"its service has no `{_wire.ATTR_SERVES}` attribute: an sgpd of another build, "
            "without the platform attributes"
        )
    if serves == _wire.SERVES_ECHO:
        return serves, None, "it is `sgpd --echo`, which answers zeros"
    if serves != _wire.SERVES_PHYSICS:
        return serves, None, f"its service says `{_wire.ATTR_SERVES}` = `{serves}`, unknown to this client"
    scheme = get(_wire.ATTR_PLATFORM_SCHEME)
    if scheme != HASH_SCHEME:
        return serves, None, (
            f"its service has no `{_wire.ATTR_PLATFORM_SCHEME}` attribute" if scheme is None
            else f"its platform hash is of scheme `{scheme}`, this client knows `{HASH_SCHEME}` only"
        )
    digest = get(_wire.ATTR_PLATFORM_HASH)
    try:
        platform = PlatformId.of(digest or "")
    except ValueError:
        return serves, None, f"its `{_wire.ATTR_PLATFORM_HASH}` attribute {digest!r} is not 64 hex digits"
    name = get(_wire.ATTR_PLATFORM_NAME) or ""
    return serves, PlatformId(name, platform.hash), ""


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
        self._open()

    # -- connection -----------------------------------------------------

    def _open(self) -> None:
        # A new connection: the daemon's fk warm start for us is unknown.
        self._fk_in_doubt = True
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
        except struct.error as e:
            loan.delete()
            raise TypeError(f"the fk start pose must be numbers: {e}") from e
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
        loan = self._loan_request(1)
        try:
            addr = loan.payload_ptr
            _IN.pack_into(self._views.get(addr) or self._view(addr, _IN_BYTES), 0, t, *a, *b, *c)
        except struct.error as e:
            loan.delete()
            raise TypeError(f"the sample's t and vectors must be numbers: {e}") from e
        except BaseException:
            loan.delete()
            raise
        seq = self._next_seq
        pending, sent = self._send_loan(loan, seq, kind, flags, guess)
        return seq, pending, sent

    def _send_window(
        self, kind: Kind, samples: Sequence[Sequence[Any]], flags: int, guess: Sequence[float]
    ) -> tuple[int, Any, int, int]:
        """Writes a request of ``samples`` (each t, a, b, c; b or c None: zeros)
        in place and sends it. Returns (seq, pending, send time, count)."""
        n = len(samples)
        loan = self._loan_request(n)
        try:
            addr = loan.payload_ptr
            view = self._views.get(addr) or self._view(addr, _IN_BYTES)
            _pack_samples(view, 0, samples)
        except struct.error as e:
            loan.delete()
            raise TypeError(f"the samples' t and vectors must be numbers: {e}") from e
        except BaseException:
            loan.delete()
            raise
        seq = self._next_seq
        pending, sent = self._send_loan(loan, seq, kind, flags, guess)
        return seq, pending, sent, n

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
