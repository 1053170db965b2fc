"""The reference data (tests/data, copied from shared/reference) as numpy
arrays, every number read by Python's float() (correctly rounded, as Rust's
reader), and the CSV output of the real ``sgp`` binary parsed the same way."""

from __future__ import annotations

import csv
import io
from pathlib import Path

import numpy as np

import sgp

from .conftest import DATA

#: The reference cases and their platforms (shared/core/tests/common: CASES).
CASES = [("case1", "tsai2000"), ("case2", "tsai2000"), ("case3", "tsai2000"), ("case4", "tsai2000"),
         ("case5", "tsai2000"), ("case6", "tsai2000"), ("case7", "tsai2000"), ("p1", "desk6"),
         ("p2", "desk6"), ("static", "tsai2000")]


def platform(name: str) -> sgp.Platform:
    """A platform of tests/data (tsai2000, desk6, desk6_limits, ...)."""
    return sgp.Platform.from_toml(DATA / f"{name}.toml")


def read_table(text: str) -> tuple[list[str], list[list[str]]]:
    rows = list(csv.reader(io.StringIO(text)))
    return rows[0], rows[1:]


def table(path: Path) -> tuple[list[str], np.ndarray]:
    """A numeric CSV: (header, rows as a float64 array)."""
    header, rows = read_table(path.read_text())
    return header, np.array([[float(v) for v in r] for r in rows], dtype=np.float64)


def columns(header: list[str], rows: np.ndarray, names: list[str]) -> np.ndarray:
    return rows[:, [header.index(n) for n in names]]


def trajectory(case: str) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """t (N,), x, xd, xdd (N, 6) of a reference trajectory."""
    _, rows = table(DATA / f"{case}.csv")
    return rows[:, 0], rows[:, 1:7], rows[:, 7:13], rows[:, 13:19]


def numbers(fields: list[str]) -> np.ndarray:
    """Output fields as floats; an empty field (a failed row) as NaN."""
    return np.array([float(v) if v else np.nan for v in fields], dtype=np.float64)


def write_trajectory(path: Path, t: np.ndarray, x: np.ndarray, xd: np.ndarray, xdd: np.ndarray) -> None:
    """A trajectory CSV, every number as its shortest round-trip text (repr)."""
    header = "t,x,y,z,phi_x,phi_y,phi_z,vx,vy,vz,dphi_x,dphi_y,dphi_z,ax,ay,az,ddphi_x,ddphi_y,ddphi_z"
    lines = [header]
    for i in range(len(t)):
        values = [t[i], *x[i], *xd[i], *xdd[i]]
        lines.append(",".join(repr(float(v)) for v in values))
    path.write_text("\n".join(lines) + "\n")
