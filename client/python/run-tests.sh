#!/usr/bin/env bash
# The Python client's tests (pytest) against the real sgpd and sgp binaries.
# Creates the virtual environment client/python/.venv when it is missing
# (python3 -m venv; pip install -e client/python[test,zenoh], which pulls
# iceoryx2==0.10.0, eclipse-zenoh==1.10.2, pytest and toppra==0.6.10 from
# PyPI), then runs pytest.
#
# Build the binaries first:  cargo build --release
# Usage: client/python/run-tests.sh [pytest args]
#   PYTHON=python3.11   the interpreter for a new .venv (default python3)
#   SGPD=..., SGP=...   other binaries than target/release/{sgpd,sgp}
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
repo="$(cd "$here/../.." && pwd)"
venv="$here/.venv"

for bin in sgpd sgp; do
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
# Install (or repair) the package and the test tools; a no-op when present.
if ! (cd / && "$venv/bin/python" -c "import sgp.client, sgp.remote, iceoryx2, pytest, zenoh, toppra") >/dev/null 2>&1; then
    "${pip[@]}" install --quiet --disable-pip-version-check -e "$here[test,zenoh]"
fi

cd "$here"
exec "$venv/bin/python" -m pytest "$@"
