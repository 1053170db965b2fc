"""The platform's identity: the content hash of a platform TOML file, the
same as ``sgp platform`` prints and ``sgpd`` serves (``sgp_core::identity``,
``docs/wire.md``, "Platform identity"), from the standard library only.

>>> platform_hash("tests/data/tsai2000.toml")    # doctest: +SKIP
'2a4bcaca...'

The hash covers every number of the validated model that changes an answer,
in the documented order, as IEEE 754 binary64 little-endian bytes, after the
scheme's name; not the name, the ``format`` key or the ``[payload]``. A TOML
integer counts as the float nearest to it, and the platform inertia as
validated: entry [r][c] is ``0.5 * (m[r][c] + m[c][r])`` in binary64 (which
Python floats are).

This reads the file's numbers; it does not validate the platform (masses,
inertia, reachable home...): a file that ``sgp`` refuses has no hash. It
raises :class:`ValueError` when a number is missing, not a number, not
finite, or when a list has the wrong length.
"""

from __future__ import annotations

import hashlib
import math
import os
import struct
from typing import Any, NamedTuple, Union

#: The name of the scheme, hashed first and shown with every hash.
HASH_SCHEME = "sgp-platform-sha256-v1"

__all__ = ["HASH_SCHEME", "PlatformId", "canonical_bytes", "platform_hash", "platform_id"]

#: Hex digits of a hash shown in messages (:attr:`PlatformId.short_hash`).
SHORT_HASH_DIGITS = 12

_LIMBS = 6


def _number(value: Any, key: str) -> float:
    # bool is an int in Python, not a number in TOML.
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ValueError(f"`{key}` must be a number, found {value!r}")
    x = float(value)
    if not math.isfinite(x):
        raise ValueError(f"`{key}` is not a finite number")
    return x


def _numbers(value: Any, n: int, key: str) -> list[float]:
    if not isinstance(value, list) or len(value) != n:
        raise ValueError(f"`{key}` must be a list of {n} numbers, found {value!r}")
    return [_number(v, f"{key}[{k}]") for k, v in enumerate(value)]


def _table(doc: dict, key: str) -> dict:
    t = doc.get(key)
    if not isinstance(t, dict):
        raise ValueError(f"missing table `[{key}]`")
    return t


def _get(table: dict, name: str, key: str) -> Any:
    if name not in table:
        raise ValueError(f"missing key `{key}`")
    return table[name]


def canonical_bytes(doc: dict) -> bytes:
    """The byte string hashed, from a parsed platform TOML document."""
    f64 = struct.Struct("<d").pack
    out = bytearray(HASH_SCHEME.encode("ascii") + b"\0")
    out += f64(_number(_get(doc, "gravity", "gravity"), "gravity"))
    plat = _table(doc, "platform")
    out += f64(_number(_get(plat, "mass", "platform.mass"), "platform.mass"))
    rows = _get(plat, "inertia", "platform.inertia")
    if not isinstance(rows, list) or len(rows) != 3:
        raise ValueError(f"`platform.inertia` must be 3 rows of 3 numbers, found {rows!r}")
    m = [_numbers(row, 3, f"platform.inertia[{r}]") for r, row in enumerate(rows)]
    for r in range(3):
        for c in range(3):
            out += f64(0.5 * (m[r][c] + m[c][r]))
    limb = _table(doc, "limb")
    for link in ("cylinder", "piston"):
        for name in (f"{link}_mass", f"{link}_com"):
            out += f64(_number(_get(limb, name, f"limb.{name}"), f"limb.{name}"))
        name = f"{link}_inertia"
        out += b"".join(f64(v) for v in _numbers(_get(limb, name, f"limb.{name}"), 3, f"limb.{name}"))
    if "stroke" in limb:
        out += b"\x01" + b"".join(f64(v) for v in _numbers(limb["stroke"], 2, "limb.stroke"))
    else:
        out += b"\x00"
    joints = _table(doc, "joints")
    for name in ("base", "platform"):
        key = f"joints.{name}"
        js = _get(joints, name, key)
        if not isinstance(js, list) or len(js) != _LIMBS:
            raise ValueError(f"`{key}` must list exactly {_LIMBS} joints, found {js!r}")
        for i, j in enumerate(js):
            out += b"".join(f64(v) for v in _numbers(j, 3, f"{key}[{i}]"))
    if "home" in doc:
        home = _table(doc, "home")
        out += b"\x01" + b"".join(f64(v) for v in _numbers(_get(home, "pose", "home.pose"), 6, "home.pose"))
    else:
        out += b"\x00"
    if "limits" in doc:
        out += _limits_bytes(_table(doc, "limits"))
    if "cueing" in doc:
        home = _table(doc, "home").get("pose") if "home" in doc else None
        out += _cueing_bytes(_table(doc, "cueing"), home)
    return bytes(out)


