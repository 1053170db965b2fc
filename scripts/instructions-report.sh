#!/usr/bin/env bash
# Instructions per call of the one-sample paths, before and after, in one run:
# callgrind (valgrind --tool=callgrind) on sgp-core's `profile_solve` example
# (case 1, tsai2000, the release build the daemon ships, run-time SIMD
# dispatch as on this CPU) for the inverse solve, forward kinematics warm
# (each sample started from the previous answer) and forward dynamics, and
# the window solver's instructions per sample (windows of 32). Each figure is
# the difference of two runs (N and 2N calls) divided by N, so that start-up
# (reading the presets, making the trajectory) cancels out.
#
# The last column is one request through the daemon's handler (sgp-ipc's
# `profile_handler` example: a one-sample inverse request of case 1, the
# header check, the solve, the limit checks and the response), the service
# time's work without the IPC.
#
# "before" is a build of BASE (default: the merge base of HEAD and main), made
# in a git worktree at target/instructions-base/src (removed again when the
# script ends, so that no stale copy of the sources stays in the tree) with
# its own target directory next to it (kept between runs); "after" is the
# working tree.
#
# Then, by objdump, the masked vector loads and stores in the AVX2 builds
# (see `masked` below).
#
# --time: instead of the callgrind counts, the time of the same two builds:
# `profile_solve 100000 KIND` (ns per call) pinned to CPU $CPU (default 1),
# the builds alternating RUNS times (default 25) for the inverse solve, fk
# warm and fd; per build the least run, the first quartile and the median,
# and after/before of the quartiles; then the dense 24x24 route's time
# (unchanged code: the host's speed) and the inverse solve's first quartile
# over it. No valgrind needed. On a shared host a single run says little:
# the alternation gives both builds the same host.
#
# --phases: instead of all that, where the inverse solve's instructions go:
# one callgrind run with --dump-instr=yes on the working tree's build (N
# calls), each instruction of its AVX2 build attributed by its inline chain
# (addr2line -f -i) to the phase of `substructure::solve_lanes` it belongs
# to, and counted by kind (arithmetic, moves, shuffles, other); the calls
# into libm (the RPY trig) apart. Needs python3, objdump and addr2line.
#
# Usage: scripts/instructions-report.sh [--no-before] [--goals] | --time | --phases
#   BASE=<commit>  N=<calls>  (defaults: merge-base HEAD main, 2000)
#   RUNS=<runs> CPU=<cpu>  (--time; defaults 25, 1)
#   VALGRIND=<path>  (default: valgrind on PATH; Debian 12's 3.19 cannot
#   decode every AVX encoding: see docs/latency.md for running 3.24 beside it)
#   --no-before: only the working tree; --goals: compare with issue 26's goals.
# Needs valgrind (apt-get install -y valgrind).
set -euo pipefail
cd "$(dirname "$0")/.."
root=$(pwd)
N=${N:-2000}
before=1
goals=0
phases=0
time=0
for a in "$@"; do
  case "$a" in
    --no-before) before=0 ;;
    --goals) goals=1 ;;
    --phases) phases=1 ;;
    --time) time=1 ;;
    *) echo "usage: $0 [--no-before] [--goals] | --time | --phases" >&2; exit 2 ;;
  esac
done
VALGRIND=${VALGRIND:-valgrind}
[ "$time" = 1 ] || command -v "$VALGRIND" >/dev/null || { echo "valgrind not found (apt-get install -y valgrind, or VALGRIND=path)" >&2; exit 4; }

# Instructions of `BIN N MODE ARGS...` (callgrind's total), or "x" when the
# run did not finish (valgrind stops a program at an instruction it cannot
# decode: 3.19 does not know every AVX encoding).
instructions() {
  local bin=$1 n=$2; shift 2
  local out
  out=$("$VALGRIND" --tool=callgrind --callgrind-out-file=/dev/null "$bin" "$n" "$@" 2>&1) || true
  if grep -q "Unrecognised instruction\|Process terminating" <<<"$out"; then
    echo "valgrind could not run '$*': $(grep -m1 'unhandled instruction bytes' <<<"$out")" >&2
    echo x
  else
    sed -n 's/.*Collected : //p' <<<"$out"
  fi
}

