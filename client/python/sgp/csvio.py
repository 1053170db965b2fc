"""The CSV formats of ``sgp solve``: trajectory input, solution output.

- Input: the reference trajectory format, header
  ``t,x,y,z,phi_x,phi_y,phi_z,vx,vy,vz,dphi_x,dphi_y,dphi_z,ax,ay,az,ddphi_x,ddphi_y,ddphi_z``,
  read row by row (:func:`read_trajectory` is a generator), with the same
  rules and error messages as the Rust reader (``shared/core/src/trajectory.rs``).
- Output: ``t,tau1..tau6,fx1,fy1,fz1,...,fz6,status``, byte for byte what
  ``sgp solve`` writes (``shared/core/src/output.rs``): numbers as Rust's ``{:?}``
  prints an ``f64`` (:func:`format_f64`), a failed sample with empty number
  fields and its status name.
"""

from __future__ import annotations

import csv
import math
import re
from typing import IO, Iterator, Sequence

from ._wire import Status
from .errors import TrajectoryError
from .trajectory import Sample

#: The trajectory CSV header (reference format).
TRAJECTORY_HEADER: tuple[str, ...] = (
    "t", "x", "y", "z", "phi_x", "phi_y", "phi_z",
    "vx", "vy", "vz", "dphi_x", "dphi_y", "dphi_z",
    "ax", "ay", "az", "ddphi_x", "ddphi_y", "ddphi_z",
)

#: Limbs of a Stewart-Gough platform.
LIMBS = 6


def solution_header() -> list[str]:
    """The output header fields, in order."""
    h = ["t"] + [f"tau{i}" for i in range(1, LIMBS + 1)]
    for i in range(1, LIMBS + 1):
        h += [f"fx{i}", f"fy{i}", f"fz{i}"]
    return h + ["status"]


SOLUTION_HEADER_LINE = ",".join(solution_header()) + "\n"
_FAILED_NUMBERS = "," * (4 * LIMBS)


# Only a double with at most this many fractional bits can lie exactly
# halfway between two shortest decimal candidates (its exact expansion must
# have at most 18 significant digits; 26 fractional bits already give 19).
_TIE_MAX_DEN = 1 << 26


def _shortest(v: float) -> tuple[int, int]:
    """The shortest round-trip digits of ``|v| > 0`` as Rust chooses them:
    ``(D, x)`` with ``|v| ~ D * 10**x``, D without trailing zeros.

    Python's ``repr`` and Rust's ``{:?}`` both pick the shortest digits that
    read back to ``v``, and among those the closest; on an exact tie Python
    rounds half to even and Rust rounds up (in magnitude): 1000000000000000.25
    is ``...0.2`` in Python and ``...0.3`` in Rust.
    """
    mantissa, _, exp = repr(abs(v)).partition("e")
    int_part, _, frac = mantissa.partition(".")
    d = int(int_part + frac)
    x = (int(exp) if exp else 0) - len(frac)
    while d % 10 == 0:
        d //= 10
        x += 1
    num, den = abs(v).as_integer_ratio()
    if den <= _TIE_MAX_DEN:
        k = den.bit_length() - 1  # |v| = num / 2**k = num * 5**k * 10**-k exactly
        m = min(-k, x)
        exact = num * 5**k * 10 ** (-k - m)
        unit = 10 ** (x - m)
        if 2 * (exact - d * unit) == unit and float(f"{d + 1}e{x}") == abs(v):
            d += 1
            while d % 10 == 0:
                d //= 10
                x += 1
    return d, x


def format_f64(v: float) -> str:
    """``v`` as Rust's ``format!("{v:?}")`` writes an ``f64``.

    Shortest digits that read back to the same bits (ties rounded up, see
    :func:`_shortest`); exponent form exactly when ``0 < |v| < 1e-4`` or
    ``|v| >= 1e16``, written ``1e-7``, ``1.5e16`` (no ``+``, no leading
    zeros); else decimal with at least one fractional digit (``7.0``);
    ``NaN``, ``inf``, ``-inf``, ``-0.0``.
    """
    if v != v:
        return "NaN"
    if v in (math.inf, -math.inf):
        return "inf" if v > 0 else "-inf"
    sign = "-" if math.copysign(1.0, v) < 0 else ""
    a = abs(v)
    if a == 0.0:
        return sign + "0.0"
    d, x = _shortest(v)
    digits = str(d)
    point = len(digits) + x  # |v| = 0.digits * 10**point
    if a < 1e-4 or a >= 1e16:
        rest = "." + digits[1:] if len(digits) > 1 else ""
        return f"{sign}{digits[0]}{rest}e{point - 1}"
    if point <= 0:
        return f"{sign}0.{'0' * -point}{digits}"
    if point >= len(digits):
        return f"{sign}{digits}{'0' * (point - len(digits))}.0"
    return f"{sign}{digits[:point]}.{digits[point:]}"


