#!/usr/bin/env bash
# Runs the op tests over many seeds and prints, per test, the worst error / tolerance seen
# (a ratio near 1 means the tolerance is about to be hit on some device or seed).
#   bash tools/margin-sweep.sh [BUILD_DIR] [SEEDS] [GTEST_FILTER]
# Set POMONA_STAGED=1 to sweep the discrete-GPU memory path instead.
set -euo pipefail
build=${1:-build}
seeds=${2:-20}
filter=${3:-'DeviceTest.*:StagedTest.*'}
log=$(mktemp)
trap 'rm -f "$log"' EXIT
for ((s = 1; s <= seeds; ++s)); do
  POMONA_VALIDATION=1 POMONA_TEST_SEED=$s POMONA_MARGIN_LOG=$log \
    "$build/tests/pomona_tests" --gtest_filter="$filter" --gtest_brief=1 > /dev/null ||
    echo "seed $s: a test failed (rerun with POMONA_TEST_SEED=$s)"
done
echo "worst error / tolerance over $seeds seeds ($(wc -l < "$log") comparisons):"
awk -F'\t' '{ r = $2 / $3; if (!($1 in w) || r > w[$1]) { w[$1] = r; e[$1] = $2; t[$1] = $3 } }
  END { for (k in w) printf "%-70s %8.3f  (error %s, tolerance %s)\n", k, w[k], e[k], t[k] }' "$log" | sort -k2 -rn
