#!/usr/bin/env bash
# The Zenoh bridge's round trip against its baselines, RUNS times on this
# machine (a benchmark, not a test: it asserts nothing about the numbers):
# `sgp bench --zenoh --spawn-bridge --spawn-daemon` per run, each with the
# local iceoryx2 round trip and a raw Zenoh get/reply echo in the same run
# (docs/remote.md, "Measured"), windows of 1 and 32 samples, loopback only.
# Usage: scripts/zenoh-bench-report.sh   (RUNS=3 REQUESTS=5000 BLOCKS=5
#        WAIT=hybrid SPIN_US=50, DAEMON_WAIT=spin for a spinning daemon behind
#        the bridges, SKIP_BUILD=1 to use target/release as it is)
set -euo pipefail
cd "$(dirname "$0")/.."
. scripts/release-build.sh
release_build --bins
runs=${RUNS:-3}
requests=${REQUESTS:-5000}
blocks=${BLOCKS:-5}
wait=${WAIT:-hybrid}
spin=${SPIN_US:-50}
daemon_wait=${DAEMON_WAIT:-$wait}
root=$(mktemp -d /tmp/sgp-zenoh-bench.XXXXXX)
trap 'rm -rf "$root"' EXIT
export SGP_IOX2_ROOT="$root/iox2"
mkdir -p "$SGP_IOX2_ROOT"
for run in $(seq "$runs"); do
  # A free loopback port for the bridge of this run.
  port=$(python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')
  echo "== run $run of $runs ($(date -u +%H:%M:%S), load $(cut -d' ' -f1-3 /proc/loadavg)): --wait $wait --spin-us $spin --daemon-wait $daemon_wait"
  target/release/sgp bench --zenoh "tcp/127.0.0.1:$port" --spawn-bridge --spawn-daemon \
    --requests "$requests" --blocks "$blocks" --wait "$wait" --spin-us "$spin" --daemon-wait "$daemon_wait" 2>&1 | grep -v '^round'
done
