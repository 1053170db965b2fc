"""The in-process solver against the real ``sgp`` binary, bit for bit: its
CSV output writes each number as the shortest text that reads back to the
same double, so ``float(field) == answer`` exactly. A hypothesis property
test of random poses (``sgp solve --trajectory``, limits included); forward
kinematics warm, cold and from a guess (``sgp fk``); forward dynamics
(``sgp forward``); the workspace map (``sgp workspace``); simulations
(``sgp simulate``)."""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import sgp

from .conftest import DATA, run_sgp
from .native_data import numbers, platform, read_table, table, trajectory, write_trajectory

HOMES = {"tsai2000": [-1.5, 0.0, 1.0, 0.0, 0.0, 0.0], "desk6_limits": [0.0, 0.0, 0.2, 0.0, 0.0, 0.0]}
#: Half-widths of the random poses around home (m, rad), rates (/s) and
#: accelerations (/s^2): wide enough that some samples fail.
SPREAD = {"tsai2000": (0.8, 0.7, 3.0, 30.0), "desk6_limits": (0.03, 0.25, 1.0, 20.0)}


def sgp_out(*args: str) -> tuple[list[str], list[list[str]]]:
    r = run_sgp(*args, "--out", "-")
    assert r.returncode in (0, 1), r.stderr.decode()
    return read_table(r.stdout.decode())


def same(got: np.ndarray, fields: list[list[str]], what: str) -> None:
    """Bit for bit (NaN where the CLI wrote an empty field)."""
    want = np.array([numbers(f) for f in fields]).reshape(got.shape)
    bad = ~((got == want) | (np.isnan(got) & np.isnan(want)))
    assert not bad.any(), f"{what}: first difference at {np.argwhere(bad)[0]}: {got[bad][0]!r} vs {want[bad][0]!r}"


def batch(plat: str, n: int, seed: int) -> tuple[np.ndarray, ...]:
    rng = np.random.default_rng(seed)
    pos, ang, rate, acc = SPREAD[plat]
    half = np.array([pos] * 3 + [ang] * 3)
    x = np.array(HOMES[plat]) + rng.uniform(-1, 1, (n, 6)) * half
    xd = rng.uniform(-rate, rate, (n, 6))
    xdd = rng.uniform(-acc, acc, (n, 6))
    t = np.cumsum(rng.uniform(0.0, 0.01, n))
    # Some entries of some rows take values that fail: NaN, infinities,
    # pitch at 90 degrees, overflowing sizes, denormals.
    odd = [np.nan, np.inf, -np.inf, np.pi / 2, -np.pi / 2, 1e300, -1e300, 5e-324]
    for i in np.flatnonzero(rng.uniform(size=n) < 0.08):
        a = (x, xd, xdd)[rng.integers(3)]
        a[i, rng.integers(6)] = odd[rng.integers(len(odd))]
    return t, x, xd, xdd


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(plat=st.sampled_from(["tsai2000", "desk6_limits"]), n=st.integers(1, 200), seed=st.integers(0, 2**32 - 1),
       threads=st.sampled_from([1, 2]))
def test_random_poses_equal_sgp_solve_bit_for_bit(plat: str, n: int, seed: int, threads: int) -> None:
    t, x, xd, xdd = batch(plat, n, seed)
    model = platform(plat)
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "poses.csv"
        write_trajectory(path, t, x, xd, xdd)
        header, rows = sgp_out("solve", "--platform", str(DATA / f"{plat}.toml"), "--trajectory", str(path))
    assert len(rows) == n
    warnings = np.zeros(n, np.uint32)
    tau, lam, status = sgp.inverse(model, x, xd, xdd, t=t, warnings=warnings, threads=threads)
    s = header.index("status")
    assert [sgp.STATUS_NAMES[c] for c in status] == [r[s] for r in rows]
    same(np.hstack([t[:, None], tau, lam]), [r[:s] for r in rows], "t, tau, lambda")
    if "limit" in header:
        k = header.index("limit")
        assert ["+".join(sgp.limits.names(w)) for w in warnings] == [r[k] for r in rows]


