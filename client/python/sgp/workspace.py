"""The reachable workspace on arrays: poses classified at rest (the one
classification of ``sgp workspace``), on a batch or a grid of poses.

>>> poses = sgp.workspace.grid(sgp.workspace.axis(-2.5, -0.5, 101),
...                            sgp.workspace.axis(-1.0, 1.0, 101), z=1.0)  # doctest: +SKIP
>>> reach, condition = sgp.workspace.classify(model, poses, threads=2)    # doctest: +SKIP
>>> reach.reshape(101, 101)    # row: y, column: x                         # doctest: +SKIP
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

from ._sgp import REACH_NAMES as NAMES
from ._sgp import axis, classify

__all__ = ["NAMES", "axis", "classify", "grid"]


def grid(xs: Sequence[float], ys: Sequence[float], z: float,
         orientation: Sequence[float] = (0.0, 0.0, 0.0)) -> np.ndarray:
    """The poses of a position map, shape (len(ys) * len(xs), 6), C order: y
    outer, x inner (as ``sgp workspace``'s ``position.csv``), at height ``z``
    (m) and orientation (phi_x, phi_y, phi_z) (rad)."""
    xs, ys = np.asarray(xs, dtype=np.float64), np.asarray(ys, dtype=np.float64)
    if xs.ndim != 1 or ys.ndim != 1:
        raise ValueError("`xs` and `ys` must be 1-D sequences of numbers")
    if len(orientation) != 3:
        raise ValueError("`orientation` must be (phi_x, phi_y, phi_z)")
    poses = np.empty((len(ys), len(xs), 6), dtype=np.float64)
    poses[:, :, 0] = xs[np.newaxis, :]
    poses[:, :, 1] = ys[:, np.newaxis]
    poses[:, :, 2] = z
    poses[:, :, 3:] = np.asarray(orientation, dtype=np.float64)
    return poses.reshape(-1, 6)
