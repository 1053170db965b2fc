"""What a sweep asks of each design, on the native module: the motions'
inverse dynamics in one batch (``sgp.inverse`` with ``warnings=`` and
``limbs=``: forces, limb lengths and rates, condition numbers, broken
limits) and the workspace grid's classification at rest
(``sgp.workspace.classify``). :func:`evaluate_chunk` is the task a Dask
worker runs: many designs, one result of plain columns.

Every figure is a maximum, a minimum or a count over the samples, so a
design's row is the same bit for bit wherever and however it is computed
(the window solver's answers do not depend on the batch or the thread).
"""

from __future__ import annotations

import math
import os
import socket
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from .._sgp import LIMIT_BITS, REACH_NAMES, STATUS_NAMES, VERSION, Platform, classify, inverse
from .config import SweepConfig
from .designs import Layout, build

_SINGULAR = STATUS_NAMES.index("singular_pose")
_REACHABLE = REACH_NAMES.index("reachable")

#: The columns of a design's result (after its parameters), in table order,
#: with their types and units (docs/sweep.md, "Outputs").
COLUMNS: dict[str, tuple[str, str]] = {
    "valid": ("bool", "the design is a valid platform"),
    "reason": ("str", "why it is not (empty when valid)"),
    "hash": ("str", "the platform's content hash (64 hex digits; empty when invalid)"),
    "samples": ("int", "motion samples solved for (all motions)"),
    "failed": ("int", "samples without an answer (out of stroke, singular...)"),
    "first_failure": ("str", "the first failed sample's motion, index and status"),
    "peak_tau": ("float", "peak |tau_i| over the solved samples (N)"),
    "peak_tau_limb": ("int", "its limb (1..6; 0 when nothing was solved)"),
    "peak_speed": ("float", "peak |d_i'| (m/s)"),
    "d_min": ("float", "shortest limb length reached (m)"),
    "d_max": ("float", "longest limb length reached (m)"),
    "stroke_used": ("float", "(d_max - d_min) / (stroke max - stroke min); NaN without a stroke"),
    "worst_condition": ("float", "largest condition number of the solved systems; inf when a sample was singular"),
    "workspace_share": ("float", "share of the workspace grid reachable at rest (0..1)"),
    "limits_ok": ("bool", "every sample solved and no design limit broken"),
    "limits_broken": ("str", "the limits some sample breaks, joined by +"),
}


@dataclass
class _Prepared:
    """A job's arrays, made once per worker process."""

    t: np.ndarray
    x: np.ndarray
    xd: np.ndarray
    xdd: np.ndarray
    motion_of: list[tuple[str, int]]
    poses: np.ndarray
    layout: Layout
    bits: list[tuple[str, int]]
    #: The outputs of every design's batches, allocated once per process
    #: and filled in place (``out=``): large arrays made per design would
    #: each be an mmap and its page faults under a Dask worker, whose
    #: ``MALLOC_TRIM_THRESHOLD_`` turns glibc's adaptive threshold off.
    tau: np.ndarray
    lam: np.ndarray
    status: np.ndarray
    warnings: np.ndarray
    d: np.ndarray
    d_dot: np.ndarray
    cond: np.ndarray
    reach: np.ndarray
    reach_cond: np.ndarray
    #: |tau| and |d'| of a design's samples (the same reason: at 6 x 8
    #: bytes a sample, a motion set of 1,407 samples is 67.5 KB, above that
    #: threshold's 64 KB, so a temporary each would be a trim and a regrow
    #: of the heap: 13 % of a design's time in one process with it set).
    scratch: np.ndarray


_CACHE: dict[str, _Prepared] = {}


def _prepare(cfg: SweepConfig) -> _Prepared:
    key = cfg.token
    p = _CACHE.get(key)
    if p is not None:
        return p
    t = np.concatenate([np.asarray(m.t, dtype=np.float64) for m in cfg.motions])
    x, xd, xdd = (np.ascontiguousarray(np.concatenate([np.asarray(getattr(m, a), dtype=np.float64).reshape(-1, 6)
                                                         for m in cfg.motions])) for a in ("x", "xd", "xdd"))
    motion_of = [(m.name, k) for m in cfg.motions for k in range(len(m.t))]
    g = cfg.workspace
    xs, ys = np.asarray(g.x), np.asarray(g.y)
    poses = np.empty((len(g.z), len(ys), len(xs), 6))
    poses[..., 0] = xs[np.newaxis, np.newaxis, :]
    poses[..., 1] = ys[np.newaxis, :, np.newaxis]
    poses[..., 2] = np.asarray(g.z)[:, np.newaxis, np.newaxis]
    poses[..., 3:] = np.asarray(g.orientation)
    n, m = len(t), poses.size // 6
    p = _Prepared(t, x, xd, xdd, motion_of, poses.reshape(-1, 6), Layout.of(cfg), list(LIMIT_BITS),
                  tau=np.empty((n, 6)), lam=np.empty((n, 18)), status=np.empty(n, np.uint32),
                  warnings=np.empty(n, np.uint32), d=np.empty((n, 6)), d_dot=np.empty((n, 6)), cond=np.empty(n),
                  reach=np.empty(m, np.uint32), reach_cond=np.empty(m), scratch=np.empty((n, 6)))
    _CACHE.clear()  # one job at a time per process
    _CACHE[key] = p
    return p


