"""SWEEP.toml: the sweep's configuration, read and validated.

Every error is a :class:`SweepConfigError` whose message names the file, the
1-based line and the dotted key (``sweep.toml:7: `design.base_radius`: ...``);
``docs/sweep.md`` lists every key with its default and unit. Reading a
configuration also reads its trajectory files and checks its base platform
and ``[limits]`` with the native module (a platform that is not valid is an
error of the configuration, naming its line); the designs themselves are
validated one by one when they are built (``sgp.sweep.designs``), and an
invalid design is a row of the table with its reason, not an error.
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
import os
import re
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .._sgp import Platform
from ..csvio import read_trajectory
from ..errors import PlatformError, SgpError, TrajectoryError

#: The design parameters, in the order of the table's columns, with their
#: units. Geometry (the six first) is that of the symmetric layout of
#: ``sgp.sweep.designs``; ``stroke_min`` / ``stroke_max`` the limbs' stroke;
#: the masses replace the limb links' (their inertias scaled alike); the
#: payload is added to the platform's mass (a point mass at its centre of
#: mass, as ``sgp simulate`` carries it).
PARAMETERS: dict[str, str] = {
    "base_radius": "m",
    "platform_radius": "m",
    "base_spacing_deg": "deg",
    "platform_spacing_deg": "deg",
    "base_height": "m",
    "platform_height": "m",
    "stroke_min": "m",
    "stroke_max": "m",
    "cylinder_mass": "kg",
    "piston_mass": "kg",
    "payload": "kg",
}

#: The geometry parameters (the joints are generated when one of them is swept).
GEOMETRY = ("base_radius", "platform_radius", "base_spacing_deg", "platform_spacing_deg", "base_height",
            "platform_height")

#: The keys of ``[limits]`` (those of a platform file's ``[limits]``) and
#: whether each takes a list of numbers (and how many).
LIMIT_KEYS: dict[str, int] = {
    "force_max": 0,
    "force": 2,
    "speed_max": 0,
    "universal_joint_max": 0,
    "spherical_joint_max": 0,
    "universal_axis": 3,
    "spherical_axis": 3,
    "limb_distance_min": 0,
}

#: Samples per case when ``motions.samples`` is not given (that of the reference data).
DEFAULT_SAMPLES = 201
#: Designs per task when ``run.chunk`` is not given.
DEFAULT_CHUNK = 25
#: Workers of the local cluster when ``run.workers`` is not given.
DEFAULT_WORKERS = 2
#: The workspace classification's condition threshold (``sgp workspace``'s).
DEFAULT_MAX_CONDITION = 1000.0
#: The largest design space accepted (a grid past it is a mistake, not a sweep).
MAX_DESIGNS = 10_000_000

_TABLES = {"base", "design", "geometry", "motions", "limits", "workspace", "run"}


class SweepConfigError(SgpError, ValueError):
    """A SWEEP.toml that cannot be used: ``origin`` the file, ``line`` the
    1-based line (None when the file as a whole is at fault), ``key`` the
    dotted key."""

    def __init__(self, message: str, origin: str, line: int | None = None, key: str | None = None) -> None:
        where = f"{origin}:{line}" if line else origin
        what = f"`{key}`: " if key else ""
        super().__init__(f"{where}: {what}{message}")
        self.origin = origin
        self.line = line
        self.key = key


@dataclass(frozen=True)
class Motion:
    """One motion every design performs: its name (``case1``, the file's
    stem) and its samples (t (N,), x, xd, xdd (N, 6) as nested tuples, so
    that the job pickles small and the same on every host)."""

    name: str
    t: tuple[float, ...]
    x: tuple[tuple[float, ...], ...]
    xd: tuple[tuple[float, ...], ...]
    xdd: tuple[tuple[float, ...], ...]


@dataclass(frozen=True)
class WorkspaceGrid:
    """The poses at rest whose reachable share each design reports: x, y,
    z axes (m) crossed, at one orientation (rad)."""

    x: tuple[float, ...]
    y: tuple[float, ...]
    z: tuple[float, ...]
    orientation: tuple[float, float, float]
    max_condition: float

    @property
    def points(self) -> int:
        return len(self.x) * len(self.y) * len(self.z)


@dataclass(frozen=True)
class SweepConfig:
    """A validated SWEEP.toml."""

    origin: str
    #: The base platform as given (preset name or path) and its model's spec.
    base: str
    base_spec: dict[str, Any]
    #: The swept parameters in file order, each with its values.
    axes: tuple[tuple[str, tuple[float, ...]], ...]
    #: Fixed geometry values given in ``[geometry]`` (and ``centre``).
    geometry: dict[str, Any]
    motions: tuple[Motion, ...]
    #: ``[limits]`` of every design, merged over the base's.
    limits: dict[str, Any]
    workspace: WorkspaceGrid
    chunk: int
    workers: int
    #: A digest of everything above: workers cache a job's arrays under it.
    token: str = ""

    @property
    def designs(self) -> int:
        n = 1
        for _, values in self.axes:
            n *= len(values)
        return n


def _key_lines(text: str) -> dict[str, int]:
    """The 1-based line of every ``key = value`` (dotted under its table)
    and of every ``[table]`` header of a TOML text, for messages."""
    lines: dict[str, int] = {}
    table = ""
    for k, raw in enumerate(text.splitlines(), start=1):
        line = raw.split("#", 1)[0].strip()
        m = re.fullmatch(r"\[\s*([A-Za-z0-9_.\-]+)\s*\]", line)
        if m:
            table = m.group(1)
            lines.setdefault(table, k)
            continue
        m = re.match(r"([A-Za-z0-9_\-]+)\s*=", line)
        if m:
            lines.setdefault(f"{table}.{m.group(1)}" if table else m.group(1), k)
    return lines


class _Reader:
    """Checks values of the parsed file, raising errors that name their line."""

    def __init__(self, origin: str, text: str) -> None:
        self.origin = origin
        self.lines = _key_lines(text)

    def error(self, key: str, message: str) -> SweepConfigError:
        """An error at the line of ``key`` (``design.payload[1]``: the line of
        ``payload`` under ``[design]``), or of the nearest table above it."""
        probe = re.sub(r"\[\d+\]", "", key)
        line = self.lines.get(probe)
        while line is None and "." in probe:
            probe = probe.rsplit(".", 1)[0]
            line = self.lines.get(probe)
        return SweepConfigError(message, self.origin, line, key)

    def table(self, doc: dict[str, Any], name: str, required: bool = False) -> dict[str, Any]:
        v = doc.get(name)
        if v is None:
            if required:
                raise SweepConfigError(f"the table `[{name}]` is missing", self.origin)
            return {}
        if not isinstance(v, dict):
            raise self.error(name, f"must be a table `[{name}]`")
        return v

    def unknown(self, table: str, got: dict[str, Any], known: Any) -> None:
        for k in got:
            if k not in known:
                raise self.error(f"{table}.{k}", f"unknown key (known: {', '.join(known)})")

    def number(self, key: str, v: Any) -> float:
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise self.error(key, f"must be a number, not {_kind(v)}")
        f = float(v)
        if not math.isfinite(f):
            raise self.error(key, f"must be a finite number, not {v}")
        return f

    def integer(self, key: str, v: Any, lo: int, hi: int | None = None) -> int:
        if isinstance(v, bool) or not isinstance(v, int):
            raise self.error(key, f"must be an integer, not {_kind(v)}")
        if v < lo or (hi is not None and v > hi):
            raise self.error(key, f"must be {lo}..{hi}, not {v}" if hi is not None else f"must be >= {lo}, not {v}")
        return v

    def values(self, key: str, v: Any) -> tuple[float, ...]:
        """A list of numbers, or a range ``{ from, to, count }`` (count
        values evenly spaced, both ends included, as ``sgp.workspace.axis``)."""
        if isinstance(v, list):
            if not v:
                raise self.error(key, "an empty list: give at least one value")
            return tuple(self.number(f"{key}[{i}]", x) for i, x in enumerate(v))
        if isinstance(v, dict):
            self.unknown(key, v, ("from", "to", "count"))
            for need in ("from", "to", "count"):
                if need not in v:
                    raise self.error(key, f"a range needs `from`, `to` and `count` (`{need}` is missing)")
            lo, hi = self.number(key, v["from"]), self.number(key, v["to"])
            n = self.integer(key, v["count"], 1)
            if n == 1 and lo != hi:
                raise self.error(key, "`count` = 1 needs `from` = `to` (or give a list of one value)")
            if n > MAX_DESIGNS:
                raise self.error(key, f"`count` = {n} is more than {MAX_DESIGNS}")
            from .._sgp import axis

            return tuple(float(a) for a in axis(lo, hi, n))
        if isinstance(v, (int, float)) and not isinstance(v, bool):
            return (self.number(key, v),)
        raise self.error(key, f"must be a number, a list of numbers or a range {{ from, to, count }}, not {_kind(v)}")


def _kind(v: Any) -> str:
    return {bool: "a boolean", str: "a string", list: "a list", dict: "a table"}.get(type(v), type(v).__name__)


def _resolve(base_dir: Path, name: str) -> str:
    """A file path relative to the configuration's directory."""
    p = Path(os.path.expanduser(name))
    return str(p if p.is_absolute() else base_dir / p)


