"""The native module's outputs that the design sweep needs beyond forces:
``sgp.inverse(..., limbs=(d, d_dot, condition))`` and ``Platform.spec``.

- d and d' against the reference kinematics (``*_kin.csv``, Pinocchio's),
  to rounding, on both platforms;
- d' against the finite difference of d along a case (no reference needed);
- the condition number against the workspace classification's (a second
  route: ``reach::classify``'s single solve at rest), bit for bit;
- a sample without an answer: NaN in all three, the status as without limbs;
- ``Platform.spec`` written back as TOML gives an equal model (equal hash).
"""

from __future__ import annotations

import numpy as np
import pytest

import sgp
from sgp.sweep.designs import toml_text

from .native_data import CASES, columns, platform, table, trajectory
from .conftest import DATA


def _limbs(model: sgp.Platform, x: np.ndarray, xd: np.ndarray, xdd: np.ndarray):
    n = len(x)
    d, d_dot, cond = np.full((n, 6), -1.0), np.full((n, 6), -1.0), np.full(n, -1.0)
    tau, _, status = sgp.inverse(model, x, xd, xdd, limbs=(d, d_dot, cond))
    return tau, status, d, d_dot, cond


@pytest.mark.parametrize("case,plat", [c for c in CASES if c[0] != "static"])
def test_limb_lengths_and_rates_match_the_reference_kinematics(case: str, plat: str) -> None:
    _, x, xd, xdd = trajectory(case)
    _, status, d, d_dot, cond = _limbs(platform(plat), x, xd, xdd)
    assert (status == 0).all()
    header, kin = table(DATA / f"{case}_kin.csv")
    want_d = columns(header, kin, [f"d{i}" for i in range(1, 7)])
    want_dd = columns(header, kin, [f"dot_d{i}" for i in range(1, 7)])
    # Rounding: a few ulps of the lengths (~1 m) and of the rates.
    assert np.abs(d - want_d).max() <= 4e-15 * np.abs(want_d).max()
    assert np.abs(d_dot - want_dd).max() <= 1e-13 * max(1.0, np.abs(want_dd).max())
    assert np.isfinite(cond).all() and (cond >= 1.0).all()


def test_limb_rates_are_the_derivative_of_the_lengths() -> None:
    model = sgp.Platform.preset("tsai2000")
    case = sgp.Case(6)
    h = 1e-5
    for t in np.linspace(0.1, 2.0, 7):
        rows = [case.sample(float(t + k * h)) for k in (-1, 0, 1)]
        x = np.array([r.x for r in rows])
        xd = np.array([r.xd for r in rows])
        xdd = np.array([r.xdd for r in rows])
        _, status, d, d_dot, _ = _limbs(model, x, xd, xdd)
        assert (status == 0).all()
        central = (d[2] - d[0]) / (2 * h)
        # Truncation O(h^2 d''') ~ 1e-10, rounding ~ 1e-16 / h ~ 1e-11.
        assert np.abs(central - d_dot[1]).max() < 1e-8


def test_the_condition_number_is_the_classifications_at_rest() -> None:
    model = sgp.Platform.preset("tsai2000")
    poses = sgp.workspace.grid(sgp.workspace.axis(-2.0, -1.0, 9), sgp.workspace.axis(-0.4, 0.4, 9), z=1.0)
    reach, condition = sgp.workspace.classify(model, poses)
    zero = np.zeros_like(poses)
    _, status, _, _, cond = _limbs(model, poses, zero, zero)
    solved = status == 0
    assert solved.sum() > 40
    # The same 6x6 system at rest, solved by the single solver and by the
    # window solver: the same bits.
    assert np.array_equal(cond[solved], condition[solved])


def test_a_failed_sample_has_nan_limbs_and_the_same_status() -> None:
    model = sgp.Platform.from_toml(DATA / "tsai2000_limits.toml")
    x = np.array([[-1.5, 0.0, 1.0, 0, 0, 0], [-1.5, 0.0, 9.0, 0, 0, 0], [np.nan, 0, 1, 0, 0, 0]])
    z = np.zeros_like(x)
    tau, status, d, d_dot, cond = _limbs(model, x, z, z)
    tau0, _, status0 = sgp.inverse(model, x, z, z)
    assert np.array_equal(status, status0) and status[0] == 0 and (status[1:] != 0).all()
    assert np.array_equal(tau, tau0, equal_nan=True)
    assert np.isnan(d[1:]).all() and np.isnan(d_dot[1:]).all() and np.isnan(cond[1:]).all()
    assert np.isfinite(d[0]).all() and np.isfinite(cond[0])


def test_limbs_arguments_are_checked() -> None:
    model = sgp.Platform.preset("tsai2000")
    x = np.tile([-1.5, 0.0, 1.0, 0, 0, 0], (4, 1))
    z = np.zeros_like(x)
    with pytest.raises(ValueError, match="`limbs` must be a tuple of 3 arrays"):
        sgp.inverse(model, x, z, z, limbs=(np.empty((4, 6)), np.empty((4, 6))))
    with pytest.raises(ValueError, match="`d_dot` must have shape"):
        sgp.inverse(model, x, z, z, limbs=(np.empty((4, 6)), np.empty((3, 6)), np.empty(4)))
    with pytest.raises(TypeError, match="`condition`"):
        sgp.inverse(model, x, z, z, limbs=(np.empty((4, 6)), np.empty((4, 6)), np.empty(4, np.float32)))
    d = np.empty((4, 6))
    with pytest.raises(ValueError, match="shares memory"):
        sgp.inverse(model, x, z, z, limbs=(d, d, np.empty(4)))


@pytest.mark.parametrize("name", ["tsai2000", "desk6", "desk6_limits", "tsai2000_limits"])
def test_the_spec_written_as_toml_is_the_same_model(name: str) -> None:
    model = platform(name)
    again = sgp.Platform.parse(toml_text(model.spec), f"{name} again")
    assert again.hash == model.hash
    assert again.limits == model.limits and again.stroke == model.stroke
