"""The CSV formats against the real ``sgp solve``: Rust's number format,
the trajectory reader's rules and error messages."""

from __future__ import annotations

import io
import math
import random
import struct
from pathlib import Path

import pytest

from sgp import _wire
from sgp.csvio import (
    TRAJECTORY_HEADER,
    format_f64,
    format_solution_row,
    parse_f64,
    read_trajectory,
    solution_header,
)
from sgp.errors import TrajectoryError
from sgp.trajectory import Case

from .conftest import DATA, run_sgp

HEADER = ",".join(TRAJECTORY_HEADER)


def interesting_values() -> list[float]:
    """Hand-picked values around every switch of the format, and many random ones."""
    vals = [
        0.0, -0.0, 1.0, -1.0, 7.0, 0.5, 0.1, 0.2, 0.30000000000000004, 1 / 3, 2 / 3, math.pi, -math.e,
        1e-7, 1.5e16, 123456789012345680.0, 1e16, 1e15, 9999999999999998.0, 1e-4, 1e-5, 0.00011,
        9.999999999999999e-05, 1e21, 1e22, 1e23, 1e100, 1e300, 1.7976931348623157e308, 5e-324,
        2.2250738585072014e-308, 2.225073858507201e-308, 123.456, 1234567.0, 4503599627370496.0,
        9007199254740993.0, 1e-300, 3e-5, 0.001, 100.0, 1e5, -2.5e-10, 6.02214076e23,
    ]
    for edge in (1e-4, 1e16, 1e-5, 1e15, 1.0, 0.1):
        x = edge
        for _ in range(5):
            x = math.nextafter(x, math.inf)
            vals.append(x)
        x = edge
        for _ in range(5):
            x = math.nextafter(x, -math.inf)
            vals.append(x)
    rng = random.Random(20240501)
    for _ in range(20000):  # every finite double is equally likely by bit pattern
        (v,) = struct.unpack("<d", rng.getrandbits(64).to_bytes(8, "little"))
        if math.isfinite(v):
            vals.append(v)
    for _ in range(10000):  # decimals of every magnitude
        vals.append(rng.uniform(-1, 1) * 10.0 ** rng.randint(-30, 30))
    for _ in range(2000):  # integers as floats
        vals.append(float(rng.randint(-(10**18), 10**18)))
    for _ in range(3000):  # few fractional bits: where shortest-digit ties happen
        vals.append(rng.randint(1, 2**53) / 2 ** rng.randint(0, 12) * 2 ** rng.randint(0, 20))
    vals += [-v for v in vals[:60]]
    return vals


def rust_t_column(tmp_path: Path, ts: list[float]) -> list[str]:
    """The `t` column `sgp solve` writes for trajectory rows with these times."""
    path = tmp_path / "times.csv"
    row_tail = "," + ",".join(["0"] * 18)
    path.write_text(HEADER + "\n" + "".join(f"{t!r}{row_tail}\n" for t in ts))
    out = run_sgp("solve", "--trajectory", str(path))
    assert out.returncode in (0, 1), out.stderr.decode()
    lines = out.stdout.decode().splitlines()
    assert lines[0] == ",".join(solution_header())
    return [line.split(",", 1)[0] for line in lines[1:]]


def test_numbers_are_written_as_rust_writes_them(tmp_path: Path) -> None:
    vals = interesting_values()
    ts = vals + [math.nan, math.inf, -math.inf]
    rust = rust_t_column(tmp_path, ts)
    assert len(rust) == len(ts)
    mismatches = [(t, r, format_f64(t)) for t, r in zip(ts, rust) if format_f64(t) != r]
    assert not mismatches, f"{len(mismatches)} of {len(ts)} differ, first: {mismatches[:5]}"


def test_known_spellings() -> None:
    cases = [
        (0.0, "0.0"), (-0.0, "-0.0"), (7.0, "7.0"), (1e-7, "1e-7"), (1.5e16, "1.5e16"),
        (123456789012345680.0, "1.2345678901234568e17"), (1e16, "1e16"), (0.0001, "0.0001"),
        (0.00001, "1e-5"), (5e-324, "5e-324"), (1e300, "1e300"), (9999999999999998.0, "9999999999999998.0"),
        (math.nan, "NaN"), (math.inf, "inf"), (-math.inf, "-inf"), (-2.5e-10, "-2.5e-10"),
        # exact ties between two shortest candidates: Rust rounds up, Python's repr to even
        (1000000000000000.25, "1000000000000000.3"), (-2160305094953294.25, "-2160305094953294.3"),
        (205422058643078.125, "205422058643078.13"),
    ]
    for v, text in cases:
        assert format_f64(v) == text, v


@pytest.mark.parametrize(
    "text",
    ["1_0", "+1", ".5", "5.", "1e5", "1E+5", "1.e5", "inf", "-Infinity", "NaN", "-nan", "+inf",
     "0x10", "1e", "e5", ".", "--1", "1.5.2", "\u0661", "1d", "nan(1)", "infinit", "00.10"],
)
def test_numbers_are_read_as_rust_reads_them(tmp_path: Path, text: str) -> None:
    path = tmp_path / "one.csv"
    path.write_text(HEADER + "\n" + ",".join(["0"] * 5 + [text] + ["0"] * 13) + "\n", encoding="utf-8")
    rust = run_sgp("solve", "--trajectory", str(path))
    rust_refuses = rust.returncode == 2
    assert rust.returncode in (0, 1, 2), rust.stderr.decode()
    assert (parse_f64(text) is None) == rust_refuses, (text, rust.stderr.decode())
    if not rust_refuses:
        assert math.isnan(parse_f64(text)) or struct.pack("<d", parse_f64(text)) == struct.pack(
            "<d", float(text)
        )


