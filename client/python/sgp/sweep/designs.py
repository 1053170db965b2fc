"""The designs of a sweep: the grid of parameter values, the symmetric joint
layout, and each design as a platform model (TOML text parsed and validated
by the native module).

The layout (``docs/sweep.md``, "Geometry") is that of ``tsai2000``: three
pairs of base joints at radius ``base_radius`` around the base centre, the
pairs centred at 120, 240 and 360 degrees, the two joints of a pair
``base_spacing_deg`` apart, at height ``base_height`` (world z, m); three
pairs of platform joints at radius ``platform_radius`` around the platform's
centre of mass, pairs centred at 60, 180 and 300 degrees, ``platform_spacing_deg``
apart, at ``platform_height`` (platform frame z, m). Limb i joins base joint
i and platform joint i:

    base i:      angle 120 (i // 2 + 1) - (-1)^i s_b / 2   (degrees)
    platform i:  angle 60 + 120 ((i + 1) // 2) + (-1)^i s_p / 2

When no geometry parameter is swept, the base platform's joints are used as
they are (a design then differs from the base only in what is swept). When
one is, the others come from ``[geometry]`` or, failing that, from the
layout fitted to the base platform's joints (which must then be this layout
to within 1e-3 of its radius: ``tsai2000`` is, to 2.3e-4 m, its file's
rounding to 1 mm).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Iterator, Sequence

from .._sgp import Platform
from ..csvio import format_f64
from ..errors import PlatformError
from .config import GEOMETRY, PARAMETERS, SweepConfig

#: How far (relative to the larger radius) the base's joints may lie from the
#: fitted layout for its values to stand in for parameters not given.
FIT_TOLERANCE = 1e-3


class LayoutError(ValueError):
    """The layout cannot be derived: a geometry parameter is swept, another
    is neither swept nor given, and the base is not the symmetric layout."""


def base_angles(s_deg: float) -> list[float]:
    """The six base joints' angles (rad) for a pair spacing of ``s_deg``."""
    return [math.radians(120.0 * (i // 2 + 1) - (-1) ** i * s_deg / 2.0) for i in range(6)]


def platform_angles(s_deg: float) -> list[float]:
    """The six platform joints' angles (rad) for a pair spacing of ``s_deg``."""
    return [math.radians(60.0 + 120.0 * ((i + 1) // 2) + (-1) ** i * s_deg / 2.0) for i in range(6)]


def joints(g: dict[str, float], centre: Sequence[float]) -> tuple[list[list[float]], list[list[float]]]:
    """The base joints (world frame) and platform joints (platform frame), m."""
    cx, cy = centre
    base = [[cx + g["base_radius"] * math.cos(a), cy + g["base_radius"] * math.sin(a), g["base_height"]]
            for a in base_angles(g["base_spacing_deg"])]
    plat = [[g["platform_radius"] * math.cos(a), g["platform_radius"] * math.sin(a), g["platform_height"]]
            for a in platform_angles(g["platform_spacing_deg"])]
    return base, plat


def _wrap_deg(a: float) -> float:
    return (a + 180.0) % 360.0 - 180.0


def fit(base: Sequence[Sequence[float]], plat: Sequence[Sequence[float]]) -> tuple[dict[str, float], tuple[float, float], float]:
    """The layout closest to the given joints: its six parameters, the base
    centre (m) and the largest distance of a joint from the layout's (m)."""
    cx = sum(a[0] for a in base) / 6.0
    cy = sum(a[1] for a in base) / 6.0
    rb = sum(math.hypot(a[0] - cx, a[1] - cy) for a in base) / 6.0
    rp = sum(math.hypot(b[0], b[1]) for b in plat) / 6.0
    tb = [math.degrees(math.atan2(a[1] - cy, a[0] - cx)) for a in base]
    tp = [math.degrees(math.atan2(b[1], b[0])) for b in plat]
    sb = sum(_wrap_deg(tb[2 * j + 1] - tb[2 * j]) for j in range(3)) / 3.0
    # Platform pairs: (5, 0), (1, 2), (3, 4).
    sp = sum(_wrap_deg(tp[k] - tp[k - 1]) for k in (0, 2, 4)) / 3.0
    g = {
        "base_radius": rb,
        "platform_radius": rp,
        "base_spacing_deg": sb,
        "platform_spacing_deg": sp,
        "base_height": sum(a[2] for a in base) / 6.0,
        "platform_height": sum(b[2] for b in plat) / 6.0,
    }
    gb, gp = joints(g, (cx, cy))
    residual = max(math.dist(u, v) for u, v in zip([*gb, *gp], [*base, *plat]))
    return g, (cx, cy), residual


@dataclass(frozen=True)
class Layout:
    """How a sweep's designs get their joints: None (the base's own) or the
    fixed geometry values and the base centre of the generated layout."""

    fixed: dict[str, float] | None
    centre: tuple[float, float]
    residual: float

    @staticmethod
    def of(cfg: SweepConfig) -> Layout:
        swept = {k for k, _ in cfg.axes}
        joints_spec = cfg.base_spec["joints"]
        fitted, centre, residual = fit(joints_spec["base"], joints_spec["platform"])
        if not swept & set(GEOMETRY):
            return Layout(None, centre, residual)
        centre = tuple(cfg.geometry.get("centre", centre))  # type: ignore[assignment]
        missing = [k for k in GEOMETRY if k not in swept and k not in cfg.geometry]
        scale = max(fitted["base_radius"], fitted["platform_radius"])
        if missing and residual > FIT_TOLERANCE * scale:
            raise LayoutError(
                f"the base platform's joints are not the symmetric layout (a joint {residual:.3g} m from it), so "
                f"{', '.join(missing)} cannot be taken from it: give them in [geometry] (docs/sweep.md)"
            )
        fixed = {k: cfg.geometry.get(k, fitted[k]) for k in GEOMETRY if k not in swept}
        return Layout(fixed, centre, residual)  # type: ignore[arg-type]


def design_values(cfg: SweepConfig, index: int) -> dict[str, float]:
    """The swept parameters' values of design ``index`` (0-based): the grid
    in C order, the first key of ``[design]`` outermost."""
    values: dict[str, float] = {}
    for name, axis in reversed(cfg.axes):
        index, k = divmod(index, len(axis))
        values[name] = axis[k]
    return {name: values[name] for name, _ in cfg.axes}


def design_spec(cfg: SweepConfig, layout: Layout, values: dict[str, float]) -> dict[str, Any]:
    """The platform spec (the TOML tables) of a design, or raises
    ``ValueError`` for values no platform can have (a radius <= 0)."""
    base = cfg.base_spec
    spec: dict[str, Any] = {
        "name": f"{base['name']} sweep",
        "gravity": base["gravity"],
        "platform": dict(base["platform"]),
        "limb": dict(base["limb"]),
        "joints": dict(base["joints"]),
    }
    geometric = any(k in values for k in (*GEOMETRY, "stroke_min", "stroke_max"))
    if "home" in base and not geometric:
        spec["home"] = base["home"]
    if cfg.limits:
        spec["limits"] = cfg.limits
    if layout.fixed is not None:
        g = {**layout.fixed, **{k: values[k] for k in GEOMETRY if k in values}}
        for k in ("base_radius", "platform_radius"):
            if not g[k] > 0.0:
                raise ValueError(f"{k} = {format_f64(g[k])} m: must be > 0")
        for k in ("base_spacing_deg", "platform_spacing_deg"):
            if not 0.0 <= g[k] < 120.0:
                raise ValueError(f"{k} = {format_f64(g[k])} deg: must be in [0, 120)")
        b, p = joints(g, layout.centre)
        spec["joints"] = {"base": b, "platform": p}
    if "stroke_min" in values or "stroke_max" in values:
        old = base["limb"].get("stroke")
        lo = values.get("stroke_min", old[0] if old else None)
        hi = values.get("stroke_max", old[1] if old else None)
        if lo is None or hi is None:
            which = "stroke_max" if hi is None else "stroke_min"
            raise ValueError(f"{which} is not swept and the base platform has no stroke")
        spec["limb"]["stroke"] = [lo, hi]
    for link in ("cylinder", "piston"):
        key = f"{link}_mass"
        if key in values:
            m0 = base["limb"][key]
            m = values[key]
            spec["limb"][key] = m
            # The same link, denser or lighter: its inertia scales with its mass.
            spec["limb"][f"{link}_inertia"] = [i * (m / m0) for i in base["limb"][f"{link}_inertia"]]
    if "payload" in values:
        # A point mass at the centre of mass: the mass grows, the inertia
        # about the centre of mass does not (sgp_core's Platform::with_payload).
        if not values["payload"] >= 0.0:
            raise ValueError(f"payload = {format_f64(values['payload'])} kg: must be >= 0")
        spec["platform"]["mass"] = base["platform"]["mass"] + values["payload"]
    return spec


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        f = float(v)
        if f != f:
            return "nan"
        if f in (math.inf, -math.inf):
            return "inf" if f > 0 else "-inf"
        return repr(f)  # the shortest text that reads back to the same bits
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    raise TypeError(f"no TOML for {type(v).__name__}")


def toml_text(spec: dict[str, Any]) -> str:
    """A platform file (format 1) for ``spec`` (the tables of ``Platform.spec``)."""
    out = [f"name = {_toml_value(spec['name'])}", f"gravity = {_toml_value(spec['gravity'])}"]
    for table in ("platform", "limb", "joints", "home", "payload", "limits"):
        if table in spec and spec[table]:
            out.append(f"\n[{table}]")
            out.extend(f"{k} = {_toml_value(v)}" for k, v in spec[table].items())
    return "\n".join(out) + "\n"


def build(cfg: SweepConfig, layout: Layout, index: int) -> tuple[dict[str, float], Platform | None, str]:
    """Design ``index``: its values, its model (None when it is not a valid
    platform) and the reason it is not (empty when it is)."""
    values = design_values(cfg, index)
    try:
        spec = design_spec(cfg, layout, values)
        return values, Platform.parse(toml_text(spec), f"design {index}"), ""
    except PlatformError as e:
        return values, None, str(e)
    except ValueError as e:
        return values, None, f"design {index}: {e}"


def chunks(n: int, size: int) -> Iterator[tuple[int, int]]:
    """[start, stop) ranges of ``size`` designs covering 0..n."""
    for start in range(0, n, size):
        yield start, min(n, start + size)


__all__ = ["FIT_TOLERANCE", "PARAMETERS", "Layout", "LayoutError", "build", "chunks", "design_spec", "design_values",
           "fit", "joints", "toml_text"]
