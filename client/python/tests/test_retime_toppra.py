"""``sgp retime`` against toppra (PyPI ``toppra`` 0.6, installed by
client/python/run-tests.sh: never skipped), the field's reference
implementation of TOPP-RA, on the same paths and constraints.

toppra gets case N's path and one linear constraint whose coefficients come
from sgp's own inverse solve through the daemon client
(:mod:`sgp.toppra_compat`); both use the interpolation discretization on
the same grid. The durations must agree within 0.5 %.
"""

from __future__ import annotations

import re

import pytest

import sgp
from sgp import toppra_compat

from .conftest import run_sgp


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
        want = toppra_compat.duration(toppra_compat.toppra_instance(client, case, force, speed, grid))
    got = sgp_duration(case, force, speed, grid)
    print(f"case {case}, {force} N, {speed} m/s, grid {grid}: sgp {got:.6f} s, toppra {want:.6f} s, "
          f"{100 * (got - want) / want:+.3f} %")
    assert abs(got - want) <= 0.005 * want, (got, want)