def rust_error(path: Path) -> str:
    out = run_sgp("solve", "--trajectory", str(path))
    assert out.returncode == 2, out.stderr.decode()
    msg = out.stderr.decode().strip()
    assert msg.startswith("error: ")
    return msg[len("error: "):]


@pytest.mark.parametrize(
    "content",
    [
        "",
        "t,x,y\n",
        HEADER + ",extra\n" + ",".join(["0"] * 19) + "\n",
        HEADER + "\n",
        HEADER + "\n" + ",".join(["0"] * 19) + "\n" + ",".join(["0"] * 18) + "\n",
        HEADER + "\n" + ",".join(["0"] * 5 + ["abc"] + ["0"] * 13) + "\n",
        HEADER.replace("phi_y", " phi_y ") + "\n" + ",".join([" 0 "] * 19) + "\n" + ",".join(["0"] * 3 + ["x"] + ["0"] * 15) + "\n",
    ],
    ids=["empty", "short-header", "extra-column", "no-samples", "field-count", "not-a-number", "trimmed"],
)
def test_malformed_files_are_reported_as_rust_reports_them(tmp_path: Path, content: str) -> None:
    path = tmp_path / "bad.csv"
    path.write_text(content)
    want = rust_error(path)
    with open(path, newline="") as f, pytest.raises(TrajectoryError) as e:
        for _ in read_trajectory(f, str(path)):
            pass
    assert str(e.value) == want


def test_columns_after_the_19_are_carried_and_not_read(tmp_path: Path) -> None:
    """A retimed trajectory (`sgp retime`'s `binding` column) reads as the 19."""
    path = tmp_path / "retimed.csv"
    path.write_text(HEADER + ",binding\n" + ",".join(["0.5"] * 19) + ",force_limb3_max\n")
    with open(path, newline="") as f:
        (s,) = list(read_trajectory(f, str(path)))
    assert s.t == 0.5 and s.xdd == (0.5,) * 6


def test_error_lines_are_physical_lines(tmp_path: Path) -> None:
    """Blank lines and CRLF line ends count as lines. (The Rust reader names
    the line where it began to look for the record, one or more lines early
    after a blank line or a CRLF: a known difference.)"""
    bad = ",".join(["0"] * 5 + ["abc"] + ["0"] * 13)
    zeros = ",".join(["0"] * 19)
    for text, line in (
        (HEADER + "\n\n\n" + bad + "\n", 4),
        (HEADER + "\n" + zeros + "\n\n" + bad + "\n", 4),
        (HEADER + "\r\n" + zeros + "\r\n" + bad + "\r\n", 3),
    ):
        path = tmp_path / "lines.csv"
        path.write_bytes(text.encode())
        with open(path, newline="") as f, pytest.raises(TrajectoryError, match=f"lines.csv:{line}: field `phi_y`"):
            list(read_trajectory(f, str(path)))


def test_reference_files_read_as_written() -> None:
    with open(DATA / "case3.csv", newline="") as f:
        samples = list(read_trajectory(f, "case3.csv"))
    assert len(samples) == 201
    assert len(samples[0].x) == len(samples[0].xd) == len(samples[0].xdd) == 6


def test_solution_rows() -> None:
    row = format_solution_row(0.5, _wire.Status.OK, [1.0] * 6, [0.0] * 18)
    assert row.count(",") == 25 and row.endswith(",ok\n")
    row = format_solution_row(0.5, _wire.Status.OUT_OF_STROKE)
    assert row == "0.5" + "," * 24 + ",out_of_stroke\n"
    with pytest.raises(ValueError):
        format_solution_row(0.5, _wire.Status.OK, [1.0] * 5, [0.0] * 18)


def test_case_samples_are_rust_case_samples(tmp_path: Path) -> None:
    """The Python Table-1 formulas, written as a trajectory CSV and solved
    offline, give the same output as `sgp solve --case N`: same samples, bit
    for bit."""
    from sgp.csvio import write_trajectory

    for n in range(1, 8):
        path = tmp_path / f"case{n}.csv"
        buf = io.StringIO()
        write_trajectory(buf, Case(n).samples(201))
        path.write_text(buf.getvalue())
        from_file = run_sgp("solve", "--trajectory", str(path))
        built_in = run_sgp("solve", "--case", str(n))
        assert from_file.returncode == built_in.returncode == 0, from_file.stderr.decode()
        assert from_file.stdout == built_in.stdout, f"case {n}"



def test_a_solution_row_needs_six_forces_and_eighteen_lambdas() -> None:
    ok = _wire.Status.OK
    for tau, lam in (([0.0] * 6, [0.0] * 17), ([0.0] * 5, [0.0] * 18)):
        with pytest.raises(ValueError, match="need 6 tau and 18 lambda values"):
            format_solution_row(0.0, ok, tau, lam)


def test_a_batch_summary_lists_the_failures_only() -> None:
    from sgp.batch import BatchSummary, solve_samples

    s = BatchSummary(samples=4, wall_s=2.0)
    s.statuses[_wire.Status.OK] = 3
    s.statuses[_wire.Status.NON_FINITE_INPUT] = 1
    lines = str(s).splitlines()
    assert lines[0] == "samples: 4 (3 ok, 1 failed)"
    assert lines[1:] == ["  non_finite_input: 1", "wall time: 2.000 s (2 samples/s)"]
    # More requests in flight than the wire allows, or none: refused before anything is sent.
    for depth in (0, _wire.MAX_IN_FLIGHT + 1):
        with pytest.raises(ValueError, match=f"depth must be in 1..{_wire.MAX_IN_FLIGHT}"):
            solve_samples(None, [], io.StringIO(), depth=depth)  # type: ignore[arg-type]
