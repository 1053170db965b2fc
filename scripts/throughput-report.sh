#!/usr/bin/env bash
# Samples per second through the daemon, closed loop, one client, for
# windows of W = 1, 8, 32, 64 samples per request, in one run: for each W,
# `sgp bench --spawn-daemon --kind K --window W --closed-loop` (its
# `throughput: N samples/s` line and the per-window round-trip percentiles)
# and, beside it, the daemon's own handler on the same windows in the same
# process (its `offline:` line). Writes target/throughput-report/report.md.
#
# Environment: KIND (inverse, forward or fk; default inverse), WINDOWS
#   (default "1 8 32 64"), REQUESTS (per W; default 100000), WAIT (default
#   spin), CPUS (default 0,1: the daemon on the first, the client on the
#   second), SKIP_BUILD=1 to use the binaries as they are.
set -euo pipefail
cd "$(dirname "$0")/.."

KIND=${KIND:-inverse}
WINDOWS=${WINDOWS:-1 8 32 64}
REQUESTS=${REQUESTS:-100000}
WAIT=${WAIT:-spin}
CPUS=${CPUS:-0,1}
OUT=target/throughput-report
SGP=target/release/sgp

. scripts/release-build.sh
release_build --bins
need_binaries target/release
mkdir -p "$OUT"
report="$OUT/report.md"
{
    echo "# Throughput through sgpd: $KIND, closed loop, one client, wait $WAIT, cpus $CPUS"
    echo
    echo "\`sgp bench --spawn-daemon --kind $KIND --window W --closed-loop --wait $WAIT --cpu $CPUS --requests $REQUESTS\`, $(date -u +%Y-%m-%dT%H:%MZ), $(git rev-parse --short HEAD)"
    echo
    echo "| W | samples/s | requests/s | round trip p50 (us) | p90 | p99 | p99.9 | offline samples/s | daemon/offline |"
    echo "|---|---|---|---|---|---|---|---|---|"
} > "$report"
for w in $WINDOWS; do
    echo "== W = $w" >&2
    text=$("$SGP" bench --spawn-daemon --kind "$KIND" --window "$w" --closed-loop --wait "$WAIT" --cpu "$CPUS" \
        --requests "$REQUESTS" --warmup 2000 --hgrm-out "$OUT/w$w" 2>"$OUT/w$w.stderr")
    echo "$text" > "$OUT/w$w.txt"
    row=$(echo "$text" | grep '^daemon round trip')
    read -r p50 p90 p99 p999 _ <<<"$(echo "${row#daemon round trip}" | awk '{print $1, $2, $3, $4}')"
    tp=$(echo "$text" | sed -n 's/^throughput: \([0-9]*\) samples\/s (daemon: \([0-9]*\) requests\/s.*/\1 \2/p')
    off=$(echo "$text" | sed -n 's/^offline: \([0-9]*\) samples\/s.*daemon\/offline \([0-9.]*\)$/\1 \2/p')
    read -r sps rps <<<"$tp"
    read -r osps ratio <<<"$off"
    echo "| $w | $sps | $rps | $p50 | $p90 | $p99 | $p999 | $osps | $ratio |" >> "$report"
done
cat "$report"
