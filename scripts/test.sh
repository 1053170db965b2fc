#!/usr/bin/env bash
# The test suite: every Rust test of the workspace (unit, property,
# cross-process with the real binaries), then the Python client's tests
# (pytest, in a virtual environment this script creates on first use:
# `pip install` of iceoryx2==0.10.0 and pytest from PyPI).
# Usage: scripts/test.sh [extra cargo test args]
set -euo pipefail
cd "$(dirname "$0")/.."

# The cross-process tests start the real sgpd and sgp binaries: build them first.
cargo build --workspace --bins
cargo test --workspace "$@"

# The Python client against the same (debug) binaries.
SGPD="$PWD/target/debug/sgpd" SGP="$PWD/target/debug/sgp" client/python/run-tests.sh -q
