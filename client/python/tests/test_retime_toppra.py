"""``sgp retime`` against toppra (PyPI ``toppra`` 0.6), the field's
reference implementation of TOPP-RA, on the same paths and constraints.

toppra gets the path of case N (its exact harmonic formulas, as
``sgp retime --case N`` uses them) and one linear constraint of its own
form, a u + b x + c in {F v <= g}, whose coefficients come from sgp's own
inverse solve *through the daemon client*: per grid point three samples, c
= tau(x, 0, 0), a = tau(x, 0, x_s) - c, b = tau(x, x_s, x_ss) - c, the force
limit as F = [I; -I], g = the limit, and the speed limit as toppra's bound
on x = s'^2 (v_max^2 / max d_s^2, d_s the limb rates of (x, x_s)). Both
use the interpolation discretization on the same grid; the durations must
agree within 0.5 %.
"""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

import sgp
from sgp.trajectory import Case

from .conftest import run_sgp

# Installed by client/python/run-tests.sh (the `test` extra): never skipped.
import toppra  # noqa: E402
import toppra.algorithm  # noqa: E402
import toppra.constraint  # noqa: E402
from toppra.constants import MAXU, MAXX  # noqa: E402
from toppra.interpolator import AbstractGeometricPath  # noqa: E402

CASE_DURATION = 2.0 * math.pi / 3.0


class CasePath(AbstractGeometricPath):
    """Case N's pose and its derivatives in s = its own time."""

    def __init__(self, number: int) -> None:
        self.case = Case(number)

    def __call__(self, path_positions, order=0):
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
    def path_interval(self):
        return np.array([0.0, CASE_DURATION])

    @property
    def waypoints(self):
        return None


class SgpDynamics(toppra.constraint.LinearConstraint):
    """tau = a s'' + b s'^2 + c within [-force, force], |d'| <= speed, from the daemon."""

    def __init__(self, client: sgp.Client, force: float, speed: float | None) -> None:
        super().__init__()
        self.client = client
        self.force = force
        self.speed = speed
        self.set_discretization_type(toppra.constraint.DiscretizationType.Interpolation)
        self.identical = True  # F and g are the same at every grid point
        self._format_string = "sgp inverse dynamics through sgpd"

    def compute_constraint_params(self, path, gridpoints, *args, **kwargs):
        n = len(gridpoints)
        a = np.zeros((n, 6))
        b = np.zeros((n, 6))
        c = np.zeros((n, 6))
        xbound = np.zeros((n, 2))
        xbound[:, 1] = MAXX
        samples = []
        for s in gridpoints:
            x, xs, xss = path(s, 0), path(s, 1), path(s, 2)
            z = [0.0] * 6
            samples += [sgp.Sample(float(s), list(x), z, z), sgp.Sample(float(s), list(x), z, list(xs)),
                        sgp.Sample(float(s), list(x), list(xs), list(xss))]
        answers = []
        for k in range(0, len(samples), 63):
            answers += self.client.call_window("inverse", samples[k:k + 63])
        for i in range(n):
            rest, acc, vel = answers[3 * i:3 * i + 3]
            assert rest.ok and acc.ok and vel.ok, (i, rest.status, acc.status, vel.status)
            c[i] = rest.tau
            a[i] = np.array(acc.tau) - c[i]
            b[i] = np.array(vel.tau) - c[i]
            if self.speed is not None:
                ds = max(abs(v) for v in vel.d_dot)
                if ds > 0:
                    xbound[i, 1] = self.speed ** 2 / ds ** 2
        F = np.vstack([np.eye(6), -np.eye(6)])
        g = np.full(12, self.force)
        ubound = np.array([[-MAXU, MAXU]] * n)
        return a, b, c, F, g, ubound, xbound


def toppra_duration(client: sgp.Client, case: int, force: float, speed: float | None, grid: int) -> float:
    path = CasePath(case)
    gridpoints = np.linspace(0.0, CASE_DURATION, grid)
    instance = toppra.algorithm.TOPPRA([SgpDynamics(client, force, speed)], path, gridpoints=gridpoints,
                                       solver_wrapper="seidel")
    sdd, sd, _, _ = instance.compute_parameterization(0, 0, return_data=True)
    assert sd is not None, "toppra found no parameterization"
    ds = np.diff(gridpoints)
    return float(np.sum(2 * ds / (sd[:-1] + sd[1:])))


def sgp_duration(case: int, force: float, speed: float | None, grid: int) -> float:
    args = ["retime", "--case", str(case), "--force-max", str(force), "--grid", str(grid), "--out", "/dev/null"]
    if speed is not None:
        args += ["--speed-max", str(speed)]
    out = run_sgp(*args)
    assert out.returncode == 0, out.stderr.decode()
    m = re.search(r"duration: ([0-9.]+) s", out.stderr.decode())
    assert m, out.stderr.decode()
    return float(m.group(1))


@pytest.mark.parametrize("case,force,speed", [(1, 40.0, 1.0), (4, 25.0, None), (7, 30.0, 0.5)])
def test_sgp_retime_matches_toppra_within_half_a_percent(start_daemon, case: int, force: float,
                                                          speed: float | None) -> None:
    d = start_daemon(f"toppra-{case}", wait="spin")
    grid = 500
    with sgp.Client(d.service, "spin") as client:
        want = toppra_duration(client, case, force, speed, grid)
    got = sgp_duration(case, force, speed, grid)
    print(f"case {case}, {force} N, {speed} m/s, grid {grid}: sgp {got:.6f} s, toppra {want:.6f} s, "
          f"{100 * (got - want) / want:+.3f} %")
    assert abs(got - want) <= 0.005 * want, (got, want)