#: The ``[cueing]`` keys of row 11 after the head, in order, with their
#: defaults (``sgp_core::cueing``'s ``DEFAULT_*``; docs/cueing.md).
CUEING_DEFAULTS: tuple[tuple[str, float], ...] = (
    ("gain", 1.0), ("translation_omega", 2.5), ("translation_zeta", 1.0), ("translation_break", 0.25),
    ("tilt_omega", 2.5), ("tilt_zeta", 1.0), ("tilt_rate_max", 3.0 * math.pi / 180.0),
    ("tilt_max", 20.0 * math.pi / 180.0), ("rotation_omega", 1.0), ("rotation_zeta", 1.0),
    ("horizon", 4.0), ("horizon_points", 6.0), ("margin", 0.05),
    ("reach", 2.0), ("slow_time", 8.0), ("reference_time", 1.0),
    ("washout_position", 0.5), ("washout_velocity", 0.5), ("accel_weight", 1e-3), ("tilt_accel_weight", 1e-2),
    ("preview", 4.0), ("slope_time", 0.5), ("slope_filter", 0.05),
)


def _cueing_bytes(cue: dict, home: Any) -> bytes:
    """Row 11, present only with a ``[cueing]`` table (docs/wire.md)."""
    f64 = struct.Struct("<d").pack
    algorithm = cue.get("algorithm", "sgp")
    if algorithm not in ("sgp", "classical"):
        raise ValueError(f"`cueing.algorithm` must be `sgp` or `classical`, found {algorithm!r}")
    out = bytearray(b"\x01" + (b"\x01" if algorithm == "classical" else b"\x00"))
    if "neutral" in cue:
        neutral = _numbers(cue["neutral"], 6, "cueing.neutral")
    elif home is not None:
        neutral = _numbers(home, 6, "home.pose")
    else:
        neutral = None
    out += b"\x01" + b"".join(f64(v) for v in neutral) if neutral is not None else b"\x00"
    out += b"".join(f64(v) for v in (_numbers(cue["head"], 3, "cueing.head") if "head" in cue else [0.0] * 3))
    for name, default in CUEING_DEFAULTS:
        out += f64(_number(cue[name], f"cueing.{name}") if name in cue else default)
    return bytes(out)


def _limits_bytes(lim: dict) -> bytes:
    """Row 10, present only with a ``[limits]`` table (docs/wire.md)."""
    f64 = struct.Struct("<d").pack
    out = bytearray(b"\x01")
    if "force_max" in lim:
        f = _number(lim["force_max"], "limits.force_max")
        out += b"\x01" + f64(-f) + f64(f)
    elif "force" in lim:
        out += b"\x01" + b"".join(f64(v) for v in _numbers(lim["force"], 2, "limits.force"))
    else:
        out += b"\x00"
    for name in ("speed_max", "universal_joint_max", "spherical_joint_max"):
        out += b"\x01" + f64(_number(lim[name], f"limits.{name}")) if name in lim else b"\x00"
    for name in ("universal_axis", "spherical_axis"):
        v = _numbers(lim[name], 3, f"limits.{name}") if name in lim else [0.0, 0.0, 1.0]
        n = math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
        out += b"".join(f64(x / n) for x in v)
    name = "limb_distance_min"
    out += b"\x01" + f64(_number(lim[name], f"limits.{name}")) if name in lim else b"\x00"
    return bytes(out)


def _load(path: Union[str, os.PathLike]) -> dict:
    try:
        import tomllib  # Python 3.11+
    except ModuleNotFoundError:  # pragma: no cover - Python 3.10
        try:
            import tomli as tomllib  # type: ignore[no-redef]
        except ModuleNotFoundError:
            raise RuntimeError("sgp.identity needs Python 3.11+ (tomllib) or the tomli package") from None
    with open(path, "rb") as f:
        return tomllib.load(f)


def platform_hash(path: Union[str, os.PathLike]) -> str:
    """The content hash (64 lowercase hex digits, scheme :data:`HASH_SCHEME`)
    of the platform TOML file at ``path``."""
    return hashlib.sha256(canonical_bytes(_load(path))).hexdigest()


class PlatformId(NamedTuple):
    """A platform as the client names it: its content hash (what is
    compared) and its name (for messages only; empty when unknown).
    Prints as ``desk6 (fd5b9b67bd4c)``, or ``platform fd5b9b67bd4c``
    without a name, as the Rust client does."""

    #: The platform's name (not hashed).
    name: str
    #: Its content hash, 64 lowercase hex digits (scheme :data:`HASH_SCHEME`).
    hash: str

    @property
    def short_hash(self) -> str:
        """The first 12 hex digits of the hash."""
        return self.hash[:SHORT_HASH_DIGITS]

    def __str__(self) -> str:
        return f"{self.name} ({self.short_hash})" if self.name else f"platform {self.short_hash}"

    @classmethod
    def of(cls, platform: "PlatformId | str") -> "PlatformId":
        """``platform`` as a :class:`PlatformId`: one already, or a hash
        (64 hex digits, either case; no name)."""
        if isinstance(platform, PlatformId):
            return platform
        if isinstance(platform, str):
            h = platform.strip().lower()
            if len(h) == 64 and all(c in "0123456789abcdef" for c in h):
                return cls("", h)
            raise ValueError(
                f"{platform!r} is not a platform hash (64 hex digits); "
                "for a TOML file use sgp.platform_id(path)"
            )
        raise TypeError(f"a platform is a hash (str) or a PlatformId, not {type(platform).__name__}")


def platform_id(path: Union[str, os.PathLike]) -> PlatformId:
    """The :class:`PlatformId` (its ``name`` key and its content hash) of the
    platform TOML file at ``path``."""
    doc = _load(path)
    name = doc.get("name", "")
    return PlatformId(name if isinstance(name, str) else "", hashlib.sha256(canonical_bytes(doc)).hexdigest())