def evaluate(cfg: SweepConfig, prep: _Prepared, model: Platform) -> dict[str, Any]:
    """The figures of one valid design (the keys of :data:`COLUMNS` from
    ``samples`` on)."""
    n = len(prep.t)
    tau, lam, status, warnings = prep.tau, prep.lam, prep.status, prep.warnings
    d, d_dot, cond = prep.d, prep.d_dot, prep.cond
    inverse(model, prep.x, prep.xd, prep.xdd, t=prep.t, out=(tau, lam, status), warnings=warnings,
            limbs=(d, d_dot, cond))
    ok = status == 0
    failed = int(n - ok.sum())
    row: dict[str, Any] = {"samples": n, "failed": failed, "first_failure": ""}
    if failed:
        k = int(np.flatnonzero(~ok)[0])
        name, i = prep.motion_of[k]
        row["first_failure"] = f"{name}[{i}]: {STATUS_NAMES[status[k]]}"
    if failed == 0:  # the common case: no copies of the solved rows
        tau_ok, d_ok, d_dot_ok, cond_ok, warnings_ok = tau, d, d_dot, cond, warnings
    else:
        tau_ok, d_ok, d_dot_ok, cond_ok, warnings_ok = tau[ok], d[ok], d_dot[ok], cond[ok], warnings[ok]
    if failed < n:
        scratch = prep.scratch[:len(tau_ok)]
        a = np.abs(tau_ok, out=scratch)
        flat = int(np.argmax(a))
        row["peak_tau"] = float(a.flat[flat])
        row["peak_tau_limb"] = flat % 6 + 1
        row["peak_speed"] = float(np.abs(d_dot_ok, out=scratch).max())
        row["d_min"], row["d_max"] = float(d_ok.min()), float(d_ok.max())
        row["worst_condition"] = float(cond_ok.max())
    else:
        row.update(peak_tau=math.nan, peak_tau_limb=0, peak_speed=math.nan, d_min=math.nan, d_max=math.nan,
                   worst_condition=math.nan)
    if (status == _SINGULAR).any():
        row["worst_condition"] = math.inf
    stroke = model.stroke
    row["stroke_used"] = ((row["d_max"] - row["d_min"]) / (stroke[1] - stroke[0])
                          if stroke is not None and failed < n else math.nan)
    reach, _ = classify(model, prep.poses, max_condition=cfg.workspace.max_condition,
                        out=(prep.reach, prep.reach_cond))
    row["workspace_share"] = int((reach == _REACHABLE).sum()) / len(reach)
    broken = int(np.bitwise_or.reduce(warnings_ok)) if failed < n else 0
    row["limits_broken"] = "+".join(name for name, bit in prep.bits if broken & bit)
    row["limits_ok"] = failed == 0 and broken == 0
    return row


def _invalid_row() -> dict[str, Any]:
    return {"samples": 0, "failed": 0, "first_failure": "", "peak_tau": math.nan, "peak_tau_limb": 0,
            "peak_speed": math.nan, "d_min": math.nan, "d_max": math.nan, "stroke_used": math.nan,
            "worst_condition": math.nan, "workspace_share": math.nan, "limits_ok": False, "limits_broken": ""}


@dataclass(frozen=True)
class ChunkResult:
    """The rows of designs ``start`` .. ``stop`` - 1 (a dict of columns, the
    parameters first) and where and how fast they were computed."""

    start: int
    stop: int
    columns: dict[str, list[Any]]
    host: str
    pid: int
    seconds: float
    version: str


def evaluate_chunk(cfg: SweepConfig, start: int, stop: int) -> ChunkResult:
    """Designs ``start`` .. ``stop`` - 1 of ``cfg``: the task of a worker."""
    began = time.perf_counter()
    prep = _prepare(cfg)
    names = [k for k, _ in cfg.axes]
    columns: dict[str, list[Any]] = {"design": [], **{k: [] for k in names}, **{k: [] for k in COLUMNS}}
    for index in range(start, stop):
        values, model, reason = build(cfg, prep.layout, index)
        row: dict[str, Any] = {"design": index, **values, "valid": model is not None, "reason": reason,
                               "hash": model.hash if model is not None else ""}
        row.update(evaluate(cfg, prep, model) if model is not None else _invalid_row())
        for k, col in columns.items():
            col.append(row[k])
    return ChunkResult(start, stop, columns, socket.gethostname(), os.getpid(), time.perf_counter() - began, VERSION)


__all__ = ["COLUMNS", "ChunkResult", "evaluate", "evaluate_chunk"]
