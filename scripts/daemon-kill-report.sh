#!/usr/bin/env bash
# The daemon SIGKILLed under load, KILLS times: 3 client threads (spin,
# hybrid, event) at 1 kHz with an answer timeout T against a real `sgpd
# --wait hybrid`. Per kill and client: report - (send of the unanswered
# request + T) (goal <= 10 ms) and first answer - the restarted daemon's
# ready line (goal <= 100 ms); every answer checked against the offline
# solve bit for bit. Prints both histograms (min, p50, p90, max, ASCII
# distribution); writes target/daemon-kill-report/{summary.txt,kills.csv,
# daemon-stderr.txt}. See tests/src/daemon_kills.rs for the method.
#
# Usage: scripts/daemon-kill-report.sh [extra daemon_kills arguments]
# Environment: KILLS (default 20), TIMEOUT_MS (default 100), RATE (default
#   1000), WAITS (default spin,hybrid,event), SKIP_BUILD=1 to use the
#   binaries as they are.
# Exit code: 0 when every answer was right (goals printed, met or not); 5
# when an answer was wrong or lost; 1 when the run could not be made.
set -euo pipefail
cd "$(dirname "$0")/.."

KILLS=${KILLS:-20}
TIMEOUT_MS=${TIMEOUT_MS:-100}
RATE=${RATE:-1000}
WAITS=${WAITS:-spin,hybrid,event}
TARGET=${CARGO_TARGET_DIR:-target}
OUT=$TARGET/daemon-kill-report

. scripts/release-build.sh
release_build --workspace --bins
release_build -p sgp-tests --example daemon_kills
exe=$TARGET/release/examples/daemon_kills
[ -x "$exe" ] && [ -x "$TARGET/release/sgpd" ] || { echo "error: $exe or $TARGET/release/sgpd missing" >&2; exit 1; }
mkdir -p "$OUT"
echo "== $KILLS kills, T = $TIMEOUT_MS ms, $RATE Hz, clients $WAITS ($(date -u +%Y-%m-%dT%H:%MZ), $(git rev-parse --short HEAD))" >&2
"$exe" --kills "$KILLS" --timeout-ms "$TIMEOUT_MS" --rate "$RATE" --waits "$WAITS" --out "$OUT" "$@"
