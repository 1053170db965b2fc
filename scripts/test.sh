#!/usr/bin/env bash
# The test suite: every Rust test of the workspace (unit, property,
# cross-process with the real binaries), then the Python client's tests
# (pytest, in a virtual environment this script creates on first use:
# `pip install` of iceoryx2==0.10.0 and pytest from PyPI).
# Usage: scripts/test.sh [extra cargo test args]
set -euo pipefail
cd "$(dirname "$0")/.."

# What the tests need beyond Rust, gcc and Python, installed with apt-get
# when missing (a test that still lacks its tool fails, naming the package):
#   need "WHY" COMMAND... -- PACKAGE...   (recommends= need ... with
#   the packages' recommended ones)
recommends=--no-install-recommends
need() {
    local why=$1 missing=false
    shift
    while [ "$1" != -- ]; do
        command -v "$1" >/dev/null || missing=true
        shift
    done
    shift
    $missing || return 0
    if command -v apt-get >/dev/null; then
        { apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq $recommends "$@"; } ||
            echo "scripts/test.sh: could not install $*; $why will fail" >&2
    else
        echo "scripts/test.sh: no apt-get to install $*; $why will fail" >&2
    fi
}
# The C API's tests (client/ffi/tests/c_programs.rs): the library under
# valgrind, the examples built with pkg-config and g++.
need "the C API's tests" valgrind pkg-config g++ -- valgrind pkg-config g++
# `sgp report`'s browser test loads its page in headless Chromium (Debian's
# `chromium`; SGP_CHROMIUM may name another binary).
[ -n "${SGP_CHROMIUM:-}" ] || recommends= need "the report's browser test" chromium -- chromium
# The live statistics' tests (tests/tests/live_stats.rs) drive `sgp top` in
# tmux and scrape `sgpd --metrics` with a real Prometheus (Debian's
# `prometheus`, which brings `promtool`).
need "the live statistics' tests" tmux prometheus promtool -- tmux prometheus
# The network-hop tests (tests/tests/bridge_netns.rs, and the design
# sweep's cluster test client/python/tests/test_sweep_netns.py) make
# network namespaces, veth links and a bridge with iproute2's `ip` (as
# root). Without root they fail, saying so, unless SGP_NO_NETNS=1 leaves
# them out explicitly.
need "the network namespace tests" ip -- iproute2

# The cross-process tests start the real sgpd and sgp binaries: build them first.
cargo build --workspace --bins
cargo test --workspace "$@"

# The Python client against the same (debug) binaries.
SGPD="$PWD/target/debug/sgpd" SGP="$PWD/target/debug/sgp" client/python/run-tests.sh -q
