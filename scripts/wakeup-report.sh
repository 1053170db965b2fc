#!/usr/bin/env bash
# The wake-up tail, before and after a change, in one run: the daemon/raw
# round-trip ratios (p50, p99) of `sgp bench --spawn-daemon --raw` in hybrid
# and event mode, RUNS times, alternating the two builds run by run so that
# both see the same machine. Raw is `sgpd --echo` of the same build (the
# same server loop answering zeros).
#
# Usage: scripts/wakeup-report.sh BEFORE_DIR [AFTER_DIR]
#   BEFORE_DIR, AFTER_DIR: directories holding an `sgp` and an `sgpd`
#   (AFTER_DIR default: target/release, built unless SKIP_BUILD=1).
# Environment: RUNS (default 6), REQUESTS (per target and run; default
#   100000), WAITS (default "hybrid event"), CPUS (default 0,1), BLOCKS
#   (blocks per target, daemon and raw alternating; default 100: short
#   blocks, about 25 ms each in hybrid mode, so that a burst of the host's
#   noise falls on both targets rather than on one target's block).
# Writes target/wakeup-report/report.md: per run the two round trips, their
# ratios and the daemon's own service time (p50, p99; a run whose daemon
# process is slow as a whole shows there), and each run's whole output.
set -euo pipefail
cd "$(dirname "$0")/.."

BEFORE=${1:?usage: $0 BEFORE_DIR [AFTER_DIR]}
AFTER=${2:-target/release}
RUNS=${RUNS:-6}
REQUESTS=${REQUESTS:-100000}
WAITS=${WAITS:-hybrid event}
CPUS=${CPUS:-0,1}
BLOCKS=${BLOCKS:-100}
OUT=target/wakeup-report

. scripts/release-build.sh
[ "$AFTER" != target/release ] || release_build --bins
need_binaries "$BEFORE" "$AFTER"
mkdir -p "$OUT"
report="$OUT/report.md"
{
    echo "# Wake-ups: daemon/raw round-trip ratios, before ($BEFORE) and after ($AFTER)"
    echo
    echo "\`sgp bench --spawn-daemon --closed-loop --raw --wait W --cpu $CPUS --requests $REQUESTS --blocks $BLOCKS\`, $(date -u +%Y-%m-%dT%H:%MZ)"
    echo
    echo "| wait | run | build | daemon p50 (us) | daemon p99 | raw p50 | raw p99 | ratio p50 | ratio p99 | service p50 | service p99 |"
    echo "|---|---|---|---|---|---|---|---|---|---|---|"
} > "$report"
for run in $(seq 1 "$RUNS"); do
    for wait in $WAITS; do
        for build in before after; do
            dir=$BEFORE
            [ "$build" = after ] && dir=$AFTER
            n=$REQUESTS
            # Event mode: every message is a vCPU wake-up (about 100 us here).
            [ "$wait" = event ] && n=$((REQUESTS / 10))
            echo "== run $run, $wait, $build" >&2
            # sgp starts the sgpd beside it (no $SGPD).
            text=$(env -u SGPD "$dir/sgp" bench --spawn-daemon --closed-loop --raw --wait "$wait" \
                --cpu "$CPUS" --requests "$n" --blocks "$BLOCKS" 2>/dev/null)
            echo "$text" > "$OUT/$wait-$run-$build.txt"
            d=$(echo "$text" | grep '^daemon round trip' | sed 's/^daemon round trip//' | awk '{print $1, $3}')
            r=$(echo "$text" | grep '^raw round trip' | sed 's/^raw round trip//' | awk '{print $1, $3}')
            # The daemon's own time per request (its solve and response
            # loan): a run whose daemon process is slow as a whole shows here.
            s=$(echo "$text" | grep '^daemon service time' | sed 's/^daemon service time (in response)//' | awk '{print $1, $3}')
            q=$(echo "$text" | sed -n 's/^ratio daemon\/raw: p50 \([0-9.]*\) p90 [0-9.]* p99 \([0-9.]*\).*/\1 \2/p')
            read -r dp50 dp99 <<<"$d"
            read -r rp50 rp99 <<<"$r"
            read -r q50 q99 <<<"$q"
            read -r s50 s99 <<<"$s"
            echo "| $wait | $run | $build | $dp50 | $dp99 | $rp50 | $rp99 | $q50 | $q99 | $s50 | $s99 |" >> "$report"
        done
    done
done
cat "$report"
