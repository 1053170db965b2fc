#!/usr/bin/env bash
# Runs the criterion benchmarks of the compute (per sample, the paper's seven
# cases: sgp-core's solvers -- inverse kinematics, the substructure solve, the
# dense 24x24 route, forward kinematics warm, forward dynamics, the window
# solver per sample -- and sgp-ipc's request handler) and prints the medians
# and the dense/substructure ratio, all measured in the same run; then the
# host's speed by the dense route (unchanged code) and the medians scaled to
# the quietest run on record.
# Usage: scripts/bench-report.sh [--no-run]   (--no-run: report the last run)
set -euo pipefail
cd "$(dirname "$0")/.."
if [ "${1:-}" != "--no-run" ]; then
  cargo bench -p sgp-core --bench solvers >&2
  cargo bench -p sgp-ipc --bench handler >&2
fi
python3 - <<'PY'
import json, pathlib, statistics
root = pathlib.Path("target/criterion/per_sample")
# Samples per iteration (window32: one window of 32).
per = {"window32": 32}
fns = ["ik", "substructure", "dense", "fk_warm", "fd", "window32", "handler"]
# Each benchmark's crate, for the command that gives a missing one.
bench = {f: "-p sgp-core --bench solvers" for f in fns}
bench["handler"] = "-p sgp-ipc --bench handler"
missing = sorted({f for f in fns for c in range(1, 8)
                  if not (root / f / str(c) / "new" / "estimates.json").is_file()}, key=fns.index)
if missing:
    # --no-run after a run with a filter: say what is missing and how to get
    # it, rather than a traceback.
    raise SystemExit("bench-report: no criterion results for " + ", ".join(missing)
                     + " in " + str(root) + " (run: " + "; ".join(
                         f"cargo bench {b} -- '^per_sample/({'|'.join(f for f in missing if bench[f] == b)})/'"
                         for b in dict.fromkeys(bench[f] for f in missing)) + ")")
def median(fn, case):
    p = root / fn / str(case) / "new" / "estimates.json"
    return json.loads(p.read_text())["median"]["point_estimate"] / per.get(fn, 1)
print("median time per sample (ns), criterion, this machine:")
print("case " + "".join(f"{f:>14}" for f in fns) + "   dense/substructure")
ratios = []
for case in range(1, 8):
    m = {f: median(f, case) for f in fns}
    ratios.append(m["dense"] / m["substructure"])
    print(f"{case:>4} " + "".join(f"{m[f]:14.1f}" for f in fns) + f"   {ratios[-1]:8.1f}x")
allm = {f: statistics.median(median(f, c) for c in range(1, 8)) for f in fns}
print("all  " + "".join(f"{allm[f]:14.1f}" for f in fns) + f"   {statistics.median(ratios):8.1f}x (median of the cases)")
# The host's speed, by code that has not changed: the dense route (nalgebra
# 0.35's LU of the 24x24 system, dense.rs as on 2026-12-15). A shared host's
# speed moves by 1.5 - 2x from day to day; the figures scaled to the
# quietest run on record say what this build would take on that host.
QUIET_DENSE = 10479.0  # ns, median of the cases, 2026-12-15 (docs/performance.md)
f = QUIET_DENSE / allm["dense"]
print(f"host speed: the dense route took {allm['dense']:.0f} ns, {QUIET_DENSE:.0f} on 2026-12-15 (x{1 / f:.2f});"
      " scaled to that host: " + ", ".join(f"{k} {allm[k] * f:.0f}" for k in ["substructure", "fk_warm", "fd", "handler"]) + " ns")
PY
