#!/usr/bin/env bash
# The motion-cueing report: every built-in maneuver, both algorithms
# (classical at its fitted gain, sgp at gain 1), on both reference platforms
# with limits (tests/data/{tsai2000,desk6}_limits.toml, the stroke and
# [limits] made up for the limits tests, with a [home] added here at the
# neutral pose the cueing tests use). Each output is checked by `sgp solve`
# of it (the zero-violations column counts samples that fail or break a
# limit there). Prints one Markdown table per platform and the mean RMSE.
# Usage: scripts/cueing-report.sh [RATE_HZ]   (default 100)
set -euo pipefail
cd "$(dirname "$0")/.."
rate="${1:-100}"
# The dev profile (opt-level 1) is fast enough, and the one tests build.
cargo build --bin sgp >&2
sgp="${CARGO_TARGET_DIR:-target}/debug/sgp"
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
    for alg in classical sgp; do
      extra=()
      [ "$alg" = classical ] && extra=(--fit-gain)
      base="$dir/$name-$m-$alg"
      "$sgp" cue --platform "$dir/$name.toml" --maneuver "$m" --rate "$rate" --algorithm "$alg" "${extra[@]}" \
        --out "$base.csv" --metrics "$base.json" 2>"$base.log"
      # Zero violations, checked by `sgp solve` of the output as it is.
      "$sgp" solve --platform "$dir/$name.toml" --trajectory "$base.csv" --out "$base.solve.csv" 2>>"$base.log" || true
    done
  done
done

python3 - "$dir" "$rate" "${maneuvers[@]}" <<'PY'
import csv, json, math, pathlib, sys
d = pathlib.Path(sys.argv[1]); rate = sys.argv[2]; maneuvers = sys.argv[3:]
def violations(path):
    n = 0
    with open(path) as f:
        for row in csv.DictReader(f):
            n += row["status"] != "ok" or bool(row.get("limit", ""))
    return n
def fmt(v, p=3):
    return "-" if v is None or (isinstance(v, float) and math.isnan(v)) else f"{v:.{p}f}"
print(f"Motion cueing, {rate} Hz; classical at its fitted gain (`--fit-gain`), sgp at gain 1.")
print("RMSE: specific force at the head over x and y (m/s^2); corr: its correlation; yaw: yaw-rate RMSE (rad/s);")
print("lag: phase lag of f_d behind f (deg) at 0.5 / 1 Hz; viol: samples `sgp solve` of the output flags.\n")
for name in ("tsai2000", "desk6"):
    print(f"### {name}\n")
    print("| maneuver | classical gain | RMSE classical | RMSE sgp | change | corr classical | corr sgp | yaw classical | yaw sgp | lag classical | lag sgp | viol classical | viol sgp |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    changes = []
    for m in maneuvers:
        c = json.loads((d / f"{name}-{m}-classical.json").read_text())
        s = json.loads((d / f"{name}-{m}-sgp.json").read_text())
        vc = violations(d / f"{name}-{m}-classical.solve.csv")
        vs = violations(d / f"{name}-{m}-sgp.solve.csv")
        rc, rs = c["rmse_xy"], s["rmse_xy"]
        ch = None
        if rc and rc > 1e-9:
            ch = 100.0 * (rs / rc - 1.0)
            changes.append(ch)
        lag = lambda j: f"{fmt(j['lag_deg_0_5_hz'], 0)} / {fmt(j['lag_deg_1_hz'], 0)}"
        print(f"| {m} | {fmt(c['gain'])} | {fmt(rc)} | {fmt(rs)} | {fmt(ch, 0)} % | {fmt(c['correlation_xy'])} | {fmt(s['correlation_xy'])} "
              f"| {fmt(c['yaw_rate_rmse'])} | {fmt(s['yaw_rate_rmse'])} | {lag(c)} | {lag(s)} | {vc} | {vs} |")
    mean = sum(changes) / len(changes) if changes else float("nan")
    print(f"\nmean RMSE change sgp vs classical over the maneuvers with a lateral/longitudinal signal: {mean:+.1f} %\n")
PY
