#!/usr/bin/env bash
# The test suite: every Rust test of the workspace (unit, property,
# cross-process with the real binaries).
# Usage: scripts/test.sh [extra cargo test args]
set -euo pipefail
cd "$(dirname "$0")/.."

# The cross-process tests start the real sgpd and sgp binaries: build them first.
cargo build --workspace --bins
cargo test --workspace "$@"
