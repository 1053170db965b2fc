"""The exceptions of the sgp Python client.

Every exception the client raises on purpose is an :class:`SgpError`. The
iceoryx2 exception that caused one, if any, is chained as ``__cause__``.
"""

from __future__ import annotations


class SgpError(Exception):
    """Base class of every sgp client error."""


class NoDaemon(SgpError):
    """No ``sgpd`` serves the service (none appeared within the connect timeout)."""

    def __init__(self, service: str, waited_s: float) -> None:
        super().__init__(
            f"no sgpd serves `{service}` (waited {waited_s:.1f} s); "
            f"start one with `sgpd --service {service}`"
        )
        self.service = service
        self.waited_s = waited_s


class IncompatibleDaemon(SgpError):
    """The daemon speaks another wire layout or has other service settings.

    ``reason`` is iceoryx2's word for it, for instance
    ``IncompatibleRequestOrResponseType`` (another type name, size or
    alignment: another wire version).
    """

    def __init__(self, service: str, reason: str, message: str | None = None) -> None:
        super().__init__(
            message
            or f"the daemon on `{service}` is incompatible with this client: {reason}"
        )
        self.service = service
        self.reason = reason


class VersionMismatch(IncompatibleDaemon):
    """The daemon (or this environment) runs another iceoryx2 version.

    iceoryx2 0.10.0 reports ``VersionMismatch``; the Python bindings 0.9.x
    report ``ServiceInCorruptedState`` for the same situation.
    """


class TooManyClients(SgpError):
    """The daemon already serves its maximum number of clients (``sgpd --max-clients``)."""

    def __init__(self, service: str, reason: str) -> None:
        super().__init__(
            f"the daemon on `{service}` already serves its maximum number of clients "
            f"(sgpd --max-clients): {reason}"
        )
        self.service = service
        self.reason = reason


class PlatformMismatch(SgpError):
    """The daemon serves another platform than ``Client(require_platform=...)``
    requires (another content hash). ``served`` and ``required`` are
    :class:`~sgp.identity.PlatformId`; the message names both (name and
    first 12 hex digits of the hash)."""

    def __init__(self, service: str, served: object, required: object, message: str | None = None) -> None:
        super().__init__(
            message
            or f"the daemon on `{service}` serves {served}, not {required}, which this client requires"
        )
        self.service = service
        self.served = served
        self.required = required


class PlatformUnknown(PlatformMismatch):
    """``require_platform`` was given, but the daemon does not say that it
    serves a platform: ``sgpd --echo``, or an sgpd of another build without
    the service attributes. ``served`` is None, ``reason`` what the
    service says instead. A :class:`PlatformMismatch`, so that one
    ``except`` catches every refusal of a required platform."""

    def __init__(self, service: str, reason: str, required: object) -> None:
        super().__init__(
            service,
            None,
            required,
            f"the daemon on `{service}` serves no platform this client can check ({reason}), "
            f"and this client requires {required}",
        )
        self.reason = reason


class ConnectFailed(SgpError):
    """A node, service or port could not be made for another reason."""


class DaemonGone(SgpError):
    """The daemon process is gone: dead, stopped, or no server on the service.

    The same :class:`~sgp.Client` reaches a restarted daemon: call
    :meth:`~sgp.Client.reconnect` (or just send again once it is back).
    """

    def __init__(self, service: str, message: str | None = None) -> None:
        super().__init__(
            message or f"the daemon serving `{service}` is gone; call reconnect() once it is back"
        )
        self.service = service


class NoBridge(SgpError):
    """No ``sgp bridge zenoh`` serves the service at the endpoint (Zenoh could
    not connect, or nothing answers the service's keys) within the connect
    timeout (:class:`~sgp.remote.RemoteClient`)."""

    def __init__(self, service: str, endpoint: str, reason: str) -> None:
        super().__init__(f"no sgp bridge serves `{service}` at {endpoint}: {reason}")
        self.service = service
        self.endpoint = endpoint
        self.reason = reason


class BridgeGone(SgpError):
    """A request got no reply and no bridge serves the service any more."""

    def __init__(self, service: str, seq: int) -> None:
        super().__init__(f"no sgp bridge serves `{service}` any more (request {seq} unanswered)")
        self.service = service
        self.seq = seq


