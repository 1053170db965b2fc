#!/usr/bin/env bash
# The Zenoh bridge across a real network hop, its link cut CUTS times (the
# full run; CI runs 2 cuts in tests/tests/bridge_netns.rs). As root: three
# network namespaces on veth links (remote client | delay proxy | bridge +
# sgpd), the proxy adding 20 ms each way and seeded random stalls of up to
# 200 ms; per cut the client's link is down for 2 s. Prints the figures
# (answered / timeouts / wrong / duplicated, the longest report of an
# unanswered call against the 1 s deadline, the time from the link's return
# to the first answer, p50 and max) and writes target/bridge-netns-report/
# {summary.txt,calls.csv,cuts.csv}. See tests/src/link_cuts.rs for the method.
#
# Usage: scripts/bridge-netns-report.sh
# Environment: CUTS (default 20), SEED (default 24), SKIP_BUILD=1 to use the
#   binaries as they are. Debug binaries (the figures are the network's, not
#   the CPU's).
# Exit code: 0 when every goal was met; 5 when one was missed (the summary
# says which); 1 when the run could not be made.
set -euo pipefail
cd "$(dirname "$0")/.."

CUTS=${CUTS:-20}
SEED=${SEED:-24}
TARGET=${CARGO_TARGET_DIR:-target}
OUT=$TARGET/bridge-netns-report

[ "$(id -u)" = 0 ] || { echo "error: the run makes network namespaces: run it as root" >&2; exit 1; }
command -v ip >/dev/null || { echo "error: no \`ip\` (apt-get install iproute2)" >&2; exit 1; }
if [ "${SKIP_BUILD:-0}" != 1 ]; then
    echo "== building" >&2
    nice cargo build --workspace --bins >&2
    nice cargo build -p sgp-tests --example bridge_netns >&2
fi
exe=$TARGET/debug/examples/bridge_netns
[ -x "$exe" ] && [ -x "$TARGET/debug/sgpd" ] || { echo "error: $exe or $TARGET/debug/sgpd missing" >&2; exit 1; }
mkdir -p "$OUT"
echo "== $CUTS cuts, seed $SEED ($(date -u +%Y-%m-%dT%H:%MZ), $(git rev-parse --short HEAD), load $(cut -d' ' -f1-3 /proc/loadavg))" >&2
"$exe" --cuts "$CUTS" --seed "$SEED" --out "$OUT"
