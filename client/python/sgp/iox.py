"""sgp's iceoryx2 in Python, as in the Rust processes
(``sgp_ipc::service``): the pinned version, the configuration
(``SGP_IOX2_ROOT``), nodes, the request-response service and its errors,
and what the service's attributes say the daemon serves. Shared by the
client (:mod:`sgp.client`) and the tools that look at services."""

from __future__ import annotations

import ctypes
import importlib.metadata
import os
from typing import Any

import iceoryx2 as iox

from . import _wire
from ._wire import RequestHeader, ResponseHeader, SampleIn, SampleOut
from .errors import ConnectFailed, IncompatibleDaemon, TooManyClients, VersionMismatch
from .identity import HASH_SCHEME, PlatformId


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