# Per call: (I(2N) - I(N)) / N ("n/a" when a run did not finish).
per_call() {
  local bin=$1 mode=$2; shift 2
  local a b
  a=$(instructions "$bin" "$N" "$mode" "$@")
  b=$(instructions "$bin" $((2 * N)) "$mode" "$@")
  if [ "$a" = x ] || [ "$b" = x ]; then echo n/a; else echo $(((b - a) / N)); fi
}

# The examples built at the tree $1 with target directory $2; prints the
# path of profile_solve and of profile_handler ("-" when the tree has none).
build() {
  (cd "$1" && CARGO_TARGET_DIR=$2 cargo build --release -q -p sgp-core --example profile_solve >&2)
  local handler=-
  if [ -f "$1/shared/ipc/examples/profile_handler.rs" ]; then
    (cd "$1" && CARGO_TARGET_DIR=$2 cargo build --release -q -p sgp-ipc --example profile_handler >&2)
    handler="$2/release/examples/profile_handler"
  fi
  echo "$2/release/examples/profile_solve $handler"
}

row() {
  local bin=$1 handler=$2
  # The window figure: N rounded to windows of 32.
  local w=$(( (N / 32) * 32 ))
  local inv fk fd win
  inv=$(per_call "$bin" inverse)
  fk=$(per_call "$bin" fk)
  fd=$(per_call "$bin" fd)
  a=$(instructions "$bin" "$w" window 32)
  b=$(instructions "$bin" $((2 * w)) window 32)
  if [ "$a" = x ] || [ "$b" = x ]; then win=n/a; else win=$(((b - a) / w)); fi
  local req=n/a
  if [ "$handler" != - ]; then
    a=$(instructions "$handler" "$N")
    b=$(instructions "$handler" $((2 * N)))
    if [ "$a" != x ] && [ "$b" != x ]; then req=$(((b - a) / N)); fi
  fi
  echo "$inv $fk $fd $win $req"
}

# Masked loads and stores (vmaskmovpd) in the AVX2 builds of the single
# solves and of the window, by objdump: the loop vectorizer folds the tail of
# a six-lane loop into them, and each is 18 micro-ops on Zen 3 (about 6
# cycles, against 1 for a plain store); callgrind counts one instruction.
# "-" where objdump is missing or the build has no such function.
masked() {
  local bin=$1 out=""
  for f in substructure10solve_avx2 forward_kinematics_avx2 forward_dynamics_avx2 solve_chunks_avx2; do
    local sym n=-
    sym=$(nm "$bin" 2>/dev/null | awk -v f="$f" '$3 ~ f {print $3; exit}')
    if [ -n "$sym" ] && command -v objdump >/dev/null; then
      n=$(objdump -d --no-show-raw-insn --disassemble="$sym" "$bin" | grep -c vmaskmov || true)
    fi
    out="$out $n"
  done
  echo "$out"
}

