#!/usr/bin/env bash
# Fuzz through the real daemon: G garbage-sending clients (`sgp load
# --garbage`: random kinds, flags, guesses and windows, mostly valid, samples
# mostly real inputs with noise and special values, so the solvers run) for
# DURATION seconds, while one checking client per kind (`sgp load --kind K
# --window W --rate 1000`) runs beside them and must see 0 lost and 0 wrong.
# Prints each client's line and the totals; exit 5 when a checker lost or
# got a wrong answer, or a garbage answer broke an invariant.
#
# Environment: GARBAGE (clients, default 3), DURATION (s, default 120),
#   MAX_WINDOW (garbage windows 1..MAX_WINDOW, default 16), WAIT (default
#   hybrid), SGP_BIN_DIR (default target/release, built here).
set -euo pipefail
cd "$(dirname "$0")/.."

GARBAGE=${GARBAGE:-3}
DURATION=${DURATION:-120}
MAX_WINDOW=${MAX_WINDOW:-16}
WAIT=${WAIT:-hybrid}
. "$(dirname "$0")/sgpd.sh"
sgp_binaries
sgpd_work sgp-fuzz

sgpd_start --wait "$WAIT" --max-clients $((GARBAGE + 5)) --stats-json "$work/stats.json"
echo "fuzz: $GARBAGE garbage clients (windows 1..$MAX_WINDOW) and 3 checkers (1 kHz) for $DURATION s against sgpd ($WAIT)" >&2
pids=()
for k in $(seq 1 "$GARBAGE"); do
    "$sgp" load --service "$service" --garbage --window "$MAX_WINDOW" --duration "$DURATION" --wait spin \
        --tag "$((100 + k))" > "$work/garbage$k.kv" 2> "$work/garbage$k.err" &
    pids+=($!)
done
checkers="inverse:1 forward:8 fk:4"
for c in $checkers; do
    "$sgp" load --service "$service" --kind "${c%%:*}" --window "${c##*:}" --rate 1000 --duration "$DURATION" \
        --timeout-ms 1000 --tag "$((200 + ${#pids[@]}))" > "$work/check-${c%%:*}.kv" 2> "$work/check-${c%%:*}.err" &
    pids+=($!)
done
failed=0
for p in "${pids[@]}"; do wait "$p" || failed=$((failed + 1)); done
sgpd_stop
for f in "$work"/garbage*.kv "$work"/check-*.kv; do
    echo "$(basename "$f" .kv): $(tr ' ' '\n' < "$f" | grep -Ev '=0$' | tr '\n' ' ')"
done
python3 - "$work" <<'PY'
import sys, pathlib, json
work = pathlib.Path(sys.argv[1])
def kv(p):
    t = p.read_text().strip()
    return dict(f.split("=", 1) for f in t.split()) if t else {}
g = [kv(p) for p in sorted(work.glob("garbage*.kv"))]
c = [kv(p) for p in sorted(work.glob("check-*.kv"))]
tot = lambda rows, k: sum(int(r.get(k, 0)) for r in rows)
print(f"garbage: {tot(g, 'requests')} requests, {tot(g, 'sent')} samples, {tot(g, 'status_ok')} ok, "
      f"{tot(g, 'status_bad_request')} bad_request, {tot(g, 'wrong')} broken invariants, {tot(g, 'lost')} lost")
print(f"checkers: {tot(c, 'requests')} requests, {tot(c, 'sent')} samples, {tot(c, 'lost')} lost, {tot(c, 'wrong')} wrong, "
      f"{tot(c, 'misrouted')} mis-routed, {tot(c, 'duplicated')} duplicated; p99 per checker (us): "
      + ", ".join(f"{r.get('kind', '?')} {int(r.get('p99_ns', 0)) / 1000:.0f}" for r in c))
s = json.loads((work / "stats.json").read_text())
print("daemon: requests by kind: " + ", ".join(f"{k} {v}" for k, v in s['by_kind'].items()))
print(f"daemon: {s['requests']} requests, {s['samples']} samples; by status: "
      + ", ".join(f"{k} {v}" for k, v in s['by_status'].items() if v)
      + f"; sgp allocations {s['allocations']['ours']}")
PY
bad=$(cat "$work"/*.kv | tr ' ' '\n' | awk -F= '$1 ~ /^(lost|duplicated|misrouted|wrong)$/ {s += $2} END {print s + 0}')
if [ "$bad" -ne 0 ] || [ "$failed" -ne 0 ]; then
    echo "fuzz: FAILED ($failed clients failed, $bad bad answers)" >&2
    exit 5
fi
echo "fuzz: ok" >&2
