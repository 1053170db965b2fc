"""The Python wire structs against their own layout tables and against the
Rust definitions (``sgp wire --format json`` of the real binary)."""

from __future__ import annotations

import ctypes
import json
import struct

import pytest

from sgp import _wire
from sgp._wire import Request, RequestHeader, Response, Status
from sgp.client import _open_error, check_iceoryx2_version
from sgp import errors as sgp_errors
from sgp.errors import IncompatibleDaemon, TooManyClients, VersionMismatch

from .conftest import run_sgp

STRUCTS = [Request, RequestHeader, Response]


@pytest.fixture(scope="module")
def rust_wire() -> dict:
    out = run_sgp("wire", "--format", "json")
    assert out.returncode == 0, out.stderr.decode()
    return json.loads(out.stdout)


@pytest.mark.parametrize("cls", STRUCTS, ids=lambda c: c.__name__)
def test_ctypes_layout_is_the_layout_table(cls: type[ctypes.Structure]) -> None:
    assert ctypes.sizeof(cls) == cls.SIZE
    assert ctypes.alignment(cls) == 8
    assert [f[0] for f in cls._fields_] == [name for name, _, _ in cls.LAYOUT]
    for name, offset, size in cls.LAYOUT:
        field = getattr(cls, name)
        assert (field.offset, field.size) == (offset, size), name


@pytest.mark.parametrize("cls", STRUCTS, ids=lambda c: c.__name__)
def test_struct_format_is_the_layout_table(cls: type[ctypes.Structure]) -> None:
    fmt = struct.Struct(cls.FORMAT)
    assert fmt.size == cls.SIZE
    # Pack distinct values field by field and find each at its offset.
    values: list[float | int] = []
    for k, (_, ctype) in enumerate(cls._fields_):
        n = getattr(ctype, "_length_", 1)
        values += [k * 100 + i for i in range(n)]
    raw = fmt.pack(*values)
    inst = cls.from_buffer_copy(raw)
    k = 0
    for name, ctype in cls._fields_:
        got = getattr(inst, name)
        n = getattr(ctype, "_length_", 1)
        want = values[k:k + n]
        assert (list(got) if n > 1 else [got]) == want, name
        k += n


@pytest.mark.parametrize("cls", STRUCTS, ids=lambda c: c.__name__)
def test_type_names_carry_the_wire_version(cls: type[ctypes.Structure]) -> None:
    assert cls.type_name() == f"sgp.{cls.__name__}.v{_wire.WIRE_VERSION}"


def test_the_python_module_matches_the_rust_binary(rust_wire: dict) -> None:
    assert rust_wire["wire_version"] == _wire.WIRE_VERSION
    assert rust_wire["iceoryx2_version"] == _wire.ICEORYX2_VERSION
    assert rust_wire["default_service"] == _wire.DEFAULT_SERVICE
    assert rust_wire["request_ready_suffix"] == _wire.REQUEST_READY_SUFFIX
    assert rust_wire["response_ready_suffix"] == _wire.RESPONSE_READY_SUFFIX
    settings = rust_wire["settings"]
    assert settings["enable_fire_and_forget_requests"] is _wire.ENABLE_FIRE_AND_FORGET_REQUESTS
    assert settings["enable_safe_overflow_for_requests"] is _wire.ENABLE_SAFE_OVERFLOW_FOR_REQUESTS
    assert settings["enable_safe_overflow_for_responses"] is _wire.ENABLE_SAFE_OVERFLOW_FOR_RESPONSES
    assert settings["max_active_requests_per_client"] == _wire.MAX_IN_FLIGHT
    assert rust_wire["flags"]["SKIP_LAMBDA"] == _wire.FLAG_SKIP_LAMBDA
    assert {s["code"]: s["name"] for s in rust_wire["statuses"]} == _wire.STATUS_NAMES
    ctypes_of = {"u32": ctypes.c_uint32, "u64": ctypes.c_uint64, "f64": ctypes.c_double}
    by_name = {cls.__name__: cls for cls in STRUCTS}
    assert sorted(by_name) == sorted(s["name"] for s in rust_wire["structs"])
    for s in rust_wire["structs"]:
        cls = by_name[s["name"]]
        assert cls.type_name() == s["type_name"]
        assert ctypes.sizeof(cls) == s["size"]
        assert ctypes.alignment(cls) == s["align"]
        assert len(cls._fields_) == len(s["fields"])
        for (name, ctype), f in zip(cls._fields_, s["fields"]):
            assert name == f["name"]
            assert getattr(cls, name).offset == f["offset"], name
            base = getattr(ctype, "_type_", ctype) if f["count"] > 1 else ctype
            assert base is ctypes_of[f["type"]], name
            assert getattr(ctype, "_length_", 1) == f["count"], name


def test_status_enum_is_the_status_table() -> None:
    assert {s.value: s.label for s in Status} == _wire.STATUS_NAMES
    assert [s.value for s in Status] == list(range(len(Status)))
    assert Status.OK.label == "ok" and Status(8).label == "bad_request"


def test_statuses_print_as_their_names_and_compare_as_their_codes() -> None:
    for s in Status:
        assert str(s) == f"{s}" == s.label == _wire.STATUS_NAMES[s.value]
        assert s == s.value and int(s) == s.value and Status(s.value) is s
    assert f"{Status.OUT_OF_STROKE:>15}|" == "  out_of_stroke|"
    assert f"{Status.OUT_OF_STROKE:d}" == "3" and f"{Status.BAD_REQUEST:02x}" == "08"
    assert repr(Status.OK) == "<Status.OK: 0>"
    assert {Status.OK: 1}[0] == 1  # hashes as its code


def test_open_errors_are_named() -> None:
    e = _open_error("svc", Exception("IncompatibleRequestOrResponseType"))
    assert isinstance(e, IncompatibleDaemon) and not isinstance(e, VersionMismatch)
    assert "IncompatibleRequestOrResponseType" in str(e) and "sgp.Request.v1" in str(e)
    for reason in ("VersionMismatch", "ServiceInCorruptedState"):
        e = _open_error("svc", Exception(reason))
        assert isinstance(e, VersionMismatch), reason
        assert "another iceoryx2 version" in str(e)
    assert isinstance(_open_error("svc", Exception("IncompatibleOverflowBehaviorForRequests")), IncompatibleDaemon)
    assert isinstance(_open_error("svc", Exception("ExceedsMaxNumberOfNodes")), TooManyClients)


def test_another_installed_iceoryx2_is_refused(monkeypatch: pytest.MonkeyPatch) -> None:
    check_iceoryx2_version()  # the pinned one passes
    import importlib.metadata

    monkeypatch.setattr(importlib.metadata, "version", lambda name: "0.9.1")
    with pytest.raises(VersionMismatch, match=r"iceoryx2 0\.9\.1.*pip install iceoryx2==0\.10\.0"):
        check_iceoryx2_version()


def test_unknown_status_codes_are_refused() -> None:
    from sgp.client import _raw, _solution

    fmt = struct.Struct(Response.FORMAT)
    values: list[float | int] = [7, 9, 99, 0, 0.5] + [0.0] * 36 + [1.0, float("nan"), 1234, 0]
    u = fmt.unpack(fmt.pack(*values))
    raw = _raw(u)
    assert (raw.seq, raw.tag, raw.status_code, raw.t, raw.service_ns) == (7, 9, 99, 0.5, 1234)
    with pytest.raises(sgp_errors.UnknownStatus, match="unknown status code 99"):
        _solution(u)