def load(path: str | os.PathLike[str]) -> SweepConfig:
    """Reads and validates the SWEEP.toml at ``path``."""
    origin = os.fspath(path)
    try:
        text = Path(origin).read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as e:
        raise SweepConfigError(f"cannot read: {e}", origin) from e
    return parse(text, origin, Path(origin).resolve().parent)


def parse(text: str, origin: str = "<string>", base_dir: Path | None = None) -> SweepConfig:
    """Validates SWEEP.toml text; relative paths in it are taken from
    ``base_dir`` (default: the working directory)."""
    base_dir = base_dir or Path.cwd()
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        m = re.search(r"\(at line (\d+), column (\d+)\)", str(e))
        line = int(m.group(1)) if m else None
        raise SweepConfigError(f"not TOML: {str(e).split(' (at line')[0]}", origin, line) from e
    r = _Reader(origin, text)
    for k in doc:
        if k not in _TABLES:
            raise r.error(k, f"unknown table or key (known: {', '.join(sorted(_TABLES))})")

    base_t = r.table(doc, "base", required=True)
    r.unknown("base", base_t, ("platform",))
    base = base_t.get("platform", "tsai2000")
    if not isinstance(base, str):
        raise r.error("base.platform", f"must be a preset name or a platform TOML file, not {_kind(base)}")
    base_arg = _resolve(base_dir, base) if base.endswith(".toml") else base
    try:
        model = Platform.load(base_arg)
    except PlatformError as e:
        raise r.error("base.platform", str(e)) from e
    base_spec = model.spec

    design_t = r.table(doc, "design", required=True)
    r.unknown("design", design_t, PARAMETERS)
    if not design_t:
        raise r.error("design", "no parameter to sweep: give at least one (docs/sweep.md)")
    axes = tuple((k, r.values(f"design.{k}", v)) for k, v in design_t.items())
    n = 1
    for _, values in axes:
        n *= len(values)
    if n > MAX_DESIGNS:
        raise r.error("design", f"{n} designs: more than {MAX_DESIGNS}")

    geometry_t = r.table(doc, "geometry")
    r.unknown("geometry", geometry_t, (*GEOMETRY, "centre"))
    geometry: dict[str, Any] = {}
    for k, v in geometry_t.items():
        if k == "centre":
            if not (isinstance(v, list) and len(v) == 2):
                raise r.error("geometry.centre", "must be [x, y] (m)")
            geometry[k] = tuple(r.number(f"geometry.centre[{i}]", x) for i, x in enumerate(v))
        else:
            if k in design_t:
                raise r.error(f"geometry.{k}", f"is swept in [design] too: give it in one place")
            geometry[k] = r.number(f"geometry.{k}", v)

    motions_t = r.table(doc, "motions", required=True)
    r.unknown("motions", motions_t, ("cases", "trajectories", "samples"))
    samples = r.integer("motions.samples", motions_t.get("samples", DEFAULT_SAMPLES), 2, 1_000_000)
    cases = motions_t.get("cases", [])
    if not isinstance(cases, list):
        raise r.error("motions.cases", "must be a list of case numbers (1..7)")
    motions: list[Motion] = []
    from ..trajectory import Case

    for i, c in enumerate(cases):
        c = r.integer(f"motions.cases[{i}]", c, 1, 7)
        s = Case(c).samples(samples)
        motions.append(Motion(f"case{c}", tuple(x.t for x in s), tuple(tuple(x.x) for x in s),
                              tuple(tuple(x.xd) for x in s), tuple(tuple(x.xdd) for x in s)))
    files = motions_t.get("trajectories", [])
    if not isinstance(files, list) or not all(isinstance(f, str) for f in files):
        raise r.error("motions.trajectories", "must be a list of trajectory CSV files")
    for f in files:
        p = _resolve(base_dir, f)
        try:
            with open(p, encoding="utf-8", newline="") as fh:
                s = list(read_trajectory(fh, p))
        except OSError as e:
            raise r.error("motions.trajectories", f"{p}: cannot read: {e.strerror}") from e
        except TrajectoryError as e:
            raise r.error("motions.trajectories", str(e)) from e
        motions.append(Motion(Path(f).stem, tuple(x.t for x in s), tuple(tuple(x.x) for x in s),
                              tuple(tuple(x.xd) for x in s), tuple(tuple(x.xdd) for x in s)))
    if not motions:
        raise r.error("motions", "no motion: give `cases` or `trajectories`")
    names = [m.name for m in motions]
    if len(set(names)) != len(names):
        raise r.error("motions", f"two motions of one name: {names}")

    limits_t = r.table(doc, "limits")
    r.unknown("limits", limits_t, LIMIT_KEYS)
    limits = dict(base_spec.get("limits", {}))
    for k, v in limits_t.items():
        width = LIMIT_KEYS[k]
        if width:
            if not (isinstance(v, list) and len(v) == width):
                raise r.error(f"limits.{k}", f"must be a list of {width} numbers")
            limits[k] = [r.number(f"limits.{k}[{i}]", x) for i, x in enumerate(v)]
        else:
            limits[k] = r.number(f"limits.{k}", v)
        if k == "force_max":
            limits.pop("force", None)
        if k == "force":
            limits.pop("force_max", None)
    if limits_t:
        # The limits on the base: a bad value is this file's error, at its line.
        from .designs import toml_text

        spec = dict(base_spec, limits=limits)
        try:
            Platform.parse(toml_text(spec), f"{origin} [limits] on {base}")
        except PlatformError as e:
            key = e.key if e.key and e.key.startswith("limits.") else "limits"
            raise r.error(key, str(e).split(": ", 1)[-1]) from e

    ws_t = r.table(doc, "workspace", required=True)
    r.unknown("workspace", ws_t, ("x", "y", "z", "orientation", "max_condition"))
    for need in ("x", "y", "z"):
        if need not in ws_t:
            raise r.error("workspace", f"`{need}` is missing (a list or a range {{ from, to, count }}, m)")
    orientation = ws_t.get("orientation", [0.0, 0.0, 0.0])
    if not (isinstance(orientation, list) and len(orientation) == 3):
        raise r.error("workspace.orientation", "must be [phi_x, phi_y, phi_z] (rad)")
    max_condition = r.number("workspace.max_condition", ws_t.get("max_condition", DEFAULT_MAX_CONDITION))
    if max_condition < 1.0:
        raise r.error("workspace.max_condition", f"must be >= 1, not {max_condition}")
    grid = WorkspaceGrid(
        r.values("workspace.x", ws_t["x"]), r.values("workspace.y", ws_t["y"]), r.values("workspace.z", ws_t["z"]),
        tuple(r.number(f"workspace.orientation[{i}]", v) for i, v in enumerate(orientation)),  # type: ignore[arg-type]
        max_condition,
    )
    if grid.points > 1_000_000:
        raise r.error("workspace", f"{grid.points} poses per design: more than 1000000")

    run_t = r.table(doc, "run")
    r.unknown("run", run_t, ("chunk", "workers"))
    chunk = r.integer("run.chunk", run_t.get("chunk", DEFAULT_CHUNK), 1, 100_000)
    workers = r.integer("run.workers", run_t.get("workers", DEFAULT_WORKERS), 1, 1024)

    cfg = SweepConfig(origin, base, base_spec, axes, geometry, tuple(motions), limits, grid, chunk, workers)
    cfg = dataclasses.replace(cfg, token=hashlib.sha256(repr(cfg).encode()).hexdigest())
    # The geometry must be derivable before any design is built.
    from .designs import Layout, LayoutError

    try:
        Layout.of(cfg)
    except LayoutError as e:
        raise r.error("design" if not geometry_t else "geometry", str(e)) from e
    return cfg


__all__ = ["GEOMETRY", "PARAMETERS", "Motion", "SweepConfig", "SweepConfigError", "WorkspaceGrid", "load", "parse"]
