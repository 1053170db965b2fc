#!/usr/bin/env bash
# The main job in one command: builds sgp (release), starts sgpd on the
# built-in platform, plays the paper's seven trajectories through it as a
# 1 kHz motion controller, prints a table per case and the round-trip
# percentiles, and stops the daemon. Extra arguments go to `sgp demo`
# (see `sgp demo --help`).
set -euo pipefail
cd "$(dirname "$0")/.."
# Only the two binaries it runs (the tests' helper binaries are scripts/test.sh's).
cargo build --release -p sgpd -p sgp-cli --bins
exec ./target/release/sgp demo "$@"