# The phase table of --phases (see the top): the function's own
# instructions by phase and kind, per call, then the calls out of it.
phases() {
  local bin=$1 tmp sym
  tmp=$(mktemp -d)
  # (awk reads all of nm's output: an early exit would fail the pipe.)
  sym=$(nm "$bin" | awk '$3 ~ /substructure10solve_avx2/ && !found {print $3; found = 1}')
  "$VALGRIND" --tool=callgrind --dump-instr=yes --callgrind-out-file="$tmp/cg" "$bin" "$N" inverse >/dev/null 2>&1
  objdump -d --no-show-raw-insn --disassemble="$sym" "$bin" >"$tmp/dis"
  grep -oE '^ +[0-9a-f]+:' "$tmp/dis" | tr -d ' :' | sed 's/^/0x/' | addr2line -f -i -a -e "$bin" >"$tmp/a2l"
  # profile_solve solves its 201 samples once before the N calls.
  python3 - "$tmp/cg" "$tmp/a2l" "$tmp/dis" $((N + 201)) <<'PY'
import collections, re, sys
cg, a2l, dis, calls = sys.argv[1], sys.argv[2], sys.argv[3], int(sys.argv[4])
# Self cost by instruction address in solve_avx2, and the inclusive cost
# of each function it calls.
cost, called, names = collections.Counter(), collections.Counter(), {}
addr, infn, callee, after_calls = 0, False, '', False
for line in open(cg):
    m = re.match(r'^(c?)fn=\((\d+)\)(?: (.*))?', line)
    if m:
        if m.group(3):
            names.setdefault(m.group(2), m.group(3))
        if m.group(1):
            callee = names.get(m.group(2), '')
        else:
            infn = names.get(m.group(2), '').endswith('substructure::solve_avx2')
        continue
    if line.startswith('calls='):
        after_calls = True
        continue
    f = line.split()
    if not f or f[0][0] not in '0123456789+-*':
        continue
    if f[0].startswith('0x'):
        addr = int(f[0], 16)
    elif f[0][0] in '+-':
        addr += int(f[0])
    if infn and len(f) >= 3:
        if after_calls:
            called[callee] += int(f[2])
        else:
            cost[addr] += int(f[2])
    after_calls = False
# The inline chain of every address, innermost first: (function, file:line).
chains, cur = {}, None
lines = [l.rstrip('\n') for l in open(a2l)]
i = 0
while i < len(lines):
    if lines[i].startswith('0x'):
        cur = int(lines[i], 16)
        chains[cur] = []
        i += 1
    else:
        # The name without its generic arguments (solve_lanes<true>).
        name = re.sub(r'<.*>$', '', lines[i])
        # Inverse6::compute_in chooses the elimination of its build.
        name = 'compute_lanes' if name == 'compute_in' else name
        chains[cur].append((name, lines[i + 1].split(' (discrim')[0].rsplit('/', 1)[-1]))
        i += 2
def outer(chain):
    # The function inlined into solve_lanes, the one inlined into that, and
    # the line of solve_lanes.
    for j, (fn, loc) in enumerate(chain):
        if fn == 'solve_lanes':
            line = loc.split(':')[-1]
            return (chain[j - 1][0] if j > 0 else '', chain[j - 2][0] if j > 1 else '', int(line) if line.isdigit() else 0)
    return None
def first_line(name):
    return min((o[2] for o in map(outer, chains.values()) if o and o[0] == name), default=0)
dyn_line, inv_line, solve_line = first_line('limb_dynamics'), first_line('compute_lanes'), first_line('solve')
PHASES = [
    ('check_finite', 'ik: input check (check_finite)'),
    ('platform_motion', 'ik: platform motion (RPY trig calls, A_P, Q, dQ/dt, omega, alpha)'),
    ('limb_kinematics', 'ik: limb kinematics (lane loop)'),
    ('check_limbs', 'ik: limb checks (check_limbs)'),
    ('limb_dynamics', 'limb dynamics (lane loop)'),
    ('system', 'system build: moment, arms, torques, column sums, rhs'),
    ('compute_lanes', 'inverse: Gauss-Jordan (Inverse6::compute_in)'),
    ('condition', 'condition number and its threshold'),
    ('solve', 'axial forces X (P b) (Inverse6::solve)'),
    ('out', 'tau, lambda, finiteness, copy to the solution'),
    ('glue', 'entry, exit, dispatch, error paths'),
]
def phase(chain):
    o = outer(chain)
    if not o:
        return 'glue'
    fn, inner, line = o
    if fn == 'inverse_kinematics':
        return inner if inner in ('check_finite', 'platform_motion', 'limb_kinematics', 'check_limbs') else 'glue'
    if fn in ('limb_dynamics', 'compute_lanes', 'solve'):
        return fn
    if inv_line < line < solve_line:
        return 'condition'
    if dyn_line < line < inv_line:
        return 'system'
    return 'out' if line > solve_line else 'glue'
ops = {}
for l in open(dis):
    m = re.match(r'\s+([0-9a-f]+):\s+(\S+)', l)
    if m:
        ops[int(m.group(1), 16)] = m.group(2)
def kind(op):
    if re.match(r'v(mul|sub|add|div|sqrt|max|min)[sp]d', op):
        return 0
    if re.match(r'v?(mov|broadcast)', op):
        return 1
    if re.match(r'v(insert|extract|unpck|shuf|blend|perm)', op):
        return 2
    return 3
by = collections.defaultdict(lambda: [0, 0, 0, 0])
for a, c in cost.items():
    by[phase(chains.get(a, []))][kind(ops.get(a, ''))] += c
total = sum(sum(v) for v in by.values())
print('%7s %6s %6s %6s %6s %6s  %s' % ('instr.', 'share', 'arith', 'moves', 'shuf.', 'other', 'phase'))
for key, label in PHASES:
    v = by.get(key, [0, 0, 0, 0])
    print('%7.0f %5.1f%% %6.0f %6.0f %6.0f %6.0f  %s' % (sum(v) / calls, 100 * sum(v) / max(total, 1), *(x / calls for x in v), label))
print('%7.0f %34s  in solve_avx2 itself' % (total / calls, ''))
for fn, c in called.most_common():
    print('%7.0f %34s  in calls to %s' % (c / calls, '', fn))
print('%7.0f %34s  in all' % ((total + sum(called.values())) / calls, ''))
PY
  rm -rf "$tmp"
}

