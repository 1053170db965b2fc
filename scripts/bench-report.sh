#!/usr/bin/env bash
# Runs the criterion benchmarks of the compute (per sample, the paper's seven
# cases: sgp-core's solvers -- inverse kinematics, the substructure solve, the
# dense 24x24 route, forward kinematics warm, forward dynamics, the window
# solver per sample -- and sgp-ipc's request handler) and prints the medians
# and the dense/substructure ratio, all measured in the same run.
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
def median(fn, case):
    p = root / fn / str(case) / "new" / "estimates.json"
    return json.loads(p.read_text())["median"]["point_estimate"] / per.get(fn, 1)
fns = ["ik", "substructure", "dense", "fk_warm", "fd", "window32", "handler"]
print("median time per sample (ns), criterion, this machine:")
print("case " + "".join(f"{f:>14}" for f in fns) + "   dense/substructure")
ratios = []
for case in range(1, 8):
    m = {f: median(f, case) for f in fns}
    ratios.append(m["dense"] / m["substructure"])
    print(f"{case:>4} " + "".join(f"{m[f]:14.1f}" for f in fns) + f"   {ratios[-1]:8.1f}x")
allm = {f: statistics.median(median(f, c) for c in range(1, 8)) for f in fns}
print("all  " + "".join(f"{allm[f]:14.1f}" for f in fns) + f"   {statistics.median(ratios):8.1f}x (median of the cases)")
PY
