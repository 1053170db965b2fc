"""The daemon's answers as Python values: :class:`RawResponse` (any
status, any kind) and one named tuple per kind (:class:`Solution`,
:class:`ForwardSolution`, :class:`FkSolution`, :class:`CueSolution`), made
from the tuple ``struct.unpack`` gives of a ``sgp.SampleOut.v2`` (and of
its ``sgp.ResponseHeader.v2``). Shared by the local client
(:mod:`sgp.client`) and the remote one (:mod:`sgp.remote`)."""

from __future__ import annotations

import ctypes
import math
from typing import Any, NamedTuple

from . import _wire
from ._wire import Kind, ResponseHeader, SampleOut, Status
from .errors import UnknownStatus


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


_OI = _field_index(SampleOut)
_I_STATUS, _I_DETAIL_INDEX, _I_T = _OI["status"].start, _OI["detail_index"].start, _OI["t"].start
_S_A, _S_B, _S_C, _S_LAMBDA = _OI["a"], _OI["b"], _OI["c"], _OI["lambda"]
_I_CONDITION, _I_DETAIL_VALUE = _OI["condition"].start, _OI["detail_value"].start
_I_EXTRA, _I_ITERATIONS, _I_WARNINGS = _OI["extra"].start, _OI["iterations"].start, _OI["warnings"].start
_HI = _field_index(ResponseHeader)
_H_SEQ, _H_TAG, _H_KIND = _HI["seq"].start, _HI["tag"].start, _HI["kind"].start
_H_STATUS, _H_COUNT, _H_SERVICE_NS = _HI["status"].start, _HI["count"].start, _HI["service_ns"].start
_STATUS_BY_CODE: dict[int, Status] = {s.value: s for s in Status}


def _solved(answer: Any) -> bool:
    """Whether the sample was solved (its status is :attr:`Status.OK`)."""
    return answer.status is Status.OK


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

    ok = property(_solved)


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

    ok = property(_solved)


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

    ok = property(_solved)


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