if [ "$phases" = 1 ]; then
  (cd "$root" && cargo build --release -q -p sgp-core --example profile_solve >&2)
  bin="${CARGO_TARGET_DIR:-$root/target}/release/examples/profile_solve"
  echo "the inverse solve's instructions per call by phase (callgrind --dump-instr=yes, profile_solve $N inverse, case 1, tsai2000, AVX2 build)"
  echo "cpu: $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2- | sed 's/^ //'); $(date -u '+%Y-%m-%d %H:%M UTC'); $(git rev-parse --short HEAD)$(git diff --quiet HEAD -- shared || echo +)"
  echo "arith: vector and scalar add, sub, mul, div, sqrt, max, min; moves: loads, stores, spills, broadcasts; shuf.: inserts, extracts, unpacks, shuffles, blends, permutes"
  phases "$bin"
  exit 0
fi

read -r after_bin after_handler <<<"$(build "$root" "${CARGO_TARGET_DIR:-$root/target}")"
[ "$time" = 1 ] || after=$(row "$after_bin" "$after_handler")

if [ "$before" = 1 ] || [ "$time" = 1 ]; then
  BASE=${BASE:-$(git merge-base HEAD main)}
  base_dir="$root/target/instructions-base"
  mkdir -p "$base_dir"
  # A worktree left by an earlier run that stopped halfway goes first.
  git worktree remove --force "$base_dir/src" 2>/dev/null || rm -rf "$base_dir/src"
  git worktree prune
  git worktree add -q --detach "$base_dir/src" "$BASE"
  trap 'git worktree remove --force "$base_dir/src" 2>/dev/null || true; git worktree prune' EXIT
  # Seed its target directory once with this tree's release build: the
  # dependencies are the same crates and need no rebuild.
  if [ ! -d "$base_dir/target/release" ] && [ -d "${CARGO_TARGET_DIR:-$root/target}/release" ]; then
    mkdir -p "$base_dir/target"
    cp -a "${CARGO_TARGET_DIR:-$root/target}/release" "$base_dir/target/release"
  fi
  read -r before_bin before_handler <<<"$(build "$base_dir/src" "$base_dir/target")"
  if [ "$time" = 1 ]; then
    RUNS=${RUNS:-25}
    CPU=${CPU:-1}
    echo "ns per call (profile_solve 100000 KIND on CPU $CPU, case 1, tsai2000; the builds alternating $RUNS times: least / first quartile / median)"
    echo "cpu: $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2- | sed 's/^ //'); $(date -u '+%Y-%m-%d %H:%M UTC'); load $(cut -d' ' -f1-3 /proc/loadavg)"
    fmt='%-10s %-24s %-24s %s\n'
    printf "$fmt" "" "before ($(git rev-parse --short "$BASE"))" "after ($(git rev-parse --short HEAD)$(git diff --quiet HEAD -- shared || echo +))" "after/before (quartiles)"
    for kind in inverse fk fd; do
      b="" a=""
      for _ in $(seq "$RUNS"); do
        b="$b $(taskset -c "$CPU" "$before_bin" 100000 "$kind" | sed -n 's/.*, \([0-9]*\) ns per call.*/\1/p')"
        a="$a $(taskset -c "$CPU" "$after_bin" 100000 "$kind" | sed -n 's/.*, \([0-9]*\) ns per call.*/\1/p')"
      done
      stats() { tr ' ' '\n' <<<"$1" | grep . | sort -n | awk '{v[NR]=$1} END {printf "%d / %d / %d %d", v[1], v[int((NR+3)/4)], v[int((NR+1)/2)], v[int((NR+3)/4)]}'; }
      read -r b1 _ b2 _ b3 bq <<<"$(stats "$b")"
      read -r a1 _ a2 _ a3 aq <<<"$(stats "$a")"
      printf "$fmt" "$kind" "$b1 / $b2 / $b3" "$a1 / $a2 / $a3" "$(awk -v a="$aq" -v b="$bq" 'BEGIN {printf "%.2fx", a / b}')"
      [ "$kind" = inverse ] && inverse_q="$bq $aq"
    done
    # The host's speed: the dense 24x24 route of the working tree (code
    # unchanged since 2026-12-15), case 1, 10,000 calls per run, RUNS runs;
    # then each build's first quartile of the inverse solve over the dense
    # route's (a ratio that a slower or faster host leaves nearly alone).
    y=""
    for _ in $(seq "$RUNS"); do
      y="$y $(taskset -c "$CPU" "$after_bin" 10000 dense | sed -n 's/.*, \([0-9]*\) ns per call.*/\1/p')"
    done
    read -r y1 _ y2 _ y3 yq <<<"$(stats "$y")"
    read -r ib ia <<<"$inverse_q"
    printf "$fmt" "dense" "(the yardstick)" "$y1 / $y2 / $y3" "inverse/dense: $(awk -v b="$ib" -v a="$ia" -v y="$yq" 'BEGIN {printf "%.4f before, %.4f after", b / y, a / y}')"
    exit 0
  fi
  before_row=$(row "$before_bin" "$before_handler")
  before_masked=$(masked "$before_bin")
