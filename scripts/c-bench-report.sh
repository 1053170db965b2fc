#!/usr/bin/env bash
# The C API measured against Rust, in one run on this machine (a benchmark,
# not a test: it asserts nothing about the numbers):
# 1. Round trip through sgpd, closed loop, spin: the C client
#    (examples/c/roundtrip.c, sgp_client_call) against the Rust client
#    (client/lib/examples/rust_roundtrip.rs, Client::call_in_place), one
#    inverse-dynamics sample of case 3 per request, the same daemon (on CPU
#    0), the clients in turn on CPU 1, ROUNDS rounds (order swapped each
#    round): medians over the rounds of p50 and p99, and C / Rust.
# 2. In-process: sgp_workspace_solve from C (roundtrip.c --local) against
#    the same handler called from Rust (client/ffi/examples/local_bench.rs),
#    one sample per call, timed in blocks of 1000 calls, on CPU 1, in turn.
# Usage: scripts/c-bench-report.sh   (REQUESTS=100000 ROUNDS=3 BLOCKS=2000)
set -euo pipefail
cd "$(dirname "$0")/.."
requests=${REQUESTS:-100000}
rounds=${ROUNDS:-3}
blocks=${BLOCKS:-2000}

cargo build --release -p sgpd --bins >&2
cargo build --release -p sgp-ffi --lib --example local_bench >&2
cargo build --release -p sgp-client --example rust_roundtrip >&2
target=$(cargo metadata --format-version 1 --no-deps | grep -o '"target_directory":"[^"]*"' | cut -d'"' -f4)/release
cc -std=c11 -O2 -Wall -Wextra -Werror -I client/ffi/include examples/c/roundtrip.c "$target/libsgp.a" \
  -lgcc_s -lutil -lrt -lpthread -lm -ldl -o "$target/c_roundtrip"

cpus=$(nproc)
if [ "$cpus" -ge 2 ]; then daemon_cpu=0; client_cpu=1; else daemon_cpu=0; client_cpu=0; fi
root=$(mktemp -d /tmp/sgp-c-bench.XXXXXX)
log="$root/sgpd.log"
service="sgp-bench/c-$$"
export SGP_IOX2_ROOT="$root/iox2"
mkdir -p "$SGP_IOX2_ROOT"
taskset -c "$daemon_cpu" "$target/sgpd" --service "$service" --wait spin 2>"$log" &
daemon=$!
trap 'kill -INT $daemon 2>/dev/null || true; wait $daemon 2>/dev/null || true; rm -rf "$root"' EXIT
for _ in $(seq 200); do
  grep -q "ready on" "$log" && break
  sleep 0.1
done
grep -q "ready on" "$log" || { cat "$log" >&2; echo "error: sgpd did not start" >&2; exit 1; }

results="$root/results.jsonl"
: >"$results"
run_c() { taskset -c "$client_cpu" "$target/c_roundtrip" --service "$service" --wait spin --requests "$requests" --warmup 5000; }
run_rust() { taskset -c "$client_cpu" "$target/examples/rust_roundtrip" --service "$service" --wait spin --requests "$requests" --warmup 5000; }
for r in $(seq "$rounds"); do
  if [ $((r % 2)) -eq 1 ]; then run_c >>"$results"; run_rust >>"$results"; else run_rust >>"$results"; run_c >>"$results"; fi
done
kill -INT $daemon
wait $daemon 2>/dev/null || true
for r in $(seq "$rounds"); do
  if [ $((r % 2)) -eq 1 ]; then
    taskset -c "$client_cpu" "$target/c_roundtrip" --local --blocks "$blocks" >>"$results"
    taskset -c "$client_cpu" "$target/examples/local_bench" --blocks "$blocks" >>"$results"
  else
    taskset -c "$client_cpu" "$target/examples/local_bench" --blocks "$blocks" >>"$results"
    taskset -c "$client_cpu" "$target/c_roundtrip" --local --blocks "$blocks" >>"$results"
  fi
done

echo "machine: $(nproc) CPUs, $(uname -r); sgpd on CPU $daemon_cpu (spin), clients on CPU $client_cpu; $rounds rounds"
python3 - "$results" "$requests" <<'PY'
import json, statistics, sys
rows = [json.loads(l) for l in open(sys.argv[1]) if l.strip()]
rt = [r for r in rows if r.get("path") != "in-process"]
local = [r for r in rows if r.get("path") == "in-process"]
med = lambda rs, who, key: statistics.median(r[key] for r in rs if r["client"] == who)
print(f"round trip through sgpd, closed loop, spin, {sys.argv[2]} requests per run (us; median over the rounds):")
print(f"{'client':8}" + "".join(f"{k:>10}" for k in ("p50", "p90", "p99", "p99.9", "max")))
for who in ("c", "rust"):
    print(f"{who:8}" + "".join(f"{med(rt, who, k):10.2f}" for k in ("p50", "p90", "p99", "p99.9", "max")))
for k in ("p50", "p99"):
    print(f"C / Rust at {k}: {med(rt, 'c', k) / med(rt, 'rust', k):.3f} (goal <= 1.05)")
print("each run (client p50 p99):", ", ".join(f"{r['client']} {r['p50']:.2f} {r['p99']:.2f}" for r in rt))
print("in-process call, one inverse-dynamics sample (ns per call, blocks of 1000 calls; median over the rounds):")
for who in ("c", "rust"):
    print(f"{who:8} p50 {med(local, who, 'p50_ns'):8.1f}  p99 {med(local, who, 'p99_ns'):8.1f}")
for k in ("p50_ns", "p99_ns"):
    print(f"C / Rust at {k[:3]}: {med(local, 'c', k) / med(local, 'rust', k):.3f} (goal <= 1.05)")
print("each run (client p50 p99):", ", ".join(f"{r['client']} {r['p50_ns']:.1f} {r['p99_ns']:.1f}" for r in local))
PY
