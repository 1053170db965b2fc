"""Motion cueing (kind ``cue``) through the real daemon: a drive replayed
sample by sample (and in windows) is ``sgp cue``'s output bit for bit (the
repr of every float); a NaN and a wrong time step are refused with the
state kept; a reset starts the stream again; a platform without a neutral
pose answers ``no_neutral``."""

from __future__ import annotations

import csv
import io
import math

import sgp
from sgp import Status

from .conftest import DATA, run_sgp

PLATFORM = str(DATA / "tsai2000_cue.toml")
RATE = "200"
POSE = ["x", "y", "z", "phi_x", "phi_y", "phi_z"]
RATES = ["vx", "vy", "vz", "dphi_x", "dphi_y", "dphi_z"]
ACC = ["ax", "ay", "az", "ddphi_x", "ddphi_y", "ddphi_z"]


def offline(maneuver: str) -> list[dict[str, str]]:
    out = run_sgp("cue", "--platform", PLATFORM, "--maneuver", maneuver, "--rate", RATE, "--preview", "0", "--out", "-")
    assert out.returncode == 0, out.stderr.decode()
    return list(csv.DictReader(io.StringIO(out.stdout.decode())))


def vehicle(row: dict[str, str]) -> tuple[float, tuple[float, ...], tuple[float, ...]]:
    """The vehicle sample of an ``sgp cue`` row (the maneuvers have wx = wy = 0)."""
    return float(row["t"]), (float(row["fx"]), float(row["fy"]), float(row["fz"])), (0.0, 0.0, float(row["wz"]))


def check(got: sgp.CueSolution, row: dict[str, str], what: str) -> None:
    """Every number of the row, bit for bit (repr), and the names."""
    assert got.cued, f"{what}: {got.status}"
    want = [row[c] for c in ["t", *POSE, *RATES, *ACC, "fx_d", "fy_d", "fz_d", "wz_d"]]
    want += [row[f"tau{i}"] for i in range(1, 7)] + [row[f"d{i}"] for i in range(1, 7)] + [row["kappa"]]
    mine = [got.t, *got.x, *got.xd, *got.xdd, *got.f_d, got.omega_d[2], *got.tau, *got.d, got.kappa]
    assert [repr(float(v)) for v in mine] == [repr(float(v)) for v in want], what
    assert str(got.status) == row["status"], what
    names = [n for bit, n in sgp._wire.CUE_FLAG_NAMES.items() if got.cue_flags & bit]
    assert ("+".join(names) or "ok") == row["cue"], what


def test_a_drive_through_the_daemon_is_sgp_cue_bit_for_bit(start_daemon) -> None:
    rows = offline("lane_change")
    d = start_daemon("cue", platform=PLATFORM, extra=("--cue-rate", RATE))
    xs, rolls = [], []
    with sgp.Client(d.service, "spin") as c:
        half = len(rows) // 2
        for k, row in enumerate(rows[:half]):
            got = c.cue(*vehicle(row), reset=k == 0)
            check(got, row, f"row {k + 1}")
            xs.append(got.x[1])
            rolls.append(got.x[3])
        k = half
        while k < len(rows):
            window = rows[k:k + sgp.WINDOW]
            samples = [(t, (*f, *w), None, None) for t, f, w in map(vehicle, window)]
            for j, got in enumerate(c.call_window("cue", samples)):
                assert isinstance(got, sgp.CueSolution)
                check(got, window[j], f"row {k + j + 1}, windowed")
            k += len(window)
    # Not a weak test: the platform really moves (sideways and in roll with
    # the lane change), so every filter and the MPC's answers are compared.
    assert max(xs) - min(xs) > 1e-3 and max(rolls) - min(rolls) > 1e-3, "the drive hardly moves the platform"


def test_refused_samples_keep_the_state_and_a_reset_starts_again(start_daemon) -> None:
    rows = offline("braking")
    d = start_daemon("cue-state", platform=PLATFORM, extra=("--cue-rate", RATE))
    with sgp.Client(d.service, "hybrid") as c, sgp.Client(d.service, "spin") as other:
        first = c.cue(*vehicle(rows[0]), reset=True)
        check(first, rows[0], "row 1")
        for k in range(1, 300):
            t, f, w = vehicle(rows[k])
            if k == 250:
                nan = c.cue(t, (f[0], math.nan, f[2]), w)
                assert (nan.cued, nan.status, nan.detail_index) == (False, Status.NON_FINITE_INPUT, 2)
                assert math.isnan(nan.kappa) and nan.x == (0.0,) * 6
                late = c.cue(t + 0.5 / float(RATE), f, w)
                assert (late.cued, late.status) == (False, Status.BAD_TIME_STEP)
                # The other client's bad input harms neither (a fresh state each).
                assert other.cue(t, (math.inf, 0.0, 9.8), w).status is Status.NON_FINITE_INPUT
            check(c.cue(t, f, w), rows[k], f"row {k + 1}")
        check(c.cue(*vehicle(rows[0]), reset=True), rows[0], "row 1 after a reset")
        check(c.cue(*vehicle(rows[1])), rows[1], "row 2 after a reset")


def test_a_platform_without_a_neutral_pose_answers_no_neutral(start_daemon) -> None:
    d = start_daemon("cue-none")
    with sgp.Client(d.service, "spin") as c:
        got = c.cue(0.0, (0.0, 0.0, 9.8), (0.0, 0.0, 0.0), reset=True)
        assert (got.cued, got.status, got.ok) == (False, Status.NO_NEUTRAL, False)
        assert c.solve(0.0, (0.0, 0.0, 1.0, 0.0, 0.0, 0.0), (0.0,) * 6, (0.0,) * 6).status is not None
