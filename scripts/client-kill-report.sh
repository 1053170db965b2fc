#!/usr/bin/env bash
# Client processes SIGKILLed with 8 requests in flight, KILLS times in a row
# (default 100), while an observer client runs at 500 Hz: the test
# `clients_killed_with_requests_in_flight_again_and_again_leave_no_trace`
# of tests/tests/faults.rs (50 kills in CI), built in release and run with
# SGP_CLIENT_KILLS=KILLS. It asserts what it prints: the observer lost and
# got wrong nothing, the daemon's mapped shared memory is back to its
# baseline after the cleanup. Prints and writes its figures (the peak of
# the daemon's shared memory, the baseline, after the cleanup; the
# observer's counts and round trip) to target/client-kill-report/report.txt.
#
# Environment: KILLS (default 100), SKIP_BUILD=1 to use the binaries as
#   they are (the test binary is built by cargo test either way).
# Exit code: the test's (0: passed).
set -euo pipefail
cd "$(dirname "$0")/.."

KILLS=${KILLS:-100}
TARGET=${CARGO_TARGET_DIR:-target}
OUT=$TARGET/client-kill-report
TEST=clients_killed_with_requests_in_flight_again_and_again_leave_no_trace

. scripts/release-build.sh
release_build --workspace --bins
mkdir -p "$OUT"
log=$OUT/test-output.txt
echo "== $KILLS client kills ($(date -u +%Y-%m-%dT%H:%MZ), $(git rev-parse --short HEAD))" >&2
status=0
SGP_CLIENT_KILLS=$KILLS nice cargo test --release -p sgp-tests --test faults -- --exact "$TEST" --nocapture \
    >"$log" 2>&1 || status=$?
{
    echo "SGP_CLIENT_KILLS=$KILLS cargo test --release -p sgp-tests --test faults -- --exact $TEST --nocapture"
    grep -E '^(client kills|daemon shared memory|observer):' "$log" || true
    grep -E '^test .* (ok|FAILED)$' "$log" || echo "test: no result (see $log)"
} | tee "$OUT/report.txt"
[ "$status" = 0 ] || { echo "error: the test failed (exit $status); its output: $log" >&2; tail -40 "$log" >&2; }
exit "$status"