def write_solution_header(out: IO[str]) -> None:
    """Writes the output header line."""
    out.write(SOLUTION_HEADER_LINE)


def format_solution_row(
    t: float, status: Status, tau: Sequence[float] = (), lam: Sequence[float] = ()
) -> str:
    """One output line: the sample time, then tau and lambda when ``status``
    is ok, else empty number fields; the status name last."""
    if status == Status.OK:
        if len(tau) != LIMBS or len(lam) != 3 * LIMBS:
            raise ValueError(f"need 6 tau and 18 lambda values, got {len(tau)} and {len(lam)}")
        numbers = ",".join(map(format_f64, (*tau, *lam)))
        return f"{format_f64(t)},{numbers},ok\n"
    return f"{format_f64(t)}{_FAILED_NUMBERS},{status.label}\n"


# What Rust's `str::parse::<f64>` accepts: decimal numbers with an optional
# sign and exponent, `inf`, `infinity`, `nan` (any case). Python's float()
# also takes `1_000` and non-ASCII digits: those are refused here, as in Rust.
_RUST_F64 = re.compile(
    r"[+-]?(?:(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][+-]?[0-9]+)?|inf|infinity|nan)",
    re.IGNORECASE | re.ASCII,
)


def parse_f64(text: str) -> float | None:
    """``text`` as Rust's ``parse::<f64>`` reads it, or None when Rust refuses it."""
    if _RUST_F64.fullmatch(text) is None:
        return None
    return float(text)


def read_trajectory(f: IO[str], origin: str) -> Iterator[Sample]:
    """Reads a trajectory CSV in the reference format, one sample at a time.

    ``origin`` names the file in errors. Fields are trimmed, blank lines
    skipped; ``nan`` and ``inf`` are read as such (the daemon gives those
    samples a status). Raises :class:`TrajectoryError` naming file, line and
    field, at the row where the problem is (rows before it were yielded).
    """
    reader = csv.reader(f, strict=True)
    try:
        header = next(reader, None)
        if header is None:
            raise TrajectoryError(
                f"{origin}:1: empty file: expected the header `{','.join(TRAJECTORY_HEADER)}`"
            )
        header = [h.strip() for h in header]
        for i, expected in enumerate(TRAJECTORY_HEADER):
            found = header[i] if i < len(header) else ""
            if found != expected:
                raise TrajectoryError(
                    f"{origin}:1: column {i + 1} is `{found}`, expected `{expected}` "
                    f"(header must be `{','.join(TRAJECTORY_HEADER)}`)"
                )
        # Columns after the 19 (`sgp retime`'s `binding`, `sgp cue`'s extras)
        # are carried by every row and not read, as by the Rust reader.
        width = len(header)
        any_sample = False
        for record in reader:
            line = reader.line_num
            fields = [r.strip() for r in record]
            if not fields or fields == [""]:
                continue  # blank line
            if len(fields) != width:
                raise TrajectoryError(f"{origin}:{line}: expected {width} fields (as the header), found {len(fields)}")
            row: list[float] = []
            for name, text in zip(TRAJECTORY_HEADER, fields):
                v = parse_f64(text)
                if v is None:
                    raise TrajectoryError(
                        f"{origin}:{line}: field `{name}` = `{text[:40]}` is not a number"
                    )
                row.append(v)
            any_sample = True
            yield Sample(row[0], tuple(row[1:7]), tuple(row[7:13]), tuple(row[13:19]))
    except csv.Error as e:
        raise TrajectoryError(f"{origin}:{reader.line_num}: malformed CSV: {e}") from e
    if not any_sample:
        raise TrajectoryError(f"{origin}: no samples after the header")


def write_trajectory(out: IO[str], samples: Sequence[Sample]) -> None:
    """Writes samples as a trajectory CSV (full precision, Rust's number format)."""
    out.write(",".join(TRAJECTORY_HEADER) + "\n")
    for s in samples:
        out.write(",".join(map(format_f64, (s.t, *s.x, *s.xd, *s.xdd))) + "\n")
