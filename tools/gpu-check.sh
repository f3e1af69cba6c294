#!/usr/bin/env bash
# GPU readiness in one run: on whatever Vulkan GPU the machine has, list the devices, run the
# test suite and the device benches on it, and write one JSON of the results. Under 8 minutes.
#
#   bash tools/gpu-check.sh [BUILD] [OUT.json]      (defaults: build, gpu-check.json)
#
# BUILD is a build folder made by the README's command (pomona, tests/pomona_tests,
# bench/pomona-bench). Without those binaries and with cmake present, it builds them first.
# The GPU is the best non-CPU Vulkan device `pomona devices --json` lists; POMONA_DEVICE picks
# another. Exits 2 when there is no GPU, after writing the device list. A machine without the
# project's libraries runs it from a folder made by `tools/gpu-check.sh --pack BUILD DIR`
# (the binaries with the shared libraries they load, minus the C library and the Vulkan loader).
set -uo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)

if [[ "${1:-}" == "--pack" ]]; then
  build=${2:?usage: gpu-check.sh --pack BUILD DIR} dir=${3:?usage: gpu-check.sh --pack BUILD DIR}
  mkdir -p "$dir/build/tests" "$dir/build/bench" "$dir/lib" "$dir/tools"
  cp "$build/pomona" "$dir/build/" && cp "$build/tests/pomona_tests" "$dir/build/tests/" &&
    cp "$build/bench/pomona-bench" "$dir/build/bench/" && cp "$0" "$dir/tools/gpu-check.sh" || exit 1
  cp -r "$here/models" "$dir/" 2>/dev/null || true
  for bin in "$build/pomona" "$build/tests/pomona_tests" "$build/bench/pomona-bench"; do
    ldd "$bin" | awk '/=> \// {print $3}' | grep -vE '/(libc|libm|libpthread|libdl|librt|ld-linux[^/]*|libvulkan)\.so' |
      while read -r lib; do cp -nL "$lib" "$dir/lib/"; done
  done
  du -sh "$dir"
  exit 0
fi

build=${1:-build} out=${2:-gpu-check.json}
start=$(date +%s)
[[ -d "$build/../lib" ]] && export LD_LIBRARY_PATH="$(cd "$build/../lib" && pwd)${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}"
if [[ ! -x "$build/pomona" || ! -x "$build/tests/pomona_tests" ]] && command -v cmake > /dev/null; then
  cmake -S "$here" -B "$build" -DCMAKE_BUILD_TYPE=Release > /dev/null && cmake --build "$build" -j"$(nproc)" > /dev/null ||
    { echo "gpu-check: build failed" >&2; exit 1; }
fi
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT

"$build/pomona" devices --json > "$tmp/devices.json" 2> "$tmp/devices.err" ||
  { echo "gpu-check: pomona devices failed: $(head -1 "$tmp/devices.err")" >&2; exit 1; }
# The best GPU: discrete before integrated before virtual (`pomona devices --json` order kept).
gpu=${POMONA_DEVICE:-}
if [[ -z "$gpu" ]]; then
  for kind in discrete integrated virtual; do
    gpu=$(tr -d "\n" < "$tmp/devices.json" | grep -o "\"name\": *\"[^\"]*\"[^}]*\"type\": *\"$kind\"" | head -1 |
          sed 's/"name": *"\([^"]*\)".*/\1/')
    [[ -n "$gpu" ]] && break
  done
fi
json() {  # the combined result, whatever ran
  {
    echo "{\"gpu\": \"${gpu}\", \"seconds\": $(( $(date +%s) - start )),"
    echo "\"devices\": $(cat "$tmp/devices.json"),"
    echo "\"tests\": $( [[ -s "$tmp/tests.json" ]] && cat "$tmp/tests.json" || echo null),"
    echo "\"tests_exit\": ${tests_rc:-null},"
    echo "\"bench\": $( [[ -s "$tmp/bench.json" ]] && cat "$tmp/bench.json" || echo null),"
    echo "\"bench_exit\": ${bench_rc:-null}}"
  } > "$out.tmp" && mv "$out.tmp" "$out"
}
if [[ -z "$gpu" ]]; then
  json
  echo "gpu-check: no Vulkan GPU on this machine (devices in $out)" >&2
  exit 2
fi
echo "gpu-check: on $gpu" >&2
export POMONA_DEVICE="$gpu"
# Tests: every op and pipeline test on the GPU (the suite's Vulkan side follows POMONA_DEVICE);
# the long synthetic-orchard runs are left to CI.
POMONA_VALIDATION=${POMONA_VALIDATION:-1} timeout 300 "$build/tests/pomona_tests" \
  --gtest_filter="${GPU_CHECK_TESTS:--Calibration.*:GrowthSynthetic.*}" --gtest_output=json:"$tmp/tests.json" > "$tmp/tests.log" 2>&1
tests_rc=$?
tail -3 "$tmp/tests.log" >&2
# Benches: each op and the matcher on the GPU (the native rows beside them for the ratio).
timeout 150 "$build/bench/pomona-bench" --benchmark_filter="${GPU_CHECK_BENCH:-vulkan|native}" --benchmark_min_time=0.05 \
  --benchmark_format=json > "$tmp/bench.json" 2> "$tmp/bench.err"
bench_rc=$?
json
echo "gpu-check: tests exit $tests_rc, bench exit $bench_rc, $(( $(date +%s) - start )) s; results in $out" >&2
[[ $tests_rc -eq 0 && $bench_rc -eq 0 ]]
