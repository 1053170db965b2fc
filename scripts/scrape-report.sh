#!/usr/bin/env bash
# What scraping sgpd's Prometheus endpoint costs the round trip (issue 25):
# RUNS runs of `sgp bench --spawn-daemon --closed-loop --scrape PERIOD` per
# wait mode, each measuring in one run the daemon unscraped and scraped (a
# scraper thread of sgp GETs /metrics every PERIOD during the scraped blocks
# only; the blocks alternate). Per run: p50 and p99 of both round trips and
# their ratios scraped/unscraped, the scrapes; then the worst ratio.
#
# Usage: scripts/scrape-report.sh
# Environment: RUNS (default 5), REQUESTS (per target and run; default
#   200000), PERIOD (default 100ms), WAITS (default "spin hybrid"), BLOCKS
#   (per target; default 20), CPUS (--cpu; default none), BIN (the
#   directory of sgp and sgpd; default target/release, built unless
#   SKIP_BUILD=1). Measure on a quiet machine: the goal is both ratios
#   within 1.03.
# Writes target/scrape-report/report.md and each run's whole output beside it.
set -euo pipefail
cd "$(dirname "$0")/.."

RUNS=${RUNS:-5}
REQUESTS=${REQUESTS:-200000}
PERIOD=${PERIOD:-100ms}
WAITS=${WAITS:-spin hybrid}
BLOCKS=${BLOCKS:-20}
CPUS=${CPUS:-}
OUT=target/scrape-report
BIN=${BIN:-target/release}

. scripts/release-build.sh
[ "$BIN" != target/release ] || release_build -p sgp-cli -p sgpd --bins
need_binaries "$BIN"
cpu_args=()
[ -n "$CPUS" ] && cpu_args=(--cpu "$CPUS")
mkdir -p "$OUT"
report="$OUT/report.md"
{
    echo "# The round trip with and without /metrics scraped every $PERIOD"
    echo
    echo "\`sgp bench --spawn-daemon --closed-loop --wait W --requests $REQUESTS --blocks $BLOCKS --scrape $PERIOD${CPUS:+ --cpu $CPUS}\`, $(uname -n), $(nproc) CPUs, $(date -u +%Y-%m-%dT%H:%MZ)"
    echo
    echo "| wait | run | unscraped p50 (us) | unscraped p99 | scraped p50 | scraped p99 | ratio p50 | ratio p99 | scrapes (failed) |"
    echo "|---|---|---|---|---|---|---|---|---|"
} > "$report"
worst=0
worst_at=
for run in $(seq 1 "$RUNS"); do
    for wait in $WAITS; do
        echo "== run $run, $wait" >&2
        # sgp starts the sgpd beside it (no $SGPD).
        text=$(env -u SGPD "$BIN/sgp" bench --spawn-daemon --closed-loop --wait "$wait" "${cpu_args[@]}" \
            --requests "$REQUESTS" --blocks "$BLOCKS" --scrape "$PERIOD" 2>/dev/null)
        echo "$text" > "$OUT/$wait-$run.txt"
        read -r dp50 dp99 < <(echo "$text" | grep '^daemon round trip' | sed 's/^daemon round trip//' | awk '{print $1, $3}')
        read -r sp50 sp99 < <(echo "$text" | grep '^scraped round trip' | sed 's/^scraped round trip//' | awk '{print $1, $3}')
        line=$(echo "$text" | grep '^scraped/unscraped round trip: ')
        read -r q50 q99 < <(echo "$line" | sed -n 's/^scraped\/unscraped round trip: p50 \([0-9.]*\) p99 \([0-9.]*\);.*/\1 \2/p')
        scrapes=$(echo "$line" | sed -n 's/.*blocks): \([0-9]*\) (\([0-9]*\) failed).*/\1 (\2)/p')
        echo "| $wait | $run | $dp50 | $dp99 | $sp50 | $sp99 | $q50 | $q99 | $scrapes |" >> "$report"
        for q in "$q50" "$q99"; do
            if awk -v a="$q" -v b="$worst" 'BEGIN { exit !(a > b) }'; then
                worst=$q
                worst_at="$wait run $run"
            fi
        done
    done
done
{
    echo
    echo "worst ratio scraped/unscraped (p50 or p99): $worst ($worst_at); goal: 1.03 or less"
} >> "$report"
cat "$report"
