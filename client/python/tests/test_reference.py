"""Every reference case through the real daemon and the Python client,
compared byte for byte with the offline ``sgp solve`` output."""

from __future__ import annotations

import io
import math
from pathlib import Path

import pytest

import sgp
from sgp.batch import solve_csv, solve_samples
from sgp.csvio import TRAJECTORY_HEADER
from sgp.trajectory import Case

from .conftest import DATA, python_sgp, run_sgp

# (name, platform file or None for the built-in tsai2000, trajectory file)
FILES = [(f"case{n}", None, f"case{n}.csv") for n in range(1, 8)] + [
    ("p1", "desk6.toml", "p1.csv"),
    ("static", None, "static.csv"),
]


def offline(*args: str) -> bytes:
    out = run_sgp("solve", *args)
    assert out.returncode == 0, out.stderr.decode()
    return out.stdout


@pytest.mark.parametrize("wait", ["spin", "hybrid", "event"])
def test_built_in_cases_match_the_offline_solve(start_daemon, wait: str) -> None:
    d = start_daemon("cases", wait="hybrid")
    with sgp.Client(d.service, wait) as c:
        for n in range(1, 8):
            buf = io.StringIO()
            summary = solve_samples(c, Case(n).samples(), buf)
            assert summary.samples == 201 and summary.failed == 0
            assert buf.getvalue().encode() == offline("--case", str(n)), f"case {n}, {wait}"


@pytest.mark.parametrize("name,platform,trajectory", FILES, ids=[f[0] for f in FILES])
def test_reference_files_match_the_offline_solve(start_daemon, name: str, platform: str | None,
                                                 trajectory: str) -> None:
    plat = str(DATA / platform) if platform else None
    d = start_daemon(name, wait="hybrid", platform=plat)
    args = ["--trajectory", str(DATA / trajectory)] + (["--platform", plat] if plat else [])
    want = offline(*args)
    with sgp.Client(d.service, "spin") as c:
        for depth in (1, sgp.MAX_IN_FLIGHT):
            buf = io.StringIO()
            solve_csv(c, str(DATA / trajectory), buf, depth=depth)
            assert buf.getvalue().encode() == want, f"{name}, depth {depth}"


def test_the_command_line_writes_the_same_file(start_daemon, tmp_path: Path) -> None:
    plat = str(DATA / "desk6.toml")
    d = start_daemon("cli", platform=plat)
    out = tmp_path / "p1_py.csv"
    py = python_sgp("solve", "--trajectory", str(DATA / "p1.csv"), "--service", d.service, "--out", str(out))
    assert py.returncode == 0, py.stderr.decode()
    assert "samples: 401 (401 ok, 0 failed)" in py.stderr.decode()
    assert out.read_bytes() == offline("--platform", plat, "--trajectory", str(DATA / "p1.csv"))
    # stdout, a built-in case, fewer samples
    py = python_sgp("solve", "--case", "4", "--samples", "17", "--service", d.service)
    assert py.returncode == 0, py.stderr.decode()
    assert py.stdout == offline("--case", "4", "--samples", "17", "--platform", plat)


def test_infeasible_samples_are_written_as_rust_writes_them(start_daemon, tmp_path: Path) -> None:
    """Failures: empty number fields and the status name, exit code 1, on both sides."""
    good = Case(1).samples(5)
    rows = []
    for k, s in enumerate(good):
        row = [s.t, *s.x, *s.xd, *s.xdd]
        if k == 1:
            row[5] = math.nan  # non_finite_input
        if k == 2:
            row[3] = 0.4  # the platform joints in the base plane: a singular pose
        if k == 3:
            row[5] = math.pi / 2  # pitch at 90 deg
        if k == 4:
            row[13:16] = [1e308] * 3  # accelerations so large that a result overflows
        rows.append(",".join(repr(v) for v in row))
    path = tmp_path / "bad_samples.csv"
    path.write_text(",".join(TRAJECTORY_HEADER) + "\n" + "\n".join(rows) + "\n")
    rust = run_sgp("solve", "--trajectory", str(path))
    assert rust.returncode == 1, rust.stderr.decode()
    d = start_daemon("infeasible")
    py = python_sgp("solve", "--trajectory", str(path), "--service", d.service)
    assert py.returncode == 1, py.stderr.decode()
    assert py.stdout == rust.stdout
    statuses = [line.rsplit(",", 1)[1] for line in py.stdout.decode().splitlines()[1:]]
    assert statuses == ["ok", "non_finite_input", "singular_pose", "pitch_singular", "non_finite_result"]


def test_a_malformed_row_stops_the_batch_after_the_rows_before_it(start_daemon, tmp_path: Path) -> None:
    lines = (DATA / "case2.csv").read_text().splitlines()
    bad = lines[:11] + [lines[11].replace(",", ",abc,", 1).rsplit(",", 1)[0]] + lines[12:]
    path = tmp_path / "bad_row.csv"
    path.write_text("\n".join(bad) + "\n")
    d = start_daemon("badrow")
    rust = run_sgp("solve", "--trajectory", str(path))
    assert rust.returncode == 2
    py = python_sgp("solve", "--trajectory", str(path), "--service", d.service)
    assert py.returncode == 2
    assert py.stderr.decode().strip().splitlines()[-1] == rust.stderr.decode().strip()
    good_out = offline("--trajectory", str(DATA / "case2.csv")).decode().splitlines(keepends=True)
    assert py.stdout.decode() == "".join(good_out[:11])  # header + the 10 rows before the bad one


def test_solution_fields(start_daemon, tmp_path: Path) -> None:
    # tsai2000 with a stroke, so that a limb can be out of it
    toml = (DATA / "tsai2000.toml").read_text().replace("[limb]\n", "[limb]\nstroke = [1.0, 3.0]\n", 1)
    (tmp_path / "stroke.toml").write_text(toml)
    d = start_daemon("fields", platform=str(tmp_path / "stroke.toml"))
    s = Case(6).sample(0.3)
    with sgp.Client(d.service, "spin") as c:
        full = c.solve(s.t, s.x, s.xd, s.xdd)
        assert full.ok and full.status is sgp.Status.OK
        assert str(full.status) == "ok" and full.status == 0
        assert full.t == s.t and full.seq >= 1 and full.service_ns > 0
        assert len(full.tau) == 6 and len(full.lambda_) == 18 and len(full.d) == len(full.d_dot) == 6
        assert all(1.0 < d_i < 3.0 for d_i in full.d) and math.isfinite(full.condition)
        lean = c.solve(s.t, s.x, s.xd, s.xdd, skip_lambda=True)
        assert lean.tau == full.tau and lean.lambda_ == (0.0,) * 18
        bad = c.solve(s.t, [s.x[0], s.x[1], 5.0, 0, 0, 0], s.xd, s.xdd)
        assert bad.status is sgp.Status.OUT_OF_STROKE and not bad.ok
        assert f"{bad.status}" == "out_of_stroke" and bad.status == 3
        assert 1 <= bad.detail_index <= 6 and bad.detail_value > 3.0
        assert bad.tau == (0.0,) * 6
        with pytest.raises(ValueError):
            c.solve(0.0, [0.0] * 5, [0.0] * 6, [0.0] * 6)
