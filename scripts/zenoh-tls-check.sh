#!/usr/bin/env bash
# TLS and access control of `sgp bridge zenoh`, end to end on loopback (a
# check outside CI: it builds sgp with the feature zenoh-tls, several
# minutes). Makes a throw-away CA and three certificates with openssl, runs
# sgpd and a bridge on examples/zenoh/bridge-tls.json5 (paths and address
# rewritten to the scratch directory and tls/127.0.0.1:PORT), then:
#  1. a client with examples/zenoh/client-tls.json5 (CN planner.lab) gets
#     `sgp solve --case 1` byte for byte the offline output;
#  2. a client whose certificate is of CN intruder.lab is denied by the
#     access control (no bridge answers it: exit 4);
#  3. a client without a certificate cannot connect (mutual TLS: exit 4).
# Exits 0 when all three hold. Usage: scripts/zenoh-tls-check.sh
set -euo pipefail
cd "$(dirname "$0")/.."
repo=$PWD
target="${CARGO_TARGET_DIR:-$repo/target}/zenoh-tls"
CARGO_TARGET_DIR="$target" cargo build -p sgp-cli --features zenoh-tls --bin sgp >&2
cargo build -p sgpd --bin sgpd >&2
sgp="$target/debug/sgp"
sgpd="${CARGO_TARGET_DIR:-$repo/target}/debug/sgpd"
dir=$(mktemp -d /tmp/sgp-tls.XXXXXX)
export SGP_IOX2_ROOT="$dir/iox2"
mkdir -p "$SGP_IOX2_ROOT"
pids=()
trap 'for p in "${pids[@]}"; do kill -INT "$p" 2>/dev/null || true; done; wait 2>/dev/null || true; rm -rf "$dir"' EXIT
cd "$dir"
openssl req -x509 -newkey rsa:2048 -nodes -keyout ca-key.pem -out ca.pem -days 1 -subj "/CN=sgp-check-ca" 2>/dev/null
printf 'subjectAltName=DNS:localhost,IP:127.0.0.1\n' > ext.cnf
for who in bridge:localhost planner:planner.lab intruder:intruder.lab; do
  name=${who%%:*}; cn=${who#*:}
  openssl req -newkey rsa:2048 -nodes -keyout "$name-key.pem" -out "$name.csr" -subj "/CN=$cn" 2>/dev/null
  openssl x509 -req -in "$name.csr" -CA ca.pem -CAkey ca-key.pem -CAcreateserial -out "$name-cert.pem" -days 1 -extfile ext.cnf 2>/dev/null
done
port=$(python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')
sed -e "s#/etc/sgp/tls/#$dir/#g" -e "s#tls/0.0.0.0:7447#tls/127.0.0.1:$port#" "$repo/examples/zenoh/bridge-tls.json5" > bridge.json5
sed -e "s#/etc/sgp/tls/#$dir/#g" "$repo/examples/zenoh/client-tls.json5" > planner.json5
sed -e 's/planner-/intruder-/g' planner.json5 > intruder.json5
sed -e '/connect_private_key/d' -e '/connect_certificate/d' planner.json5 > nocert.json5
service="sgp-tls-check/$$"
"$sgpd" --service "$service" 2> sgpd.log & pids+=($!)
for _ in $(seq 200); do grep -q "ready on" sgpd.log && break; sleep 0.05; done
"$sgp" bridge zenoh --service "$service" --zenoh-config bridge.json5 2> bridge.log & pids+=($!)
for _ in $(seq 400); do grep -q "sgp bridge: ready on" bridge.log && break; sleep 0.05; done
grep "sgp bridge: ready on" bridge.log
remote=(--remote --service "$service" --zenoh "tls/localhost:$port" --timeout-ms 1500)
"$sgp" solve --case 1 --out offline.csv 2>/dev/null
ok=0
if "$sgp" solve --case 1 --out planner.csv "${remote[@]}" --zenoh-config planner.json5 2>planner.err && cmp -s offline.csv planner.csv; then
  echo "1. planner.lab over mutual TLS: served, byte for byte the offline output"
else
  echo "1. FAILED: planner.lab not served as offline: $(tail -1 planner.err)"; ok=1
fi
if "$sgp" solve --case 1 --out intruder.csv "${remote[@]}" --zenoh-config intruder.json5 2>intruder.err; then
  echo "2. FAILED: intruder.lab was served"; ok=1
else
  echo "2. intruder.lab denied by the access control: $(tail -1 intruder.err)"
fi
if "$sgp" solve --case 1 --out nocert.csv "${remote[@]}" --zenoh-config nocert.json5 2>nocert.err; then
  echo "3. FAILED: a client without a certificate was served"; ok=1
else
  echo "3. no client certificate, no connection: $(tail -1 nocert.err | cut -c1-160)"
fi
exit $ok
