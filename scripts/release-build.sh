# Sourced by the report scripts that measure release binaries (latency,
# throughput, wake-up, scrape, client-kill, daemon-kill reports): the one
# release build and the check that its binaries are there.
#
#   release_build ARGS    `nice cargo build --release ARGS` (its output on
#                         stderr), unless SKIP_BUILD=1
#   need_binaries DIR...  exits 1 naming what is missing unless each DIR
#                         holds an executable `sgp` and `sgpd`

release_build() {
    [ "${SKIP_BUILD:-0}" != 1 ] || return 0
    echo "== building (release)" >&2
    nice cargo build --release "$@" >&2
}

need_binaries() {
    local d
    for d in "$@"; do
        [ -x "$d/sgp" ] && [ -x "$d/sgpd" ] || { echo "error: $d/sgp or $d/sgpd missing" >&2; exit 1; }
    done
}
