#!/usr/bin/env bash
# Compares the maze dispatch bench (modules/core/benches/maze_dispatch.rs) of two commits:
# builds each commit's bench binary in a worktree of its own, then runs the two binaries in
# alternation and prints, per commit, the medians of the graph and hand-written times per step
# and of their ratio (each run measures its own ratio, so a slow moment of the machine
# affects both of its numbers alike), and the first and third quartiles of each. Also per run:
# the overhead, the graph's time minus the hand-written loop's, which leaves out how fast the
# algorithm code both share happens to run in each build (its time differs between builds of
# the same source, with where its loops fall), and after/before of each median.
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
def summary(values, fmt):
    q1, _, q3 = statistics.quantiles(values, n=4)
    m = statistics.median(values)
    return m, f"{m:{fmt}} ({q1:{fmt}}-{q3:{fmt}})"
medians = {}
print("medians over runs (quartiles); ns per step; overhead = graph - hand-written of one run")
for side in ("before", "after"):
    v = rows[side]
    cols = [summary([x[0] for x in v], ".1f"), summary([x[1] for x in v], ".1f"),
            summary([x[0] - x[1] for x in v], ".1f"), summary([x[2] for x in v], ".3f")]
    medians[side] = [c[0] for c in cols]
    print(f"{side:6}  runs {len(v)}  graph {cols[0][1]}  hand {cols[1][1]}  "
          f"overhead {cols[2][1]}  ratio {cols[3][1]}")
b, a = medians["before"], medians["after"]
print(f"after / before  graph {a[0] / b[0]:.3f}  hand {a[1] / b[1]:.3f}  overhead {a[2] / b[2]:.3f}  "
      f"ratio {a[3] / b[3]:.3f}")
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
