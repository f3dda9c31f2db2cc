#!/usr/bin/env bash
# Compares the maze dispatch bench (modules/core/benches/maze_dispatch.rs) of two commits:
# builds each commit's bench binary in a worktree of its own, then runs the two binaries in
# alternation and prints, per commit, the medians of the graph and hand-written times per step
# and of their ratio (each run measures its own ratio, so a slow moment of the machine
# affects both of its numbers alike), and the first and third quartiles of the ratio.
#
#   scripts/maze-dispatch-compare.sh BEFORE AFTER [RUNS]
#
# RUSTFLAGS is passed to both builds, e.g. RUSTFLAGS="-C llvm-args=-align-loops=64" to give
# both the same loop alignment (the bench's time depends on where its loops fall; see
# docs/performance.md). With `callgrind`, also prints each binary's instructions per step.
set -euo pipefail
cd "$(dirname "$0")/.."
before=${1:?usage: $0 BEFORE AFTER [RUNS]}
after=${2:?usage: $0 BEFORE AFTER [RUNS]}
runs=${3:-20}
work=$(mktemp -d)
trap 'for c in "$work"/src-*; do git worktree remove --force "$c" 2>/dev/null || true; done; rm -rf "$work"' EXIT

build() {
  local commit=$1 name=$2
  git worktree add --detach --quiet "$work/src-$name" "$commit"
  (cd "$work/src-$name" && CARGO_TARGET_DIR="$work/target-$name" \
    cargo bench -p skyrs-modules-core --bench maze_dispatch --no-run --quiet 2>&1 |
    grep -v '^ *Executable' >&2 || true)
  find "$work/target-$name/release/deps" -maxdepth 1 -type f -name 'maze_dispatch-*' \
    ! -name '*.d' -print -quit
}
bin_before=$(build "$before" before)
bin_after=$(build "$after" after)

for _ in $(seq "$runs"); do
  for side in before after; do
    bin=bin_$side
    "${!bin}" 2>&1 | awk -v s="$side" '
      /graph run:/ {g = $(NF - 3)} /hand-written loop:/ {h = $(NF - 3)} /ratio/ {r = $NF}
      END {gsub(/\(/, "", g); gsub(/\(/, "", h); print s, g, h, r}'
  done
done | python3 -c '
import statistics, sys
rows = {}
for line in sys.stdin:
    side, g, h, r = line.split()
    rows.setdefault(side, []).append((float(g), float(h), float(r)))
for side in ("before", "after"):
    v = rows[side]
    q1, _, q3 = statistics.quantiles([x[2] for x in v], n=4)
    print(f"{side:6}  runs {len(v)}  graph {statistics.median(x[0] for x in v):.1f} ns/step  "
          f"hand {statistics.median(x[1] for x in v):.1f} ns/step  "
          f"ratio {statistics.median(x[2] for x in v):.3f} (quartiles {q1:.3f}-{q3:.3f})")
'

if command -v valgrind >/dev/null 2>&1; then
  for side in before after; do
    bin=bin_$side
    out="$work/callgrind-$side"
    SKYRS_BENCH_ONLY=graph valgrind --tool=callgrind --callgrind-out-file="$out" \
      --toggle-collect='*run_graph*' "${!bin}" >/dev/null 2>&1
    steps=$("${!bin}" 2>&1 | sed -n 's/.* \([0-9]*\) steps per run.*/\1/p')
    repeats=$("${!bin}" 2>&1 | sed -n 's/.* \([0-9]*\) repeats each.*/\1/p')
    total=$(callgrind_annotate "$out" 2>/dev/null | awk '/PROGRAM TOTALS/ {gsub(",", "", $1); print $1}')
    echo "$side  graph instructions per step: $(python3 -c "print(f'{$total / $repeats / $steps:.1f}')")"
  done
fi
