"""The in-process solver (sgp._sgp) against the reference data of every
public case and kind, with the tolerances of the Rust tests
(shared/core/tests/reference.rs, forward_dynamics.rs, forward_kinematics.rs),
and the same answers whatever the memory layout of the arrays."""

from __future__ import annotations

import numpy as np
import pytest

import sgp

from .conftest import DATA
from .native_data import CASES, columns, platform, table, trajectory

#: shared/core/tests/reference.rs: max |error| / max |reference| per column.
REFERENCE_TOLERANCE = 5e-14


def worst_column(got: np.ndarray, want: np.ndarray, floor: float = 1e-300) -> float:
    """Per column: max |got - want| / max |want|; the worst."""
    scale = np.maximum(np.abs(want).max(axis=0), floor)
    return float((np.abs(got - want).max(axis=0) / scale).max())


@pytest.mark.parametrize("case,plat", CASES)
def test_inverse_matches_the_reference(case: str, plat: str) -> None:
    model = platform(plat)
    t, x, xd, xdd = trajectory(case)
    header, want = table(DATA / f"{case}_out.csv")
    tau, lam, status = sgp.inverse(model, x, xd, xdd, t=t)
    assert status.dtype == np.uint32 and (status == 0).all(), [sgp.STATUS_NAMES[s] for s in set(status)]
    assert tau.shape == (len(t), 6) and lam.shape == (len(t), 18)
    err_tau = worst_column(tau, columns(header, want, [f"tau{i}" for i in range(1, 7)]))
    err_lam = worst_column(lam, want[:, 7:25])
    assert header[7:25] == [f"f{c}{i}" for i in range(1, 7) for c in "xyz"]
    assert max(err_tau, err_lam) <= REFERENCE_TOLERANCE, (case, err_tau, err_lam)


@pytest.mark.parametrize("case,plat", [("case1", "tsai2000"), ("p1", "desk6")])
def test_forward_matches_the_reference(case: str, plat: str) -> None:
    model = platform(plat)
    _, rows = table(DATA / "fd" / f"{case}_fd.csv")
    _, want = table(DATA / "fd" / f"{case}_fd_out.csv")
    xdd, lam, status = sgp.forward(model, rows[:, 1:7], rows[:, 7:13], rows[:, 13:19])
    assert (status == 0).all()
    # forward_dynamics.rs: 1e-9 of each column's largest value.
    assert worst_column(np.hstack([xdd, lam]), want[:, 1:]) <= 1e-9
    # Every 5th sample carries the inverse solution's tau: x'' is the trajectory's.
    _, _, _, want_xdd = trajectory(case)
    scale = np.maximum(np.abs(want_xdd).max(axis=0), 1.0)
    assert (np.abs(xdd[::5] - want_xdd[::5]) <= 1e-9 * scale).all()


