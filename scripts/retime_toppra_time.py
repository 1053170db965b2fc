#!/usr/bin/env python3
"""toppra 0.6 on sgp's retime coefficients (a CSV of s, a1..a6, b1..b6, c1..c6, ds1..ds6 from the
example retime_coefficients): the median time of its TOPP-RA passes alone.
Usage: retime_toppra_time.py COEFFICIENTS.csv FORCE_MAX SPEED_MAX REPEAT (scripts/retime-report.sh)."""
import sys, time, statistics
import numpy as np
import toppra, toppra.algorithm, toppra.constraint
from toppra.constants import MAXU, MAXX
from toppra.interpolator import AbstractGeometricPath
rows = np.loadtxt(sys.argv[1], delimiter=",", skiprows=1)
force, speed, repeat = float(sys.argv[2]), float(sys.argv[3]), int(sys.argv[4])
s = rows[:, 0]; a = rows[:, 1:7]; b = rows[:, 7:13]; c = rows[:, 13:19]; ds = rows[:, 19:25]
class P(AbstractGeometricPath):
    def __call__(self, ss, order=0): return np.zeros((np.size(ss), 6))
    @property
    def dof(self): return 6
    @property
    def path_interval(self): return np.array([s[0], s[-1]])
    @property
    def waypoints(self): return None
class C(toppra.constraint.LinearConstraint):
    def __init__(self):
        super().__init__(); self.set_discretization_type(toppra.constraint.DiscretizationType.Interpolation); self.identical = True
    def compute_constraint_params(self, path, gridpoints, *a_, **k):
        n = len(gridpoints); xb = np.zeros((n, 2)); m = np.max(np.abs(ds), axis=1)
        xb[:, 1] = np.where(m > 0, np.minimum(MAXX, speed ** 2 / np.maximum(m, 1e-300) ** 2), MAXX)
        return a, b, c, np.vstack([np.eye(6), -np.eye(6)]), np.full(12, force), np.array([[-MAXU, MAXU]] * n), xb
times = []
for k in range(repeat + 1):
    t0 = time.perf_counter()
    inst = toppra.algorithm.TOPPRA([C()], P(), gridpoints=s, solver_wrapper="seidel")
    _, sd, _, _ = inst.compute_parameterization(0, 0, return_data=True)
    dt = time.perf_counter() - t0
    if k: times.append(dt)
d = float(np.sum(2 * np.diff(s) / (sd[:-1] + sd[1:])))
print(f"toppra median {statistics.median(times)*1e6:.0f} us (min {min(times)*1e6:.0f}), duration {d:.6f} s")
