#!/usr/bin/env bash
# One command for the standard latency matrix of sgpd against raw iceoryx2:
# builds the release binaries, then runs `sgp bench --spawn-daemon --raw`
# (each run starts and stops its own daemon and echo server) for
#   1 client closed loop, 1 client at 1 kHz, 1 client at 10 kHz, 4-client fan-in at 1 kHz each,
# in spin and in hybrid mode, and writes target/latency-report/report.md with
# the tables, the SVG plots and the .hgrm files.
#
# Environment: CPUS (default 0,1: servers on the first, clients on the rest),
#   REQUESTS (closed loop, per client and target; default 200000),
#   DURATION (paced runs, per target; default 10s), WAITS (default "spin hybrid"),
#   SKIP_BUILD=1 to use the binaries as they are.
set -euo pipefail
cd "$(dirname "$0")/.."

CPUS=${CPUS:-0,1}
REQUESTS=${REQUESTS:-200000}
DURATION=${DURATION:-10s}
WAITS=${WAITS:-spin hybrid}
OUT=target/latency-report
SGP=target/release/sgp

. scripts/release-build.sh
release_build --bins
need_binaries target/release

running=""
cleanup() {
    # A bench that is still running: SIGTERM makes it resume its (possibly
    # stopped) servers and die; the kernel then ends its children.
    if [ -n "$running" ] && kill -0 "$running" 2>/dev/null; then
        kill -TERM "$running" 2>/dev/null || true
        sleep 1
        kill -KILL -- "-$running" 2>/dev/null || true
    fi
}
trap cleanup EXIT
trap 'echo "interrupted" >&2; exit 130' INT TERM

rm -rf "$OUT"
mkdir -p "$OUT"
report="$OUT/report.md"
failed=0

# run NAME TITLE ARGS...: one bench, in its own process group.
run() {
    local name=$1 title=$2
    shift 2
    local cmd=("$SGP" bench --spawn-daemon --raw --cpu "$CPUS" --hgrm-out "$OUT/$name" --plot "$OUT/$name.svg" "$@")
    echo "== $title: ${cmd[*]}" >&2
    local rc=0
    setsid "${cmd[@]}" >"$OUT/$name.txt" 2>"$OUT/$name.err" &
    running=$!
    wait "$running" || rc=$?
    running=""
    {
        echo "## $title"
        echo
        echo '```'
        echo "${cmd[*]}" | sed "s|$OUT/||g"
        echo '```'
        echo
        if [ "$rc" -ne 0 ]; then
            echo "**exit code $rc**:"
            echo
            echo '```'
            cat "$OUT/$name.err"
            echo '```'
        fi
        echo '```'
        cat "$OUT/$name.txt"
        echo '```'
        echo
        [ -f "$OUT/$name.svg" ] && echo "![$title]($name.svg)" && echo
    } >>"$report"
    [ "$rc" -eq 0 ] || failed=1
}

{
    echo "# sgp latency report"
    echo
    echo "- date: $(date -u +%Y-%m-%dT%H:%M:%SZ)"
    echo "- commit: $(git rev-parse --short HEAD 2>/dev/null || echo unknown)$(git diff --quiet 2>/dev/null || echo ' (with local changes)')"
    echo "- machine: $(nproc) CPUs, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2- | sed 's/^ //'), $(uname -sr)"
    echo "- load average at the start: $(cut -d' ' -f1-3 /proc/loadavg)"
    echo "- CPUs: $CPUS (the spawned daemon's request thread and the raw echo server on the first, the clients on the others)"
    echo
    echo "Every run measures the daemon and a bare iceoryx2 echo server (same payloads and wait strategy) in"
    echo "alternating blocks; \`ratio daemon/raw\` is the daemon's overhead per percentile. Paced runs measure from"
    echo "the intended send time (coordinated omission corrected). Latencies in microseconds."
    echo
} >"$report"

for wait in $WAITS; do
    run "closed-$wait" "1 client, closed loop, $wait" --wait "$wait" --closed-loop --requests "$REQUESTS"
    run "1khz-$wait" "1 client at 1 kHz, $wait" --wait "$wait" --rate 1000 --duration "$DURATION"
    run "10khz-$wait" "1 client at 10 kHz, $wait" --wait "$wait" --rate 10000 --duration "$DURATION"
    run "fanin4-$wait" "4-client fan-in at 1 kHz each, $wait" --wait "$wait" --clients 4 --rate 1000 --duration "$DURATION"
done

echo "report: $report" >&2
exit "$failed"
