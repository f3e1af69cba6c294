#!/usr/bin/env bash
# Fuzz every file reader with libFuzzer (clang, ASan + UBSan).
#
# Usage:
#   tools/fuzz.sh [BUILD_DIR] [-n RUNS] [-j JOBS] [--no-build] [READER...]
#
#   BUILD_DIR   build folder for the fuzz configuration (default build-fuzz); it is configured
#               with CC=clang CXX=clang++ -DPOMONA_FUZZ=ON, which builds only tests/fuzz
#               (no Vulkan, glslang or PCL), and built with JOBS (default 2) jobs.
#   -n RUNS     executions per target (default 1000000), libFuzzer's -runs=RUNS
#   READER      any of: camera_info capture_json labels masks pairs pfm ply safetensors
#               synth_params trackplant (default: all of them, one after another)
#
# Each target fuzz_<reader> runs over tests/fuzz/corpus/<reader> with tests/fuzz/<reader>.dict
# (when there is one), inputs of up to 4 KiB, and the limits that define a bug here:
# -timeout=1 (s per input), -rss_limit_mb=2048, -malloc_limit_mb=1024. New inputs go to
# BUILD_DIR/fuzz-new/<reader>; then corpus and new inputs are merged back into the corpus
# folder (-set_cover_merge=1 on edge coverage; hand-named seeds and regress-* inputs always
# stay), so the corpus stays small and is the state: rerunning resumes from it, and an
# interrupted run's new inputs are merged at the start of the next. A crash, sanitizer report,
# timeout or out-of-memory input is written to BUILD_DIR/fuzz-artifacts/<reader>/ (copy it into
# the corpus as regress-<what> once the reader is fixed). At the end a table gives reader,
# executions, crashes and seconds (also in BUILD_DIR/fuzz-summary.txt); the exit status is 1
# if anything crashed. Targets run one after another, never in parallel.
#
# Examples:
#   tools/fuzz.sh                          # build, then 1M executions of every target
#   tools/fuzz.sh build-fuzz -n 200000 ply pfm
#   cd build-fuzz && ctest -R Fuzz.Replay  # replay the kept corpora (seconds)
set -euo pipefail

ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
ALL_READERS=(camera_info capture_json labels masks pairs pfm ply png_rows safetensors synth_params trackplant)

is_reader() {
  local r
  for r in "${ALL_READERS[@]}"; do [[ $r == "$1" ]] && return 0; done
  return 1
}

BUILD=build-fuzz
if [[ $# -gt 0 && $1 != -* ]] && ! is_reader "$1"; then
  BUILD=$1
  shift
fi
RUNS=1000000
JOBS=2
DO_BUILD=1
READERS=()
while [[ $# -gt 0 ]]; do
  case $1 in
    -n) RUNS=$2; shift 2 ;;
    -j) JOBS=$2; shift 2 ;;
    --no-build) DO_BUILD=0; shift ;;
    -h|--help) awk 'NR > 1 && !/^#/ { exit } NR > 1 { sub(/^# ?/, ""); print }' "${BASH_SOURCE[0]}"; exit 0 ;;
    *)
      is_reader "$1" || { echo "fuzz.sh: unknown reader '$1' (known: ${ALL_READERS[*]})" >&2; exit 2; }
      READERS+=("$1"); shift ;;
  esac