class BridgeRefused(SgpError):
    """The bridge refused a request: ``code`` ``malformed`` (not a request
    message) or ``busy`` (too many queries), with its message."""

    def __init__(self, seq: int, code: str, message: str) -> None:
        super().__init__(f"the bridge refused request {seq}: {code}: {message}")
        self.seq = seq
        self.code = code
        self.message = message


class RequestTimeout(SgpError, TimeoutError):
    """No answer within the timeout, and the daemon is alive (only slow)."""

    def __init__(self, seq: int, timeout_s: float) -> None:
        super().__init__(
            f"no answer to request {seq} within {timeout_s * 1e3:.3f} ms (the daemon is alive)"
        )
        self.seq = seq
        self.timeout_s = timeout_s


class TooManyInFlight(SgpError):
    """``MAX_IN_FLIGHT`` requests are already in flight: wait for one first."""


class NothingInFlight(SgpError):
    """``wait()`` was called with no request in flight (or an unknown ``seq``)."""


class ResponseMismatch(SgpError):
    """A response did not carry its request's ``seq`` and ``tag`` (never expected)."""

    def __init__(self, seq: int, tag: int, got_seq: int, got_tag: int) -> None:
        super().__init__(
            f"response for seq {got_seq} tag {got_tag:#x} arrived for request "
            f"seq {seq} tag {tag:#x}"
        )
        self.seq = seq
        self.tag = tag
        self.got_seq = got_seq
        self.got_tag = got_tag


class IpcError(SgpError):
    """iceoryx2 refused a loan, send, receive or wait."""

    def __init__(self, op: str, reason: str) -> None:
        super().__init__(f"iceoryx2 {op} failed: {reason}")
        self.op = op
        self.reason = reason


class UnknownStatus(SgpError):
    """The daemon answered with a status code this client does not know."""

    def __init__(self, code: int) -> None:
        super().__init__(f"the daemon answered unknown status code {code}")
        self.code = code


class TrajectoryError(SgpError, ValueError):
    """A trajectory CSV could not be read; the message names file, line and field."""


class PlatformError(SgpError, ValueError):
    """A platform could not be loaded (:class:`sgp.Platform`): the message
    names the file (or preset), the line and the key. ``origin`` is the file
    path or preset name, ``line`` the 1-based line and ``key`` the TOML key
    (``limb.piston_mass``), each None where it does not apply."""

    def __init__(self, message: str, origin: str | None = None, line: int | None = None,
                 key: str | None = None) -> None:
        super().__init__(message)
        self.origin = origin
        self.line = line
        self.key = key


class PlatformReadError(PlatformError):
    """The platform file could not be read (missing, unreadable); ``origin``
    is its path."""


class PlatformSyntaxError(PlatformError):
    """The platform file is not TOML, or a key is missing, unknown or of the
    wrong type; ``column`` is the 1-based column."""

    def __init__(self, message: str, origin: str | None = None, line: int | None = None,
                 key: str | None = None, column: int | None = None) -> None:
        super().__init__(message, origin, line, key)
        self.column = column


class PlatformInvalid(PlatformError):
    """The platform file parsed, but a value makes no valid platform (a
    negative mass, an asymmetric inertia, an unreachable home pose...)."""


class PlatformFormatError(PlatformError):
    """The file's ``format`` is a version this build does not read
    (``found``)."""

    def __init__(self, message: str, origin: str | None = None, line: int | None = None,
                 key: str | None = None, found: int | None = None) -> None:
        super().__init__(message, origin, line, key)
        self.found = found


class UnknownPlatform(PlatformError):
    """Neither a built-in platform nor a readable ``.toml`` file: ``name``
    is what was asked for, ``known`` the built-in names."""

    def __init__(self, message: str, name: str = "", known: list[str] | None = None) -> None:
        super().__init__(message)
        self.name = name
        self.known = list(known or [])


class RetimeError(SgpError, ValueError):
    """A path could not be retimed (:func:`sgp.retime`): no limit to retime
    against, a bad limit, grid or period, a path that is not one (rows not
    increasing, not finite), or a timing that could not be verified."""

    def __init__(self, message: str, index: int | None = None, s: float | None = None) -> None:
        super().__init__(message)
        self.index = index
        self.s = s


class RetimeInfeasible(RetimeError):
    """The path has no timing within the limits: it passes a pose no timing
    can serve, breaks a geometric limit, or needs forces beyond the limit at
    any speed; ``index`` is the 0-based grid point, ``s`` its path
    parameter."""
