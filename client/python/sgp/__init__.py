"""sgp: the Python client of ``sgpd``, real-time inverse dynamics, forward
dynamics and forward kinematics of Stewart-Gough platforms over iceoryx2
shared memory.

>>> import sgp
>>> with sgp.Client("sgp/inverse-dynamics", wait="spin") as c:   # doctest: +SKIP
...     s = c.solve(0.0, [-1.5, 0, 1, 0, 0, 0], [0.6, 0.6, 0.6, 0, 0, 0], [0] * 6)
...     s.status, s.tau

See ``docs/python.md``.
"""

from ._wire import DEFAULT_SERVICE, MAX_IN_FLIGHT, WINDOW, WIRE_VERSION, Kind, Status
from .batch import BatchSummary, solve_csv, solve_samples
from .client import Client, FkSolution, ForwardSolution, RawResponse, Solution, WaitMode, quiet_iceoryx2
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
    PlatformMismatch,
    PlatformUnknown,
    RequestTimeout,
    ResponseMismatch,
    SgpError,
    TooManyClients,
    TooManyInFlight,
    TrajectoryError,
    UnknownStatus,
    VersionMismatch,
)
from .identity import HASH_SCHEME, PlatformId, platform_hash, platform_id
from .trajectory import Case, Sample

__all__ = [
    "DEFAULT_SERVICE",
    "HASH_SCHEME",
    "MAX_IN_FLIGHT",
    "WINDOW",
    "WIRE_VERSION",
    "BatchSummary",
    "BridgeGone",
    "BridgeRefused",
    "Case",
    "Client",
    "ConnectFailed",
    "DaemonGone",
    "FkSolution",
    "ForwardSolution",
    "IncompatibleDaemon",
    "IpcError",
    "Kind",
    "NoBridge",
    "NoDaemon",
    "NothingInFlight",
    "PlatformId",
    "PlatformMismatch",
    "PlatformUnknown",
    "RawResponse",
    "RequestTimeout",
    "ResponseMismatch",
    "Sample",
    "SgpError",
    "Solution",
    "Status",
    "TooManyClients",
    "TooManyInFlight",
    "TrajectoryError",
    "UnknownStatus",
    "VersionMismatch",
    "WaitMode",
    "platform_hash",
    "platform_id",
    "quiet_iceoryx2",
    "solve_csv",
    "solve_samples",
]
