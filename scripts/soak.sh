#!/usr/bin/env bash
# Load and soak: N client processes at a fixed rate against one sgpd, every
# response checked (sequence, tag, values against the offline solve of the
# same sample, bit for bit), then one report.
#
# Usage: scripts/soak.sh [--clients N] [--rate HZ] [--duration S] [--wait spin|hybrid|event] [--mixed]
# Defaults: 8 clients x 1 kHz x 60 s, hybrid, inverse dynamics one sample
# per request. --mixed: client k asks kind k of (inverse, forward, fk) in
# windows of (1, 8, 32, 64, 4, 16, 2, 48)[k] samples (rate: requests/s). Binaries: target/release (built
# here) unless SGP_BIN_DIR names a directory holding sgp and sgpd.
# Exit code: 0 when nothing was lost, duplicated, mis-routed or wrong; 5
# (sgp's WRONG_ANSWERS) when something was; 4 when a client failed otherwise.
set -euo pipefail
cd "$(dirname "$0")/.."

clients=8 rate=1000 duration=60 wait=hybrid mixed=0
while [ $# -gt 0 ]; do
  case "$1" in
    --clients) clients=$2; shift 2 ;;
    --rate) rate=$2; shift 2 ;;
    --duration) duration=$2; shift 2 ;;
    --wait) wait=$2; shift 2 ;;
    --mixed) mixed=1; shift ;;
    -h|--help) sed -n '2,14p' "$0"; exit 0 ;;
    *) echo "soak.sh: unknown argument $1" >&2; exit 2 ;;
  esac
done

. "$(dirname "$0")/sgpd.sh"
sgp_binaries
sgpd_work sgp-soak

rss_kb() { awk '/^VmRSS:/ {print $2}' "/proc/$1/status"; }
# Shared memory mapped by the daemon: "segments bytes".
shm() {
  local range rest path bytes=0
  declare -A seen=()
  while read -r range _ _ _ _ path rest; do
    [[ "${path:-}" == /dev/shm/* ]] || continue
    bytes=$((bytes + 16#${range#*-} - 16#${range%-*}))
    seen[$path]=1
  done < "/proc/$1/maps"
  echo "${#seen[@]} $bytes"
}

sgpd_start --wait "$wait" --max-clients $((clients + 2))
rss_start=$(rss_kb "$daemon_pid"); read -r shm_files_start shm_bytes_start < <(shm "$daemon_pid")

kinds=(inverse forward fk)
windows=(1 8 32 64 4 16 2 48)
echo "soak: $clients clients x $rate Hz x $duration s against sgpd on $service (wait $wait$([ $mixed = 1 ] && echo ', mixed kinds and windows'))" >&2
pids=()
for k in $(seq 1 "$clients"); do
  what=()
  if [ "$mixed" = 1 ]; then
    what=(--kind "${kinds[$(((k - 1) % 3))]}" --window "${windows[$(((k - 1) % 8))]}")
  fi
  "$sgp" load --service "$service" --rate "$rate" --duration "$duration" --timeout-ms 1000 \
    --wait "$wait" --tag "$k" "${what[@]}" > "$work/client$k.kv" 2> "$work/client$k.err" &
  pids+=($!)
done
failed_clients=0
for p in "${pids[@]}"; do wait "$p" || failed_clients=$((failed_clients + 1)); done

# The end figures are taken after the daemon's housekeeping (every second)
# has cleaned up after the clients that left.
sleep 2.5
rss_end=$(rss_kb "$daemon_pid"); read -r shm_files_end shm_bytes_end < <(shm "$daemon_pid")
sgpd_stop

python3 - "$work" "$clients" <<'PY'
import sys, pathlib
work, n = pathlib.Path(sys.argv[1]), int(sys.argv[2])
rows = []
for k in range(1, n + 1):
    text = (work / f"client{k}.kv").read_text().strip()
    kv = dict(f.split("=", 1) for f in text.split()) if text else {}
    rows.append(kv)
def total(key): return sum(int(r.get(key, 0)) for r in rows)
statuses = sorted({k[7:] for r in rows for k in r if k.startswith("status_")})
print(f"requests    {total('requests')}")
print(f"sent        {total('sent')} samples")
print(f"answered    {total('answered')}")
print(f"lost        {total('lost')}")
print(f"duplicated  {total('duplicated')}")
print(f"mis-routed  {total('misrouted')}")
print(f"wrong       {total('wrong')}")
print("by status   " + ", ".join(f"{s} {total('status_' + s)}" for s in statuses if total('status_' + s)))
us = lambda r, k: int(r.get(k, 0)) / 1000
print("round trip (us, from the cycle's deadline), per client: p50 / p99 / p99.9 / max")
for k, r in enumerate(rows, 1):
    what = f"{r.get('kind', 'inverse'):>7} x {r.get('window', '1'):>2}"
    print(f"  client {k:2} {what} {us(r, 'p50_ns'):9.1f} {us(r, 'p99_ns'):9.1f} {us(r, 'p999_ns'):9.1f} {us(r, 'max_ns'):9.1f}")
print(f"  worst                  {max(us(r, 'p50_ns') for r in rows):9.1f} {max(us(r, 'p99_ns') for r in rows):9.1f} "
      f"{max(us(r, 'p999_ns') for r in rows):9.1f} {max(us(r, 'max_ns') for r in rows):9.1f}")
PY
echo "daemon RSS  start ${rss_start} kB, end ${rss_end} kB"
echo "daemon shm  start ${shm_files_start} segments ${shm_bytes_start} B, end ${shm_files_end} segments ${shm_bytes_end} B (mapped by the daemon; end: 2.5 s after the clients left)"
echo "daemon summary:"; sed 's/^/  /' "$work/daemon.log" | grep -v ' INFO ' || true
bad=$(cat "$work"/client*.kv | tr ' ' '\n' | awk -F= '$1 ~ /^(lost|duplicated|misrouted|wrong)$/ {s += $2} END {print s + 0}')
if [ "$bad" -ne 0 ]; then
  echo "soak: FAILED ($failed_clients clients failed, $bad bad answers)" >&2
  exit 5
fi
if [ "$failed_clients" -ne 0 ]; then
  echo "soak: FAILED ($failed_clients clients failed)" >&2
  exit 4
fi
echo "soak: ok" >&2