def limb_inputs(case: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    header, rows = table(DATA / f"{case}_kin.csv")
    return tuple(columns(header, rows, [f"{p}d{i}" for i in range(1, 7)]) for p in ("", "dot_", "ddot_"))


def worst_relative(got: np.ndarray, want: np.ndarray) -> float:
    """forward_kinematics.rs: per column max |error| / max |want|, the scale
    floored at 1e-3 of the largest column's."""
    col = np.abs(want).max(axis=0)
    scale = np.maximum(col, 1e-3 * max(col.max(), 1e-300))
    return float((np.abs(got - want).max(axis=0) / scale).max())


@pytest.mark.parametrize("case,plat", CASES)
@pytest.mark.parametrize("cold", [False, True])
def test_fk_gives_back_the_reference_trajectory(case: str, plat: str, cold: bool) -> None:
    model = platform(plat)
    _, x, xd, xdd = trajectory(case)
    d, d_dot, d_ddot = limb_inputs(case)
    gx, gxd, gxdd, iterations, status = sgp.fk(model, d, d_dot, d_ddot, cold=cold, threads=2 if cold else 1)
    assert (status == 0).all() and (iterations <= 50).all()
    assert np.abs(gx - x).max() <= 1e-10
    assert worst_relative(gxd, xd) <= 1e-9
    assert worst_relative(gxdd, xdd) <= 1e-9


def test_a_warm_batch_does_not_depend_on_the_batches_before() -> None:
    """The model's pooled forward-kinematics workspace starts every warm
    batch afresh: case 2's limbs after case 1's give the bits and the
    iterations they give on a new model, also where the batch's first row
    fails (its second then starts cold, not from case 1's last pose)."""
    model = platform("tsai2000")
    d, d_dot, d_ddot = limb_inputs("case2")
    d[0, 0] = np.nan
    sgp.fk(model, *limb_inputs("case1"))
    after = sgp.fk(model, d, d_dot, d_ddot)
    fresh = sgp.fk(platform("tsai2000"), d, d_dot, d_ddot)
    for a, f in zip(after, fresh):
        assert np.array_equal(a, f, equal_nan=True)
    assert sgp.STATUS_NAMES[after[4][0]] == "non_finite_input" and (after[4][1:] == 0).all()


def test_a_sample_that_does_not_converge_reports_its_steps() -> None:
    """Lengths no pose has: `not_converged` after the iteration limit, and
    the steps taken in `iterations` (the only place a caller learns them)."""
    d = np.array([[1.2, 1.2, 1.2, 1.2, 1.2, 3.0], [5.0] * 6])
    x, _, _, iterations, status = sgp.fk(platform("tsai2000"), d)
    assert [sgp.STATUS_NAMES[s] for s in status] == ["not_converged", "ok"]
    assert iterations[0] == 50 and 0 < iterations[1] < 50 and np.isnan(x[0]).all()


def layouts(a: np.ndarray) -> dict[str, np.ndarray]:
    """The same numbers in C order, Fortran order, every other row of a
    bigger array, reversed rows (negative strides), and interleaved columns."""
    wide = np.zeros((2 * len(a), 12))
    wide[::2, ::2] = a
    return {
        "C": np.ascontiguousarray(a),
        "F": np.asfortranarray(a),
        "strided": wide[::2, ::2],
        "reversed": np.ascontiguousarray(a[::-1])[::-1],
    }


def test_every_layout_and_thread_count_gives_the_same_bits() -> None:
    model = platform("desk6")
    t, x, xd, xdd = trajectory("p2")
    want = sgp.inverse(model, x, xd, xdd, t=t)
    lx, lxd, lxdd = layouts(x), layouts(xd), layouts(xdd)
    for name in lx:
        assert not (name == "strided") or not lx[name].flags.c_contiguous
        for threads in (1, 2, 3):
            got = sgp.inverse(model, lx[name], lxd[name], lxdd[name], t=t, threads=threads)
            for g, w in zip(got, want):
                assert np.array_equal(g, w), (name, threads)
    # Outputs of any layout are filled in place.
    out = (np.asfortranarray(np.empty((len(t), 6))), np.zeros((2 * len(t), 18))[::2], np.zeros(len(t), np.uint32))
    got = sgp.inverse(model, x, xd, xdd, t=t, out=out)
    for g, o, w in zip(got, out, want):
        assert g is o and np.array_equal(o, w)


def test_a_long_batch_is_the_short_batches() -> None:
    """Windows of 64 cut anywhere: a batch of 1000 equals its samples one by one."""
    model = platform("tsai2000")
    rng = np.random.default_rng(1)
    x = np.array([-1.5, 0.0, 1.0, 0.0, 0.0, 0.0]) + rng.uniform(-0.2, 0.2, (1000, 6))
    xd, xdd = rng.uniform(-1, 1, (1000, 6)), rng.uniform(-3, 3, (1000, 6))
    tau, lam, status = sgp.inverse(model, x, xd, xdd, threads=2)
    for i in range(0, 1000, 37):
        t1, l1, s1 = sgp.inverse(model, x[i:i + 1], xd[i:i + 1], xdd[i:i + 1])
        assert s1[0] == status[i]
        assert np.array_equal(t1[0], tau[i], equal_nan=True) and np.array_equal(l1[0], lam[i], equal_nan=True)


def test_limits_check_names_the_broken_limits() -> None:
    model = platform("desk6_limits")
    _, x, xd, xdd = trajectory("p1")
    warnings, status = sgp.limits.check(model, x, xd, xdd)
    assert warnings.dtype == np.uint32 and (status == 0).all()
    w2 = np.zeros(len(x), np.uint32)
    sgp.inverse(model, x, xd, xdd, warnings=w2)
    assert np.array_equal(warnings, w2)
    # Without [limits] nothing is ever broken.
    assert not sgp.limits.check(platform("desk6"), x, xd * 100, xdd)[0].any()
    assert sgp.limits.names(1 | 16) == ["force_limit", "limb_collision"]


def test_status_names_are_the_wire_statuses() -> None:
    assert list(sgp.STATUS_NAMES) == [s.label for s in sorted(sgp.Status)]
    assert sgp.workspace.NAMES[0] == "reachable"
