#!/usr/bin/env bash
# Runs the window benchmark (sgp-core's `window` bench: W single solves
# against one solve_window of the same W samples of case 1, default and
# portable builds, all in the same run) and prints the median time per
# sample of each and the ratios single/window.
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
    return json.loads(p.read_text())["median"]["point_estimate"] / w
print("median time per sample (ns), case 1 (tsai2000), criterion, one run:")
print(f"{'W':>4} {'single':>9} {'window':>9} {'portable':>9}   single/window  single/portable")
for w in (1, 8, 32, 64):
    s, win, port = median("single", w), median("window", w), median("portable", w)
    print(f"{w:>4} {s:9.1f} {win:9.1f} {port:9.1f}   {s / win:12.2f}x {s / port:15.2f}x")
PY
