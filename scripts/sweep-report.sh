#!/usr/bin/env bash
# The design sweep's speed report (issue 24's goals; not in CI): DESIGNS
# designs (default 10,000: base radius x platform radius x platform spacing
# x payload, 10 values each) x the seven cases (201 samples each) + a 21 x 21
# workspace grid per design, run in one process (--serial), on a LocalCluster
# of one worker and of two, ROUNDS times alternating (this VM's speed drifts
# by up to 40 % from minute to minute, so each is the best of its rounds);
# the time per design (compute, without the cluster's start), the scaling
# from 1 to 2 workers, every table checked equal byte for byte; and the
# machine's own ceiling for it: the two halves of the designs evaluated in
# two plain processes, one after the other and at once (no Dask: what two
# CPUs give this workload here); then SAMPLE designs through a plain loop of
# `sgp solve` processes (one per design and case, the motions only: the
# workspace grid is not asked of them), extrapolated per design. The load
# average before and after each run is printed: on a shared machine the
# scaling is a lower bound and needs measuring again on an idle one.
# Writes target/sweep-report/{summary.txt, serial-R/, w1-R/, w2-R/}.
# Usage: [CHUNK=designs per task (250)] scripts/sweep-report.sh [DESIGNS_PER_AXIS (10)] [SAMPLE (20)] [ROUNDS (3)]
set -euo pipefail
cd "$(dirname "$0")/.."
per_axis="${1:-10}"
sample="${2:-20}"
rounds="${3:-3}"
cargo build --release -p sgp-cli >&2
client/python/run-tests.sh --setup-only
py=client/python/.venv/bin/python
sgp=target/release/sgp
out="${CARGO_TARGET_DIR:-target}/sweep-report"
rm -rf "$out"
mkdir -p "$out"
: > "$out/ceiling.json"
cat > "$out/sweep.toml" <<EOF
[base]
platform = "tsai2000"

[design]
base_radius = { from = 1.3, to = 1.7, count = $per_axis }
platform_radius = { from = 0.5, to = 0.7, count = $per_axis }
platform_spacing_deg = { from = 15.0, to = 45.0, count = $per_axis }
payload = { from = 0.0, to = 2.0, count = $per_axis }

[motions]
cases = [1, 2, 3, 4, 5, 6, 7]

[limits]
force_max = 30.0
speed_max = 1.5

[workspace]
x = { from = -2.5, to = -0.5, count = 21 }
y = { from = -1.0, to = 1.0, count = 21 }
z = [1.0]

[run]
chunk = ${CHUNK:-250}
EOF
load() { cut -d' ' -f1-3 /proc/loadavg; }
{
    echo "host: $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2- | sed 's/^ //'); $(date -u '+%Y-%m-%d %H:%M UTC')"
    for round in $(seq "$rounds"); do
        for run in serial w1 w2; do
            case $run in
                serial) opts=(--serial) ;;
                w1) opts=(--workers 1) ;;
                w2) opts=(--workers 2) ;;
            esac
            before="$(load)"
            "$sgp" sweep --config "$out/sweep.toml" --out "$out/$run-$round" --quiet --python "$py" "${opts[@]}" \
                2>"$out/$run-$round.log"
            "$py" - "$out/$run-$round/sweep.json" "$before" "$(load)" "$round" <<'EOF'
import json, sys
i = json.load(open(sys.argv[1]))
compute = i["seconds"] - i["setup_seconds"]
print(f"round {sys.argv[4]}: {i['mode']:6} workers {i['workers']}: {i['designs']} designs in {i['seconds']:.2f} s "
      f"(cluster start {i['setup_seconds']:.2f} s; compute {compute:.2f} s, {1e3 * compute / i['designs']:.3f} ms "
      f"per design); load average before {sys.argv[2]}, after {sys.argv[3]}")
EOF
            cmp "$out/serial-1/designs.csv" "$out/$run-$round/designs.csv"
        done
        "$py" - "$out/sweep.toml" "$round" "$out/ceiling.json" <<'EOF'
import json, subprocess, sys, time
half = ("import sys, sgp.sweep\nfrom sgp.sweep.evaluate import evaluate_chunk\n"
        "cfg = sgp.sweep.load(sys.argv[1]); n = cfg.designs // 2; a = int(sys.argv[2]) * n\n"
        "evaluate_chunk(cfg, a, a + n)")
run = lambda k: subprocess.Popen([sys.executable, "-c", half, sys.argv[1], str(k)])
began = time.perf_counter()
for k in (0, 1):
    assert run(k).wait() == 0
apart = time.perf_counter() - began
began = time.perf_counter()
assert all(p.wait() == 0 for p in [run(0), run(1)])
together = time.perf_counter() - began
with open(sys.argv[3], "a") as f:  # one JSON object per round
    f.write(json.dumps({"apart": apart, "together": together}) + "\n")
print(f"round {sys.argv[2]}: two plain processes, half the designs each: {apart:.2f} {together:.2f} "
      f"(s one after the other, at once)")
EOF
    done
    echo "tables: serial, 1 worker, 2 workers, every round: equal byte for byte"
    "$py" - "$out" "$rounds" <<'EOF'
import json, sys
out, rounds = sys.argv[1], int(sys.argv[2])
best = {}
for k in ("serial", "w1", "w2"):
    runs = [json.load(open(f"{out}/{k}-{r}/sweep.json")) for r in range(1, rounds + 1)]
    best[k] = min(v["seconds"] - v["setup_seconds"] for v in runs)
    print(f"best of {rounds}: {k:6} compute {best[k]:.2f} s, {1e3 * best[k] / runs[0]['designs']:.3f} ms per design")
ceiling = [json.loads(line) for line in open(f"{out}/ceiling.json")]
apart, together = min(c["apart"] for c in ceiling), min(c["together"] for c in ceiling)
scaling = best['w1'] / best['w2']
print(f"scaling 1 -> 2 workers: {scaling:.2f}x (best compute times; goal >= 1.7x); "
      f"2 workers against one process: {best['serial'] / best['w2']:.2f}x")
print(f"this machine's ceiling (two plain processes, best of {rounds}, start-up included): {apart / together:.2f}x; "
      f"Dask's scaling is {100 * scaling / (apart / together):.0f} % of it")
EOF
    # The plain loop: `sgp solve` of every case, one process each, for
    # SAMPLE designs spread over the grid.
    "$py" - "$out" "$sample" "$sgp" <<'EOF'
import os, subprocess, sys, time
import sgp.sweep
from sgp.sweep.designs import Layout, design_spec, design_values, toml_text
out, sample, binary = sys.argv[1], int(sys.argv[2]), sys.argv[3]
cfg = sgp.sweep.load(f"{out}/sweep.toml")
layout = Layout.of(cfg)
picks = [k * cfg.designs // sample for k in range(sample)]
os.makedirs(f"{out}/loop", exist_ok=True)
began = time.perf_counter()
for i in picks:
    path = f"{out}/loop/design{i}.toml"
    with open(path, "w") as f:
        f.write(toml_text(design_spec(cfg, layout, design_values(cfg, i))))
    for case in range(1, 8):
        subprocess.run([binary, "solve", "--platform", path, "--case", str(case), "--out", f"{out}/loop/out.csv"],
                       check=False, capture_output=True)
per = (time.perf_counter() - began) / sample
print(f"plain loop of sgp solve: {sample} designs x 7 processes in {per * sample:.2f} s: {1e3 * per:.1f} ms per "
      f"design (motions only, no workspace grid), extrapolated to {cfg.designs} designs: {per * cfg.designs:.0f} s")
EOF
} | tee "$out/summary.txt"
