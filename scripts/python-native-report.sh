#!/usr/bin/env bash
# The in-process solver's speed report (issue 23's goals): sgp.inverse on N
# samples (default 1,000,000; case 1 repeated) against the Rust window
# solver on the same samples (client/python/examples/window_rate.rs), on one
# thread and two; the cost of one call at N = 1; and the daemon client from
# Python (sgp.Client.call_window, windows of 64, one at a time and 8 in
# flight) against a release sgpd on the same N, whose answers are checked
# equal to sgp.inverse's. One run, the contenders alternating round by
# round (client/python/bench_native.py); figures also in
# target/python-native-report.json.
# Usage: scripts/python-native-report.sh [--n N] [--rounds R] [--repeat K] [--calls C]
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release -p sgpd --bins >&2
cargo build --release -p sgp-python --example window_rate >&2
client/python/run-tests.sh --setup-only
echo "host: $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2- | sed 's/^ //'); load average $(cut -d' ' -f1-3 /proc/loadavg); $(date -u '+%Y-%m-%d %H:%M UTC')"
exec client/python/.venv/bin/python client/python/bench_native.py --trajectory tests/data/case1.csv \
    --rust target/release/examples/window_rate --sgpd target/release/sgpd \
    --json "${CARGO_TARGET_DIR:-target}/python-native-report.json" "$@"
