#!/usr/bin/env bash
# The test suite: every Rust test of the workspace (unit, property,
# cross-process with the real binaries), then the Python client's tests
# (pytest, in a virtual environment this script creates on first use:
# `pip install` of iceoryx2==0.10.0 and pytest from PyPI).
# Usage: scripts/test.sh [extra cargo test args]
set -euo pipefail
cd "$(dirname "$0")/.."

# `sgp report`'s browser test loads its page in headless Chromium (Debian's
# `chromium`): install it when missing. The test fails, naming the package,
# when there is still none (SGP_CHROMIUM may name another binary).
if [ -z "${SGP_CHROMIUM:-}" ] && ! command -v chromium >/dev/null; then
    if command -v apt-get >/dev/null; then
        { apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium; } ||
            echo "scripts/test.sh: could not install chromium; the report's browser test will fail" >&2
    fi
fi

# The live statistics' tests (tests/tests/live_stats.rs) drive `sgp top` in
# tmux and scrape `sgpd --metrics` with a real Prometheus (Debian's
# `prometheus`, which brings `promtool`): install them when missing.
if ! command -v tmux >/dev/null || ! command -v prometheus >/dev/null || ! command -v promtool >/dev/null; then
    if command -v apt-get >/dev/null; then
        { apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends tmux prometheus; } ||
            echo "scripts/test.sh: could not install tmux and prometheus; the live statistics' tests will fail" >&2
    fi
fi

# The network-hop tests (tests/tests/bridge_netns.rs, and the design
# sweep's cluster test client/python/tests/test_sweep_netns.py) make
# network namespaces, veth links and a bridge with iproute2's `ip` (as
# root): install it when missing. Without root they fail, saying so,
# unless SGP_NO_NETNS=1 leaves them out explicitly.
if ! command -v ip >/dev/null; then
    if command -v apt-get >/dev/null; then
        { apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends iproute2; } ||
            echo "scripts/test.sh: could not install iproute2; the network namespace tests will fail" >&2
    fi
fi

# The cross-process tests start the real sgpd and sgp binaries: build them first.
cargo build --workspace --bins
cargo test --workspace "$@"

# The Python client against the same (debug) binaries.
SGPD="$PWD/target/debug/sgpd" SGP="$PWD/target/debug/sgp" client/python/run-tests.sh -q
