#!/usr/bin/env bash
# The Python package's tests (pytest): the client against the real sgpd and
# sgp binaries, the native module sgp._sgp against the reference data and
# the sgp binary. Creates the virtual environment client/python/.venv when it
# is missing (python3 -m venv; maturin from PyPI, then pip install -e
# client/python[test,zenoh], which builds sgp._sgp and pulls iceoryx2==0.10.0,
# numpy, eclipse-zenoh==1.10.2, pytest, hypothesis, toppra==0.6.10, dask[distributed]==2026.11.0 and
# pyarrow==26.0.1 from PyPI); then builds
# sgp._sgp again if its Rust sources changed (maturin develop --release
# --skip-install: cargo, release profile, the workspace's target/ or
# $CARGO_TARGET_DIR) and runs pytest.
#
# Build the binaries first:  cargo build --release
# Usage: client/python/run-tests.sh [pytest args]
#        client/python/run-tests.sh --setup-only   (the venv and sgp._sgp, no tests)
#   PYTHON=python3.11   the interpreter for a new .venv (default python3)
#   SGPD=..., SGP=...   other binaries than target/release/{sgpd,sgp}
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
repo="$(cd "$here/../.." && pwd)"
venv="$here/.venv"

setup_only=false
if [ "${1:-}" = "--setup-only" ]; then
    setup_only=true
    shift
fi
for bin in sgpd sgp; do
    $setup_only && break
    var="$(echo "$bin" | tr a-z A-Z)"
    path="${!var:-$repo/target/release/$bin}"
    if [ ! -x "$path" ]; then
        echo "run-tests.sh: $path not found; run \`cargo build --release\` first (or set \$$var)" >&2
        exit 2
    fi
done

python="${PYTHON:-python3}"
if [ ! -x "$venv/bin/python" ]; then
    echo "run-tests.sh: creating $venv" >&2
    if ! "$python" -m venv "$venv"; then
        # Debian without python3-venv has no ensurepip: a venv without pip,
        # filled by this interpreter's own pip.
        echo "run-tests.sh: retrying without pip in the venv (or: apt install python3-venv)" >&2
        rm -rf "$venv"
        "$python" -m venv --without-pip "$venv"
    fi
fi
pip=("$venv/bin/python" -m pip)
if ! "${pip[@]}" --version >/dev/null 2>&1; then
    pip=("$python" -m pip --python "$venv/bin/python")
fi
# The native module is built by maturin, with the workspace's build cache.
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$repo/target}"
maturin_version="maturin>=1.9.4,<2"
if [ ! -x "$venv/bin/maturin" ]; then
    "${pip[@]}" install --quiet --disable-pip-version-check "$maturin_version"
fi
# Install (or repair) the package and the test tools; a no-op when present.
# Without build isolation: the maturin above builds it, found on PATH.
if ! (cd / && "$venv/bin/python" -c "import sgp._sgp, sgp.client, sgp.remote, iceoryx2, numpy, pytest, hypothesis, zenoh, toppra, dask.distributed, pyarrow") >/dev/null 2>&1; then
    PATH="$venv/bin:$PATH" "${pip[@]}" install --quiet --disable-pip-version-check --no-build-isolation -e "$here[test,zenoh]"
fi
# sgp._sgp as the sources are now (cargo's no-op when they did not change).
started=$(date +%s)
VIRTUAL_ENV="$venv" PATH="$venv/bin:$PATH" "$venv/bin/maturin" develop --quiet --release --skip-install \
    --manifest-path "$here/Cargo.toml" >&2
echo "run-tests.sh: sgp._sgp built ($(( $(date +%s) - started )) s)" >&2

$setup_only && exit 0
cd "$here"
exec "$venv/bin/python" -m pytest "$@"
