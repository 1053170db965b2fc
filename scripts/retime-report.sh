#!/usr/bin/env bash
# `sgp retime`'s speed against toppra on the same problem, in one run:
# criterion's medians of sgp_core::retime on 1,000 grid points with a force
# and a speed limit (case 1, tsai2000, 40 N and 1 m/s; p1, desk6 with its
# [limits]), and toppra 0.6.10 (seidel LP solver, interpolation scheme) on
# case 1 with the same grid and limits, its constraint's coefficients from
# sgp's inverse solve through a release sgpd (timed twice: with the
# coefficients computed in each call, and cached so that only toppra's own
# passes count). Also the workspace's bytes at N = 1,000.
# Usage: scripts/retime-report.sh        (REPEAT=N toppra calls, default 20)
# Report: target/retime-report/report.md
set -euo pipefail
cd "$(dirname "$0")/.."
out=target/retime-report
mkdir -p "$out"
repeat="${REPEAT:-20}"

cargo build --release --bins
cargo bench -p sgp-core --bench retime -- --noplot >"$out/criterion.txt" 2>&1
median_us() { python3 -c "import json,sys; print(json.load(open(sys.argv[1]))['median']['point_estimate'] / 1e3)" "$1"; }
crit=target/criterion/retime

client/python/run-tests.sh --setup-only 2>/dev/null || true
py=client/python/.venv/bin/python
"$py" -c "import toppra" 2>/dev/null || "$py" -m pip install --quiet "toppra==0.6.10"

service="sgp-retime-report/$$"
log="$out/sgpd.log"
target/release/sgpd --service "$service" --wait spin >"$log" 2>&1 &
daemon=$!
trap 'kill $daemon 2>/dev/null || true' EXIT
for _ in $(seq 1 500); do grep -q "sgpd: ready on" "$log" && break; sleep 0.02; done
grep -q "sgpd: ready on" "$log" || { echo "sgpd did not start:"; cat "$log"; exit 4; }

"$py" - "$service" "$repeat" >"$out/toppra.txt" <<'PY'
import statistics, sys, time
import sgp
from sgp import toppra_compat as tc
service, repeat = sys.argv[1], int(sys.argv[2])
with sgp.Client(service, "spin") as client:
    for cache in (False, True):
        times = []
        inst = tc.toppra_instance(client, 1, 40.0, 1.0, 1000, cache=cache)
        d = tc.duration(inst)  # warm-up (and the cache's fill)
        for _ in range(repeat):
            t0 = time.perf_counter()
            if not cache:
                inst = tc.toppra_instance(client, 1, 40.0, 1.0, 1000)
            d = tc.duration(inst)
            times.append(time.perf_counter() - t0)
        print(f"{'cached' if cache else 'full'} {statistics.median(times) * 1e6:.1f} {d:.6f}")
PY
read -r _ toppra_full_us toppra_duration < <(grep '^full' "$out/toppra.txt")
read -r _ toppra_cached_us _ < <(grep '^cached' "$out/toppra.txt")
sgp_param=$(median_us "$crit/parameterize/case1/new/estimates.json")
sgp_coef=$(median_us "$crit/coefficients_parameterize/case1/new/estimates.json")
sgp_full=$(median_us "$crit/retime_1ms/case1/new/estimates.json")
p1_coef=$(median_us "$crit/coefficients_parameterize/p1/new/estimates.json")
p1_full=$(median_us "$crit/retime_1ms/p1/new/estimates.json")
summary=$(target/release/sgp retime --case 1 --force-max 40 --speed-max 1 --grid 1000 --out /dev/null 2>&1)
bytes=$(echo "$summary" | sed -n 's/.*points (\([0-9]*\) bytes).*/\1/p')
sgp_duration=$(echo "$summary" | sed -n 's/^duration: \([0-9.]*\) s.*/\1/p')
ratio() { python3 -c "import sys; print(f'{float(sys.argv[1]) / float(sys.argv[2]):.1f}')" "$1" "$2"; }
{
    echo "# sgp retime against toppra ($(date -u +%Y-%m-%d), $(nproc) cores)"
    echo
    echo "Case 1 (tsai2000), 1,000 grid points, |tau_i| <= 40 N, |d_i'| <= 1 m/s; medians."
    echo
    echo "| what | time (us) |"
    echo "|---|---|"
    echo "| sgp: TOPP-RA passes alone (\`parameterize\`) | $sgp_param |"
    echo "| sgp: coefficients (3,000 inverse solves) + passes | $sgp_coef |"
    echo "| sgp: the whole \`retime\` (sampled at 1 ms, every sample solved and checked, tightened where needed) | $sgp_full |"
    echo "| toppra: coefficients through sgpd + passes | $toppra_full_us |"
    echo "| toppra: its passes alone (coefficients cached) | $toppra_cached_us |"
    echo
    echo "- toppra (passes alone) / sgp (coefficients + passes): $(ratio "$toppra_cached_us" "$sgp_coef")x; / sgp's whole retime: $(ratio "$toppra_cached_us" "$sgp_full")x"
    echo "- toppra (with coefficients) / sgp (with coefficients): $(ratio "$toppra_full_us" "$sgp_coef")x"
    echo "- durations: sgp $sgp_duration s, toppra $toppra_duration s"
    echo "- p1 (desk6, its [limits]): coefficients + passes $p1_coef us, whole retime $p1_full us"
    echo "- RetimeWorkspace at N = 1,000: $bytes bytes of grid arrays (O(N)) beside one window-solver workspace"
} | tee "$out/report.md"
