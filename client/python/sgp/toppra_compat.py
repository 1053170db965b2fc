"""toppra's view of an sgp problem, to compare ``sgp retime`` with toppra
(PyPI ``toppra`` 0.6, the reference implementation of TOPP-RA): a case's
path as a toppra geometric path, and sgp's inverse dynamics with force and
speed limits as one toppra linear constraint, its coefficients from the
daemon (``docs/retime.md``, "How it is checked"). toppra is imported here,
not by ``import sgp``.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import toppra
import toppra.algorithm
import toppra.constraint
from toppra.constants import MAXU, MAXX
from toppra.interpolator import AbstractGeometricPath

from .client import Client
from .trajectory import Case, Sample

#: One period of the paper's cases (s).
CASE_DURATION = 2.0 * math.pi / 3.0


class CasePath(AbstractGeometricPath):
    """Case ``number``'s pose and its derivatives in s = its own time (the
    exact harmonic formulas, as ``sgp retime --case N`` uses them)."""

    def __init__(self, number: int) -> None:
        self.case = Case(number)

    def __call__(self, path_positions: Any, order: int = 0) -> np.ndarray:
        scalar = np.isscalar(path_positions)
        ss = np.atleast_1d(np.asarray(path_positions, dtype=float))
        rows = []
        for s in ss:
            m = self.case.sample(float(s))
            rows.append((m.x, m.xd, m.xdd)[order])
        out = np.array(rows, dtype=float)
        return out[0] if scalar else out

    @property
    def dof(self) -> int:
        return 6

    @property
    def path_interval(self) -> np.ndarray:
        return np.array([0.0, CASE_DURATION])

    @property
    def waypoints(self) -> None:
        return None


class SgpDynamics(toppra.constraint.LinearConstraint):
    """tau = a s'' + b s'^2 + c within [-force, force] and |d_i'| <= speed,
    with a, b, c from the daemon's inverse solve (three samples per grid
    point: c = tau(x, 0, 0), a = tau(x, 0, x_s) - c, b = tau(x, x_s, x_ss) -
    c), the speed limit as toppra's bound on x = s'^2. Interpolation
    discretization, as ``sgp retime``. ``cache``: compute the coefficients
    once and give the same arrays to later calls (to time toppra's own
    algorithm alone)."""

    def __init__(self, client: Client, force: float, speed: float | None, cache: bool = False) -> None:
        super().__init__()
        self.client = client
        self.force = force
        self.speed = speed
        self.cache = cache
        self._cached: tuple[np.ndarray, ...] | None = None
        self.set_discretization_type(toppra.constraint.DiscretizationType.Interpolation)
        self.identical = True  # F and g are the same at every grid point
        self._format_string = "sgp inverse dynamics through sgpd"

    def compute_constraint_params(self, path: Any, gridpoints: np.ndarray, *args: Any, **kwargs: Any) -> tuple:
        if self.cache and self._cached is not None:
            return self._cached
        n = len(gridpoints)
        a, b, c = np.zeros((n, 6)), np.zeros((n, 6)), np.zeros((n, 6))
        xbound = np.zeros((n, 2))
        xbound[:, 1] = MAXX
        z = [0.0] * 6
        samples = []
        for s in gridpoints:
            x, xs, xss = list(path(s, 0)), list(path(s, 1)), list(path(s, 2))
            samples += [Sample(float(s), x, z, z), Sample(float(s), x, z, xs), Sample(float(s), x, xs, xss)]
        answers: list[Any] = []
        for k in range(0, len(samples), 63):
            answers += self.client.call_window("inverse", samples[k:k + 63])
        for i in range(n):
            rest, acc, vel = answers[3 * i:3 * i + 3]
            if not (rest.ok and acc.ok and vel.ok):
                raise ValueError(f"grid point {i}: {rest.status}, {acc.status}, {vel.status}")
            c[i] = rest.tau
            a[i] = np.array(acc.tau) - c[i]
            b[i] = np.array(vel.tau) - c[i]
            if self.speed is not None:
                ds = max(abs(v) for v in vel.d_dot)
                if ds > 0:
                    xbound[i, 1] = min(MAXX, self.speed ** 2 / ds ** 2)
        F = np.vstack([np.eye(6), -np.eye(6)])
        g = np.full(12, self.force)
        ubound = np.array([[-MAXU, MAXU]] * n)
        result = (a, b, c, F, g, ubound, xbound)
        if self.cache:
            self._cached = result
        return result


def toppra_instance(client: Client, case: int, force: float, speed: float | None, grid: int,
                    cache: bool = False) -> toppra.algorithm.TOPPRA:
    """toppra's TOPP-RA on case ``case``'s path, ``grid`` points, seidel's LP solver."""
    gridpoints = np.linspace(0.0, CASE_DURATION, grid)
    return toppra.algorithm.TOPPRA([SgpDynamics(client, force, speed, cache)], CasePath(case),
                                   gridpoints=gridpoints, solver_wrapper="seidel")


def duration(instance: toppra.algorithm.TOPPRA) -> float:
    """The time-optimal duration (s) that ``instance`` finds, from rest to rest."""
    _, sd, _, _ = instance.compute_parameterization(0, 0, return_data=True)
    if sd is None:
        raise ValueError("toppra found no parameterization")
    ds = np.diff(instance.problem_data.gridpoints)
    return float(np.sum(2 * ds / (sd[:-1] + sd[1:])))
