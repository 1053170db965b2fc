# Sourced by the report scripts that run their own sgpd (soak.sh,
# fuzz-report.sh): the binaries, a work directory, the daemon started and
# waited for by its own ready line, and stopped (SIGINT) on exit.
#
#   sgp_binaries          sets $sgp and $sgpd: $SGP_BIN_DIR, or
#                         target/release (built here)
#   sgpd_work NAME        makes $work (a temporary directory, removed on
#                         exit) and names $service (NAME/<pid>)
#   sgpd_start ARGS       starts sgpd on $service with ARGS, its stderr in
#                         $work/daemon.log; returns when it printed
#                         `sgpd: ready on ...` (exit 1 with its log if it
#                         ends or stays silent for 20 s first)
#   sgpd_stop             SIGINT, then waits for it (its summary lands in
#                         the log)

sgp_binaries() {
    if [ -z "${SGP_BIN_DIR:-}" ]; then
        cargo build --release --workspace --bins >&2
        SGP_BIN_DIR=target/release
    fi
    sgp="$SGP_BIN_DIR/sgp"
    sgpd="$SGP_BIN_DIR/sgpd"
}

daemon_pid=""
work=""
sgpd_stop() {
    if [ -n "$daemon_pid" ] && kill -0 "$daemon_pid" 2>/dev/null; then
        kill -INT "$daemon_pid"
        wait "$daemon_pid" || true
    fi
    daemon_pid=""
}
sgpd_cleanup() {
    sgpd_stop
    [ -z "$work" ] || rm -rf "$work"
}
trap sgpd_cleanup EXIT

sgpd_work() {
    work=$(mktemp -d "${TMPDIR:-/tmp}/$1.XXXXXX")
    service="$1/$$"
}

sgpd_start() {
    "$sgpd" --service "$service" "$@" 2> "$work/daemon.log" &
    daemon_pid=$!
    local ready="sgpd: ready on \`$service\` (pid $daemon_pid)" waited=0
    until grep -qF "$ready" "$work/daemon.log"; do
        if ! kill -0 "$daemon_pid" 2>/dev/null || [ "$waited" -ge 2000 ]; then
            echo "error: sgpd on $service did not get ready; its log:" >&2
            cat "$work/daemon.log" >&2
            exit 1
        fi
        sleep 0.01
        waited=$((waited + 1))
    done
}
