#!/usr/bin/env bash
# `sgp retime`'s speed against toppra on the same problem, in one run:
# criterion's medians of sgp_core::retime on 1,000 grid points with a force
# and a speed limit (case 1, tsai2000, 40 N and 1 m/s; p1, desk6 with its
# [limits]), and toppra 0.6.10 (seidel LP solver, interpolation scheme) on
# case 1 with exactly sgp's coefficients (written by the example
# retime_coefficients), so that only toppra's own passes are timed. Also the
# workspace's bytes at N = 1,000.
# Usage: scripts/retime-report.sh        (REPEAT=N toppra runs, default 10)
# Report: target/retime-report/report.md
set -euo pipefail
cd "$(dirname "$0")/.."
out=target/retime-report
mkdir -p "$out"
repeat="${REPEAT:-10}"

cargo build --release -p sgp-cli --bin sgp
cargo build --release -p sgp-core --example retime_coefficients
cargo bench -p sgp-core --bench retime -- --noplot >"$out/criterion.txt" 2>&1
median_us() { python3 -c "import json,sys; print(round(json.load(open(sys.argv[1]))['median']['point_estimate'] / 1e3, 1))" "$1"; }
crit=target/criterion/retime

# toppra in a virtual environment of its own (PyPI).
venv="$out/venv"
[ -x "$venv/bin/python" ] || python3 -m venv "$venv"
"$venv/bin/python" -c "import toppra" 2>/dev/null || "$venv/bin/python" -m pip install --quiet "toppra==0.6.10"
target/release/examples/retime_coefficients 1 1000 >"$out/case1_coefficients.csv"
"$venv/bin/python" scripts/retime_toppra_time.py "$out/case1_coefficients.csv" 40 1 "$repeat" >"$out/toppra.txt"
toppra_us=$(sed -n 's/^toppra median \([0-9]*\) us.*/\1/p' "$out/toppra.txt")
toppra_duration=$(sed -n 's/.*duration \([0-9.]*\) s.*/\1/p' "$out/toppra.txt")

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
    echo "# sgp retime against toppra ($(date -u +%Y-%m-%d), $(nproc) cores, load $(cut -d' ' -f1 /proc/loadavg))"
    echo
    echo "Case 1 (tsai2000), 1,000 grid points, |tau_i| <= 40 N, |d_i'| <= 1 m/s; medians."
    echo
    echo "| what | time (us) |"
    echo "|---|---|"
    echo "| sgp: TOPP-RA passes alone (\`parameterize\`) | $sgp_param |"
    echo "| sgp: coefficients (3,000 inverse solves) + passes | $sgp_coef |"
    echo "| sgp: the whole \`retime\` (sampled at 1 ms, every sample solved and checked, tightened where needed) | $sgp_full |"
    echo "| toppra: its passes alone, on sgp's coefficients | $toppra_us |"
    echo
    echo "- toppra's passes / sgp's coefficients + passes: $(ratio "$toppra_us" "$sgp_coef")x; / sgp's passes: $(ratio "$toppra_us" "$sgp_param")x; / sgp's whole retime: $(ratio "$toppra_us" "$sgp_full")x"
    echo "- durations: sgp $sgp_duration s (after the check), toppra $toppra_duration s"
    echo "- p1 (desk6, its [limits]): coefficients + passes $p1_coef us, whole retime $p1_full us"
    echo "- RetimeWorkspace at N = 1,000: $bytes bytes of grid arrays (O(N)) beside one window-solver workspace"
} | tee "$out/report.md"
