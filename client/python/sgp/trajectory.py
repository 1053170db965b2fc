"""Trajectory samples and the paper's seven built-in trajectories (Table 1).

The formulas are those of ``shared/core/src/trajectory.rs`` (``Case::trajectory``),
evaluated in the same order of floating-point operations, so that a case
sampled here is the same, bit for bit, as ``sgp solve --case N`` samples it
(a test compares the two through the daemon).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple, Sequence

#: omega of the paper's Table 1 (rad/s).
CASE_OMEGA = 3.0
#: Duration of each case: one period, t in [0, 2 pi / omega] (s).
CASE_DURATION = 2.0 * math.pi / CASE_OMEGA
#: Samples per case in the reference data (and the default of ``sgp solve``).
CASE_SAMPLES = 201

#: Titles of the seven cases (Table 1).
CASE_TITLES = {
    1: "linear motion",
    2: "rotation about the z0 axis",
    3: "a circle parallel to the plane Oxy",
    4: "a circle parallel to the plane Oxz",
    5: "a circle parallel to the plane Oyz",
    6: "an ellipse",
    7: "a part of a spiral",
}


class Sample(NamedTuple):
    """The desired motion of the platform at one instant.

    ``x`` = (x_P, y_P, z_P in m, phi_x, phi_y, phi_z in rad, A_P = Rz Ry Rx);
    ``xd``, ``xdd``: its first and second time derivatives (the angle entries
    are roll-pitch-yaw rates, not the angular velocity).
    """

    t: float
    x: Sequence[float]
    xd: Sequence[float]
    xdd: Sequence[float]


@dataclass(frozen=True)
class Harmonic:
    """One coordinate: offset + a_sin sin(w t) + a_cos cos(w t) + ramp w t."""

    offset: float
    a_sin: float = 0.0
    a_cos: float = 0.0
    ramp: float = 0.0
    omega: float = 0.0

    def eval(self, t: float) -> tuple[float, float, float]:
        """Value, first and second derivative at time ``t``."""
        w = self.omega
        s, c = math.sin(w * t), math.cos(w * t)
        return (
            self.offset + self.a_sin * s + self.a_cos * c + self.ramp * w * t,
            w * (self.a_sin * c - self.a_cos * s + self.ramp),
            -w * w * (self.a_sin * s + self.a_cos * c),
        )


def _h(offset: float, a_sin: float, a_cos: float, ramp: float) -> Harmonic:
    return Harmonic(offset, a_sin, a_cos, ramp, CASE_OMEGA)


_ZERO = Harmonic(0.0)

_CASES: dict[int, tuple[Harmonic, ...]] = {
    1: (_h(-1.5, 0.2, 0.0, 0.0), _h(0.0, 0.2, 0.0, 0.0), _h(1.0, 0.2, 0.0, 0.0), _ZERO, _ZERO, _ZERO),
    2: (Harmonic(-1.5), Harmonic(0.0), Harmonic(1.0), _ZERO, _ZERO, _h(0.0, 0.35, 0.0, 0.0)),
    3: (_h(-1.5, 0.2, 0.0, 0.0), _h(0.2, 0.0, -0.2, 0.0), Harmonic(1.0), _ZERO, _ZERO, _ZERO),
    4: (_h(-1.5, 0.2, 0.0, 0.0), Harmonic(0.0), _h(0.8, 0.0, 0.2, 0.0), _ZERO, _ZERO, _ZERO),
    5: (Harmonic(-1.5), _h(0.0, 0.2, 0.0, 0.0), _h(0.8, 0.0, 0.2, 0.0), _ZERO, _ZERO, _ZERO),
    6: (_h(-1.5, 0.2, 0.0, 0.0), _h(0.2, 0.0, -0.2, 0.0), _h(0.8, 0.0, 0.2, 0.0), _ZERO, _ZERO, _ZERO),
    7: (_h(-1.5, 0.2, 0.0, 0.0), _h(0.2, 0.0, -0.2, 0.0), _h(1.0, 0.0, 0.0, 0.2), _ZERO, _ZERO, _ZERO),
}


class Case:
    """One of the paper's seven trajectories (Table 1), 1-based."""

    def __init__(self, number: int) -> None:
        if number not in _CASES:
            raise ValueError(f"no case {number} (1..7)")
        self.number = number
        self.axes = _CASES[number]

    @property
    def title(self) -> str:
        """Its title in Table 1."""
        return CASE_TITLES[self.number]

    def sample(self, t: float) -> Sample:
        """The sample at time ``t`` (s)."""
        values = [h.eval(t) for h in self.axes]
        return Sample(
            t,
            tuple(v[0] for v in values),
            tuple(v[1] for v in values),
            tuple(v[2] for v in values),
        )

    def samples(self, n: int = CASE_SAMPLES) -> list[Sample]:
        """``n`` samples evenly spaced over [0, 2 pi / omega], both ends included."""
        if n < 1:
            raise ValueError(f"need at least one sample, got {n}")
        step = CASE_DURATION / (n - 1) if n > 1 else 0.0
        return [self.sample(k * step) for k in range(n)]

    def __repr__(self) -> str:
        return f"Case({self.number})"
