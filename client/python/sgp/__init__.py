"""sgp: inverse dynamics, forward dynamics, forward kinematics and
simulation of Stewart-Gough platforms, in this process on numpy arrays (the
native module ``sgp._sgp``) and through ``sgpd`` over iceoryx2 shared memory
(the client).

>>> import numpy as np, sgp
>>> model = sgp.Platform.preset("tsai2000")
>>> x = np.tile([-1.5, 0.0, 1.0, 0.0, 0.0, 0.0], (1000, 1))
>>> tau, lam, status = sgp.inverse(model, x, np.zeros_like(x), np.zeros_like(x))
>>> int(status.max()), tau.shape, lam.shape
(0, (1000, 6), (1000, 18))
>>> with sgp.Client("sgp/inverse-dynamics", wait="spin") as c:   # doctest: +SKIP
...     s = c.solve(0.0, [-1.5, 0, 1, 0, 0, 0], [0.6, 0.6, 0.6, 0, 0, 0], [0] * 6)
...     s.status, s.tau

See ``docs/python.md``.
"""

from . import limits, workspace
from ._sgp import SIMD, STATUS_NAMES, Platform, fk, forward, inverse, retime, simulate
from ._wire import DEFAULT_SERVICE, MAX_IN_FLIGHT, WINDOW, WIRE_VERSION, Kind, Status
from .batch import BatchSummary, solve_csv, solve_samples
from .client import Client, CueSolution, FkSolution, ForwardSolution, RawResponse, Solution, WaitMode, quiet_iceoryx2
from .errors import (
    BridgeGone,
    BridgeRefused,
    ConnectFailed,
    DaemonGone,
    IncompatibleDaemon,
    IpcError,
    NoBridge,
    NoDaemon,
    NothingInFlight,
    PlatformError,
    PlatformFormatError,
    PlatformInvalid,
    PlatformMismatch,
    PlatformReadError,
    PlatformSyntaxError,
    PlatformUnknown,
    RequestTimeout,
    RetimeError,
    RetimeInfeasible,
    ResponseMismatch,
    SgpError,
    TooManyClients,
    TooManyInFlight,
    TrajectoryError,
    UnknownPlatform,
    UnknownStatus,
    VersionMismatch,
)
from .identity import HASH_SCHEME, PlatformId, platform_hash, platform_id
from .trajectory import Case, Sample

__all__ = [
    "DEFAULT_SERVICE",
    "HASH_SCHEME",
    "MAX_IN_FLIGHT",
    "SIMD",
    "STATUS_NAMES",
    "WINDOW",
    "WIRE_VERSION",
    "BatchSummary",
    "BridgeGone",
    "BridgeRefused",
    "Case",
    "Client",
    "ConnectFailed",
    "DaemonGone",
    "CueSolution",
    "FkSolution",
    "ForwardSolution",
    "IncompatibleDaemon",
    "IpcError",
    "Kind",
    "NoBridge",
    "NoDaemon",
    "NothingInFlight",
    "Platform",
    "PlatformError",
    "PlatformFormatError",
    "PlatformId",
    "PlatformInvalid",
    "PlatformMismatch",
    "PlatformReadError",
    "PlatformSyntaxError",
    "PlatformUnknown",
    "RawResponse",
    "RetimeError",
    "RetimeInfeasible",
    "RequestTimeout",
    "ResponseMismatch",
    "Sample",
    "SgpError",
    "Solution",
    "Status",
    "TooManyClients",
    "TooManyInFlight",
    "TrajectoryError",
    "UnknownPlatform",
    "UnknownStatus",
    "VersionMismatch",
    "WaitMode",
    "fk",
    "forward",
    "inverse",
    "limits",
    "platform_hash",
    "platform_id",
    "quiet_iceoryx2",
    "retime",
    "simulate",
    "solve_csv",
    "solve_samples",
    "workspace",
]
