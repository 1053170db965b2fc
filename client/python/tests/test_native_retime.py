"""sgp.retime against ``sgp retime`` bit for bit (a case, a trajectory's
arrays, waypoints), against the inverse dynamics of its own rows (within
the limits, the forces it reports), and its errors."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import sgp

from .conftest import DATA, run_sgp
from .native_data import read_table, trajectory


def sgp_retime(*args: str) -> list[list[str]]:
    r = run_sgp("retime", *args, "--out", "-", timeout=120)
    assert r.returncode == 0, r.stderr.decode()
    header, rows = read_table(r.stdout.decode())
    assert header[-1] == "binding" and len(header) == 20
    return rows


def same_rows(got: tuple, rows: list[list[str]]) -> None:
    t, x, xd, xdd, _, _, binding, _ = got
    assert len(t) == len(rows)
    want = np.array([[float(v) for v in r[:19]] for r in rows])
    assert np.array_equal(np.hstack([t[:, None], x, xd, xdd]), want)
    assert binding == [r[19] for r in rows]


@pytest.mark.parametrize("source", ["case", "path", "waypoints"])
def test_retime_equals_sgp_retime_bit_for_bit(source: str, tmp_path: Path) -> None:
    model = sgp.Platform.preset("tsai2000")
    if source == "case":
        args = ["--case", "1", "--force-max", "40", "--speed-max", "1"]
        got = sgp.retime(model, case=1, force_max=40.0, speed_max=1.0)
    elif source == "path":
        args = ["--trajectory", str(DATA / "case2.csv"), "--force-max", "12", "--grid", "300", "--dt", "0.002"]
        got = sgp.retime(model, path=trajectory("case2"), force_max=12.0, grid=300, dt=0.002)
    else:
        t = np.array([0.0, 1.0, 2.5, 3.0])
        x = np.array([[-1.5, 0.0, 1.0, 0.0, 0.0, 0.0], [-1.3, 0.2, 1.1, 0.1, 0.0, 0.2],
                      [-1.6, -0.1, 0.95, 0.0, 0.1, -0.1], [-1.5, 0.0, 1.0, 0.0, 0.0, 0.0]])
        lines = ["t,x,y,z,phi_x,phi_y,phi_z"] + [",".join(repr(float(v)) for v in (t[i], *x[i])) for i in range(4)]
        (tmp_path / "w.csv").write_text("\n".join(lines) + "\n")
        args = ["--waypoints", str(tmp_path / "w.csv"), "--force-max", "20", "--speed-max", "0.5", "--payload-mass",
                "0.3"]
        got = sgp.retime(model, waypoints=(t, x), force_max=20.0, speed_max=0.5, payload=0.3)
    same_rows(got, sgp_retime(*args))
    report = got[7]
    assert report["duration"] > 0 and report["rounds"] >= 1


def test_the_retimed_motion_is_within_the_limits_and_on_them() -> None:
    model = sgp.Platform.preset("tsai2000")
    t, x, xd, xdd, tau, d_dot, binding, report = sgp.retime(model, case=3, force_max=30.0, speed_max=0.8)
    # The forces it reports are the inverse dynamics of its rows.
    tau2, _, status = sgp.inverse(model, x, xd, xdd, t=t)
    assert (status == 0).all() and np.array_equal(tau, tau2)
    assert np.abs(tau).max() <= 30.0 * (1 + 1e-12) and np.abs(d_dot).max() <= 0.8 * (1 + 1e-12)
    # Time-optimal: some limit binds (within 0.1 %) most of the time.
    at_limit = (np.abs(tau) >= 30.0 * 0.999).any(axis=1) | (np.abs(d_dot) >= 0.8 * 0.999).any(axis=1)
    assert at_limit.mean() > 0.5
    assert np.isclose(report["peak_force"], np.abs(tau).max()) and binding.count("none") < len(binding)


def test_retime_errors() -> None:
    model = sgp.Platform.preset("tsai2000")
    with pytest.raises(sgp.RetimeInfeasible) as info:
        sgp.retime(model, case=1, force_max=1.0)        # gravity alone needs more
    assert info.value.index is not None and isinstance(info.value, sgp.RetimeError)
    with pytest.raises(sgp.RetimeError, match="no limit to retime against"):
        sgp.retime(model, case=1)
    with pytest.raises(ValueError, match="`force_max` must be a finite number > 0 N"):
        sgp.retime(model, case=1, force_max=-3.0)
    with pytest.raises(ValueError, match="exactly one of"):
        sgp.retime(model, force_max=10.0)
    with pytest.raises(sgp.RetimeError, match="does not increase"):
        sgp.retime(model, waypoints=(np.array([0.0, 0.0]), np.zeros((2, 6))), force_max=10.0)
    with pytest.raises(sgp.RetimeError, match="grid needs at least 2 points"):
        sgp.retime(model, case=1, force_max=40.0, grid=1)
    with pytest.raises(TypeError, match="`path` must be a tuple"):
        sgp.retime(model, path=5, force_max=40.0)