fi
after_masked=$(masked "$after_bin")

echo "instructions per call (callgrind, profile_solve, case 1, tsai2000, release build; N = $N and $((2 * N)))"
echo "cpu: $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2- | sed 's/^ //'); $(date -u '+%Y-%m-%d %H:%M UTC')"
fmt='%-28s %10s %10s %10s %14s %16s\n'
printf "$fmt" "" "inverse" "fk warm" "fd" "window/sample" "handler/request"
if [ "$before" = 1 ]; then
  read -r i k d w q <<<"$before_row"
  printf "$fmt" "before ($(git rev-parse --short "$BASE"))" "$i" "$k" "$d" "$w" "$q"
fi
read -r i k d w q <<<"$after"
printf "$fmt" "after ($(git rev-parse --short HEAD)$(git diff --quiet HEAD -- shared || echo +))" "$i" "$k" "$d" "$w" "$q"
if [ "$goals" = 1 ]; then
  printf "$fmt" "goal (issue 26)" "<= 2500" "<= 5000" "<= 6000" "-" "-"
fi
echo
echo "masked loads and stores (vmaskmovpd) in the AVX2 builds (objdump of profile_solve):"
fmt2='%-28s %10s %10s %10s %14s\n'
printf "$fmt2" "" "inverse" "fk" "fd" "window"
if [ "$before" = 1 ]; then
  read -r i k d w <<<"$before_masked"
  printf "$fmt2" "before ($(git rev-parse --short "$BASE"))" "$i" "$k" "$d" "$w"
fi
read -r i k d w <<<"$after_masked"
printf "$fmt2" "after" "$i" "$k" "$d" "$w"