def test_the_random_poses_reach_failures_and_limits() -> None:
    """The property test's poses are not all easy: statuses and limits occur."""
    for plat in HOMES:
        _, x, xd, xdd = batch(plat, 2000, 7)
        _, status = sgp.limits.check(platform(plat), x, xd, xdd)
        assert 0.02 < (status != 0).mean() < 0.9, plat
        assert len(set(status)) >= 4, (plat, {sgp.STATUS_NAMES[c] for c in status})
    warnings, status = sgp.limits.check(platform("desk6_limits"), *batch("desk6_limits", 2000, 7)[1:])
    assert {b for w in warnings for b in sgp.limits.names(w)} >= {"force_limit", "speed_limit"}


@pytest.mark.parametrize("case,plat", [("case1", "tsai2000"), ("p1", "desk6")])
@pytest.mark.parametrize("start", ["warm", "cold", "guess"])
def test_fk_equals_sgp_fk_bit_for_bit(case: str, plat: str, start: str) -> None:
    header, rows = table(DATA / f"{case}_kin.csv")
    cols = lambda p: rows[:, [header.index(f"{p}d{i}") for i in range(1, 7)]]  # noqa: E731
    _, x, _, _ = trajectory(case)
    guess = x[0] + np.array([0.01, -0.01, 0.02, 0.02, -0.01, 0.03])
    flags = {"warm": [], "cold": ["--cold"], "guess": ["--guess", ",".join(repr(float(v)) for v in guess)]}[start]
    out_header, out = sgp_out("fk", "--platform", str(DATA / f"{plat}.toml"), "--lengths",
                              str(DATA / f"{case}_kin.csv"), *flags)
    kw = {"warm": {}, "cold": {"cold": True, "threads": 2}, "guess": {"guess": tuple(guess)}}[start]
    gx, gxd, gxdd, iterations, status = sgp.fk(platform(plat), cols(""), cols("dot_"), cols("ddot_"), **kw)
    assert out_header[-2:] == ["iterations", "status"]
    same(np.hstack([rows[:, :1], gx, gxd, gxdd]), [r[:19] for r in out], f"{case} fk {start}")
    assert [int(r[19]) for r in out] == list(iterations) and all(r[20] == "ok" for r in out)


@pytest.mark.parametrize("case,plat", [("case1", "tsai2000"), ("p1", "desk6")])
def test_forward_equals_sgp_forward_bit_for_bit(case: str, plat: str) -> None:
    _, rows = table(DATA / "fd" / f"{case}_fd.csv")
    _, out = sgp_out("forward", "--platform", str(DATA / f"{plat}.toml"), "--input", str(DATA / "fd" / f"{case}_fd.csv"))
    xdd, lam, status = sgp.forward(platform(plat), rows[:, 1:7], rows[:, 7:13], rows[:, 13:19], threads=2)
    same(np.hstack([rows[:, :1], xdd, lam]), [r[:25] for r in out], case)
    assert [sgp.STATUS_NAMES[c] for c in status] == [r[25] for r in out]


def test_workspace_classify_equals_sgp_workspace_bit_for_bit(tmp_path: Path) -> None:
    plat = DATA / "desk6_limits.toml"
    r = run_sgp("workspace", "--platform", str(plat), "--x=-0.15,0.15", "--y=-0.12,0.12", "--grid", "23,19",
                "--z", "0.19,0.23", "--orientation", "0.1,-0.05,0.2", "--threads", "1", "--out", str(tmp_path))
    assert r.returncode == 0, r.stderr.decode()
    header, rows = read_table((tmp_path / "position.csv").read_text())
    xs, ys = sgp.workspace.axis(-0.15, 0.15, 23), sgp.workspace.axis(-0.12, 0.12, 19)
    poses = np.vstack([sgp.workspace.grid(xs, ys, z, (0.1, -0.05, 0.2)) for z in (0.19, 0.23)])
    same(poses, [row[:6] for row in rows], "the grid's poses")
    reach, condition = sgp.workspace.classify(platform("desk6_limits"), poses, threads=2)
    assert [sgp.workspace.NAMES[c] for c in reach] == [row[6] for row in rows]
    same(condition, [[row[7]] for row in rows], "condition")
    assert len(set(reach)) >= 3, "a map of one class tests little"


