#!/usr/bin/env bash
# The motion-cueing report: every built-in maneuver, both algorithms
# (classical at its fitted gain, sgp at gain 1 causal and with a preview of
# PREVIEW_S seconds of the drive's future), on both reference platforms
# with limits (tests/data/{tsai2000,desk6}_limits.toml, the stroke and
# [limits] made up for the limits tests, with a [home] added here at the
# neutral pose the cueing tests use). Each output is checked by `sgp solve`
# of it (the zero-violations column counts samples that fail or break a
# limit there). Prints one Markdown table per platform and the mean RMSE
# change of each sgp column against the classical.
# Usage: scripts/cueing-report.sh [RATE_HZ [PREVIEW_S]]   (defaults 100 and 4)
#   SGP=path/to/sgp   that binary instead of building this tree's (to compare builds)
set -euo pipefail
cd "$(dirname "$0")/.."
rate="${1:-100}"
preview="${2:-4}"
if [ -n "${SGP:-}" ]; then
  sgp="$SGP"
else
  # The dev profile (opt-level 1) is fast enough, and the one tests build.
  cargo build --bin sgp >&2
  sgp="${CARGO_TARGET_DIR:-target}/debug/sgp"
fi
dir="$(mktemp -d)"
trap 'rm -rf "$dir"' EXIT

# name, neutral pose (limbs near mid-stroke)
platforms=("tsai2000:[-1.5, 0.0, 1.0, 0.0, 0.0, 0.0]" "desk6:[0.0, 0.0, 0.21, 0.0, 0.0, 0.0]")
maneuvers=(braking slalom lane_change acceleration multisine yaw_turn heave_bumps)

for p in "${platforms[@]}"; do
  name="${p%%:*}"
  pose="${p#*:}"
  { cat "tests/data/${name}_limits.toml"; printf '\n[home]\npose = %s\n' "$pose"; } >"$dir/$name.toml"
  for m in "${maneuvers[@]}"; do
    for run in classical sgp preview; do
      case "$run" in
        classical) extra=(--algorithm classical --fit-gain) ;;
        sgp) extra=(--algorithm sgp --preview 0) ;;
        preview) extra=(--algorithm sgp --preview "$preview") ;;
      esac
      base="$dir/$name-$m-$run"
      "$sgp" cue --platform "$dir/$name.toml" --maneuver "$m" --rate "$rate" "${extra[@]}" \
        --out "$base.csv" --metrics "$base.json" 2>"$base.log"
      # Zero violations, checked by `sgp solve` of the output as it is.
      "$sgp" solve --platform "$dir/$name.toml" --trajectory "$base.csv" --out "$base.solve.csv" 2>>"$base.log" || true
    done
  done
done

python3 - "$dir" "$rate" "$preview" "${maneuvers[@]}" <<'PY'
import csv, json, math, pathlib, sys
d = pathlib.Path(sys.argv[1]); rate = sys.argv[2]; preview = sys.argv[3]; maneuvers = sys.argv[4:]
def violations(path):
    n = 0
    with open(path) as f:
        for row in csv.DictReader(f):
            n += row["status"] != "ok" or bool(row.get("limit", ""))
    return n
def fmt(v, p=3):
    return "-" if v is None or (isinstance(v, float) and math.isnan(v)) else f"{v:.{p}f}"
print(f"Motion cueing, {rate} Hz; classical at its fitted gain (`--fit-gain`), sgp at gain 1: causal (`--preview 0`)")
print(f"and with the preview (`--preview {preview}`: the MPC tracks the drive's future over {preview} s).")
print("RMSE: specific force at the head over x and y (m/s^2), change: against the classical; corr: its correlation;")
print("yaw: yaw-rate RMSE (rad/s); lag: phase lag of f_d behind f (deg) at 0.5 / 1 Hz;")
print("viol: samples `sgp solve` of the output flags (classical / sgp / preview).\n")
runs = ("classical", "sgp", "preview")
for name in ("tsai2000", "desk6"):
    print(f"### {name}\n")
    print("| maneuver | classical gain | RMSE classical | RMSE sgp | change | RMSE preview | change | corr classical | corr sgp | corr preview "
          "| yaw classical | yaw sgp | yaw preview | lag classical | lag sgp | lag preview | viol |")
    print("|" + "---|" * 17)
    changes = {"sgp": [], "preview": []}
    for m in maneuvers:
        j = {r: json.loads((d / f"{name}-{m}-{r}.json").read_text()) for r in runs}
        v = [violations(d / f"{name}-{m}-{r}.solve.csv") for r in runs]
        rc = j["classical"]["rmse_xy"]
        ch = {}
        for r in ("sgp", "preview"):
            ch[r] = None
            if rc and rc > 1e-9:
                ch[r] = 100.0 * (j[r]["rmse_xy"] / rc - 1.0)
                changes[r].append(ch[r])
        lag = lambda x: f"{fmt(x['lag_deg_0_5_hz'], 0)} / {fmt(x['lag_deg_1_hz'], 0)}"
        pct = lambda v: "-" if v is None else f"{v:+.0f} %"
        cells = [m, fmt(j["classical"]["gain"]), fmt(rc), fmt(j["sgp"]["rmse_xy"]), pct(ch["sgp"]),
                 fmt(j["preview"]["rmse_xy"]), pct(ch["preview"])]
        cells += [fmt(j[r]["correlation_xy"]) for r in runs] + [fmt(j[r]["yaw_rate_rmse"]) for r in runs]
        cells += [lag(j[r]) for r in runs] + [" / ".join(map(str, v))]
        print("| " + " | ".join(cells) + " |")
    mean = {r: (sum(c) / len(c) if c else float("nan")) for r, c in changes.items()}
    print(f"\nmean RMSE change against the classical over the maneuvers with an x, y signal: "
          f"sgp causal {mean['sgp']:+.1f} %, sgp preview {mean['preview']:+.1f} %\n")
PY
