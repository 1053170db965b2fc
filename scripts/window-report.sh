#!/usr/bin/env bash
# Runs the window benchmark (sgp-core's `window` bench: W single solves
# against one solve_window of the same W samples of case 1, in the same run)
# and prints the median time per sample of both and their ratio.
# Usage: scripts/window-report.sh [--no-run]   (--no-run: report the last run)
set -euo pipefail
cd "$(dirname "$0")/.."
if [ "${1:-}" != "--no-run" ]; then
  cargo bench -p sgp-core --bench window >&2
fi
python3 - <<'PY'
import json, os, pathlib
root = pathlib.Path(os.environ.get("CARGO_TARGET_DIR", "target")) / "criterion" / "window"
def median(fn, w):
    p = root / fn / str(w) / "new" / "estimates.json"
    return json.loads(p.read_text())["median"]["point_estimate"]
print("median time per sample (ns), case 1 (tsai2000), criterion, this machine:")
print(f"{'W':>4} {'single':>10} {'window':>10}   single/window")
for w in (1, 8, 32, 64):
    single, window = median("single", w) / w, median("window", w) / w
    print(f"{w:>4} {single:10.1f} {window:10.1f}   {single / window:8.2f}x")
PY