@pytest.mark.parametrize("how", ["feedforward+pd", "table", "sampled"])
def test_simulate_equals_sgp_simulate_bit_for_bit(how: str, tmp_path: Path) -> None:
    model = sgp.Platform.preset("tsai2000")
    if how == "feedforward+pd":
        args = ["--case", "3", "--feedforward", "--kp", "2000", "--kd", "40", "--payload-mass", "0.5", "--duration", "0.3"]
        got = sgp.simulate(model, case=3, kp=2000.0, kd=40.0, payload=0.5, steps=300)
    elif how == "table":
        t = np.linspace(0.0, 0.25, 26)
        tau = 7.2 + 0.3 * np.sin(np.outer(t, np.arange(1, 7)))
        lines = ["t,tau1,tau2,tau3,tau4,tau5,tau6"] + [",".join(repr(float(v)) for v in (t[i], *tau[i]))
                                                      for i in range(len(t))]
        (tmp_path / "tau.csv").write_text("\n".join(lines) + "\n")
        args = ["--case", "1", "--tau", str(tmp_path / "tau.csv"), "--tau-limit", "7.4", "--dt", "0.002",
                "--duration", "0.25"]
        got = sgp.simulate(model, case=1, tau=(t, tau), tau_limit=7.4, dt=0.002, steps=125)
    else:
        t, x, xd, xdd = trajectory("case2")
        args = ["--trajectory", str(DATA / "case2.csv"), "--feedforward", "--kp", "500"]
        got = sgp.simulate(model, reference=(t, x, xd, xdd), kp=500.0)
    header, rows = sgp_out("simulate", *args)
    gt, gx, gxd, gxdd, gtau, records, status = got
    assert records == len(rows) and status == 0 and all(r[-1] == "ok" for r in rows)
    same(np.hstack([gt[:, None], gx, gxd, gxdd, gtau]), [r[:25] for r in rows], how)


@pytest.mark.parametrize("kwargs, want", [
    ({"dt": 0.0}, "`dt`: the time step dt must be a finite number > 0 s, found 0"),
    ({"tau_limit": -1.0}, "`tau_limit`: the tau limit must be a finite number > 0 N, found -1"),
    ({"kp": float("nan")}, "`kp`: the PD gain kp must be a finite number >= 0, found NaN"),
    ({"kd": -1.0}, "`kd`: the PD gain kd must be a finite number >= 0, found -1"),
    ({"payload": -1.0}, "`payload`: the payload mass must be >= 0 kg"),
])
def test_a_simulation_that_cannot_be_set_up_names_its_argument(kwargs: dict, want: str) -> None:
    # sgp simulate says the same with its flags (client/cli/tests/cli_simulate.rs).
    with pytest.raises(ValueError) as e:
        sgp.simulate(sgp.Platform.preset("tsai2000"), case=1, **kwargs, steps=10)
    assert str(e.value).startswith(want), str(e.value)


def test_a_simulation_that_goes_infeasible_stops_with_its_status() -> None:
    model = sgp.Platform.preset("tsai2000")
    t = np.array([0.0, 1.0])
    tau = np.full((2, 6), 40.0)          # pushes the platform up and away
    gt, gx, _, _, _, records, status = sgp.simulate(model, case=1, tau=(t, tau), steps=2000)
    r = run_sgp("simulate", "--case", "1", "--tau", "/dev/stdin", "--duration", "2.0", "--out", "-")
    assert 0 < records < 2001 and status != 0
    assert np.isnan(gt[records:]).all() and not np.isnan(gt[:records]).any()
    assert r.returncode in (1, 2)
