"""The Python wire structs against their own layout tables and against the
Rust definitions (``sgp wire --format json`` of the real binary)."""

from __future__ import annotations

import ctypes
import json
import struct

import pytest

from sgp import _wire
from sgp._wire import Kind, RequestHeader, ResponseHeader, SampleIn, SampleOut, Status
from sgp.client import _open_error, check_iceoryx2_version
from sgp import errors as sgp_errors
from sgp.errors import IncompatibleDaemon, TooManyClients, VersionMismatch

from .conftest import run_sgp

STRUCTS = [SampleIn, RequestHeader, SampleOut, ResponseHeader]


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
    assert rust_wire["flags"]["FK_GUESS"] == _wire.FLAG_FK_GUESS
    assert rust_wire["flags"]["FK_COLD"] == _wire.FLAG_FK_COLD
    assert rust_wire["window"] == _wire.WINDOW
    assert {k["code"]: k["name"] for k in rust_wire["kinds"]} == {k.value: k.name.lower() for k in Kind}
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
    assert "IncompatibleRequestOrResponseType" in str(e) and "sgp.SampleIn.v2" in str(e)
    assert "sgp.ResponseHeader.v2" in str(e)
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
    from sgp.client import _fk_solution, _forward_solution, _raw, _solution

    fmt = struct.Struct(SampleOut.FORMAT)
    values: list[float | int] = [99, 0, 0.5] + [0.0] * 36 + [1.0, float("nan"), 2.0, 3, 0]
    u = fmt.unpack(fmt.pack(*values))
    hdr = struct.Struct(ResponseHeader.FORMAT)
    h = hdr.unpack(hdr.pack(7, 9, 1, 0, 0, 1, 1234, 0))
    raw = _raw(u, h)
    assert (raw.seq, raw.tag, raw.status_code, raw.t, raw.service_ns) == (7, 9, 99, 0.5, 1234)
    assert (raw.extra, raw.iterations, raw.kind) == (2.0, 3, 1)
    for make in (_solution, _forward_solution, _fk_solution):
        with pytest.raises(sgp_errors.UnknownStatus, match="unknown status code 99"):
            make(u)


def test_answers_map_to_their_kind() -> None:
    from sgp.client import _fk_solution, _forward_solution, _solution

    fmt = struct.Struct(SampleOut.FORMAT)
    a, b, c, lam = [1.0 + i for i in range(6)], [10.0 + i for i in range(6)], [20.0 + i for i in range(6)], \
        [100.0 + i for i in range(18)]
    u = fmt.unpack(fmt.pack(0, 0, 0.25, *a, *b, *c, *lam, 5.0, float("nan"), 6.0, 7, 0))
    s = _solution(u, 11, 3)
    assert (s.tau, s.d, s.d_dot, s.lambda_) == (tuple(a), tuple(b), tuple(c), tuple(lam))
    assert (s.t, s.condition, s.service_ns, s.seq, s.ok) == (0.25, 5.0, 11, 3, True)
    f = _forward_solution(u, 11, 3)
    assert (f.xdd, f.lambda_, f.condition, f.mass_condition) == (tuple(a), tuple(lam), 5.0, 6.0)
    k = _fk_solution(u, 11, 3)
    assert (k.x, k.xd, k.xdd, k.condition, k.residual, k.iterations) == (tuple(a), tuple(b), tuple(c), 5.0, 6.0, 7)