done
[[ ${#READERS[@]} -gt 0 ]] || READERS=("${ALL_READERS[@]}")
[[ $BUILD = /* ]] || BUILD=$ROOT/$BUILD

if [[ $DO_BUILD = 1 ]]; then
  CC=clang CXX=clang++ cmake -S "$ROOT" -B "$BUILD" -DPOMONA_FUZZ=ON >/dev/null
  cmake --build "$BUILD" -j "$JOBS"
fi

LIMITS=(-rss_limit_mb=2048 -malloc_limit_mb=1024)
# Minimises corpus $2 together with new inputs in folder $3, using target $1. Named inputs
# (hand-written seeds, regress-* crash inputs: any name that is not libFuzzer's 40-hex-digit
# SHA-1) are always kept; of the rest, only a minimal set covering the same edges (libFuzzer's
# -set_cover_merge=1 -use_counters=0) stays, which keeps each corpus small. The corpus changes
# only once the merge has succeeded, so an interrupted run loses nothing.
minimise() {
  local bin=$1 corpus=$2 new=$3 log=$4 min
  min=$BUILD/fuzz-min/$(basename "$new")
  rm -rf "$min"
  mkdir -p "$min"
  local f
  for f in "$corpus"/*; do
    [[ -f $f && ! $(basename "$f") =~ ^[0-9a-f]{40}$ ]] && cp "$f" "$min/"
  done
  if ! "$bin" -set_cover_merge=1 -use_counters=0 -timeout=5 "${LIMITS[@]}" "$min" "$corpus" "$new" >>"$log" 2>&1; then
    echo "fuzz.sh: minimising $corpus failed (see $log); corpus and $new kept as they are" >&2
    return 0
  fi
  for f in "$corpus"/*; do
    [[ $(basename "$f") =~ ^[0-9a-f]{40}$ && ! -e $min/$(basename "$f") ]] && rm -f "$f"
  done
  for f in "$min"/*; do
    [[ $(basename "$f") =~ ^[0-9a-f]{40}$ && ! -e $corpus/$(basename "$f") ]] && cp "$f" "$corpus/"
  done
  rm -rf "$min"
  find "$new" -maxdepth 1 -type f -delete
}

SUMMARY=$BUILD/fuzz-summary.txt
printf '%-14s %12s %8s %9s\n' reader executions crashes seconds | tee "$SUMMARY"
status=0
for r in "${READERS[@]}"; do
  bin=$BUILD/tests/fuzz/fuzz_$r
  corpus=$ROOT/tests/fuzz/corpus/$r
  new=$BUILD/fuzz-new/$r
  art=$BUILD/fuzz-artifacts/$r
  log=$BUILD/fuzz-logs/$r.log
  mkdir -p "$corpus" "$new" "$art" "$(dirname "$log")"
  : >"$log"
  # Inputs left over from an interrupted run first.
  if [[ -n $(find "$new" -maxdepth 1 -type f | head -1) ]]; then minimise "$bin" "$corpus" "$new" "$log"; fi
  dict=()
  [[ -f $ROOT/tests/fuzz/$r.dict ]] && dict=(-dict="$ROOT/tests/fuzz/$r.dict")
  before=$(find "$art" -type f | wc -l)
  t0=$(date +%s.%N)
  rc=0
  "$bin" -runs="$RUNS" -max_len=4096 -timeout=1 "${LIMITS[@]}" "${dict[@]}" -print_final_stats=1 \
    -artifact_prefix="$art/" "$new" "$corpus" >>"$log" 2>&1 || rc=$?
  t1=$(date +%s.%N)
  execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -1)
  [[ -n $execs ]] || execs=$(sed -n 's/^Done \([0-9]*\) runs.*/\1/p' "$log" | tail -1)
  [[ -n $execs ]] || execs=$(grep -o '^#[0-9]*' "$log" | tail -1 | tr -d '#')
  crashes=$(( $(find "$art" -type f | wc -l) - before ))
  [[ $rc -ne 0 && $crashes -eq 0 ]] && crashes=1
  minimise "$bin" "$corpus" "$new" "$log"
  [[ $crashes -eq 0 ]] || status=1
  printf '%-14s %12s %8d %9.0f\n' "$r" "${execs:-?}" "$crashes" "$(awk "BEGIN { print $t1 - $t0 }")" | tee -a "$SUMMARY"
  if [[ $crashes -ne 0 ]]; then
    grep -m3 -E 'ERROR:|runtime error:|==ERROR|Test unit written' "$log" | sed 's/^/    /' || true
  fi
done
echo "corpus: $(du -sh --apparent-size "$ROOT/tests/fuzz/corpus" | cut -f1) in $(find "$ROOT/tests/fuzz/corpus" -type f | wc -l) files; logs in $BUILD/fuzz-logs"
exit $status
