#!/usr/bin/env bash
# The GPU check: on whatever Vulkan GPU a machine has, run the lean core's tests (every op against
# its host reference on the device and the native backend, the runtime, the shipped fruitlet
# model's golden pairs) and its benches (ops, GEMMs beside Eigen, sparse convolutions, the shape
# encoder, the matcher), and write one JSON of the results, whatever stage fails.
#
#   bash tools/gpu-check.sh --pack BUILD DIR   pack what travels into DIR (at most 32 MiB)
#   bash DIR/tools/gpu-check.sh [OUT.json]     run a pack (default OUT: DIR/gpu-check.json)
#   bash tools/gpu-check.sh BUILD [OUT.json]   run from a build tree (default OUT: gpu-check.json)
#
# The pack is the core's binaries (pomona-core-tests, pomona-core-bench, pomona-core-info), the
# libraries they load beyond the C/C++ runtime and the Vulkan loader (libpomona_core, Google
# Benchmark's), the fruitlet model with its golden file and shared encoder, and, compressed,
# the Khronos validation layer when it fits. It needs only a Vulkan loader and driver where it
# runs; paths are found at run time. The native backend there runs Eigen's GEMMs (no OpenBLAS;
# the JSON's info.native_gemm says which).
#
# The device is the best Vulkan one (discrete, integrated, virtual GPU): without a GPU it writes
# the device list and exits 2, unless POMONA_DEVICE names a device (POMONA_DEVICE=llvmpipe: CI).
# Validation is on for the tests where the layer loads (GPU_CHECK_VALIDATION=0|1 forces it; the
# JSON says which), off for the benches. Exit 0 when every stage passed: no test failed, and no test was skipped but for a
# capability the device lacks.
set -uo pipefail
self=$(cd "$(dirname "$0")" && pwd)/$(basename "$0")
max_pack_bytes=$((32 * 1024 * 1024))

# Libraries every machine that runs Vulkan has: left out of the pack.
system_lib='/(libc|libm|libstdc\+\+|libgcc_s|libvulkan|libpthread|libdl|librt|ld-linux[^/]*)\.so'

pack() {
  local build=$1 dir=$2
  local tests="$build/tests/pomona_core_tests" bench="$build/bench/pomona-core-bench" info="$build/pomona-core-info"
  for f in "$tests" "$bench" "$info"; do
    [[ -x "$f" ]] || { echo "gpu-check --pack: $f is missing (build the pomona_core_tests, pomona_core_bench and pomona_core_info targets)" >&2; return 1; }
  done
  local models="$build/share/pomona/models"
  for m in pomona_assoc.safetensors pomona_assoc.golden.safetensors; do
    [[ -f "$models/$m" ]] || { echo "gpu-check --pack: $models/$m is missing" >&2; return 1; }
  done
  rm -rf "$dir" && mkdir -p "$dir/bin" "$dir/lib" "$dir/tools" "$dir/share/pomona/models" || return 1
  strip --strip-unneeded -o "$dir/bin/pomona-core-tests" "$tests" &&
    strip --strip-unneeded -o "$dir/bin/pomona-core-bench" "$bench" &&
    strip --strip-unneeded -o "$dir/bin/pomona-core-info" "$info" || return 1
  local lib
  for bin in "$tests" "$bench" "$info"; do
    ldd "$bin" | awk '/=> \// {print $3}' | grep -vE "$system_lib" | while read -r lib; do
      case $(basename "$lib") in
        libpomona_core.so*|libbenchmark.so*) [[ -f "$dir/lib/$(basename "$lib")" ]] || strip --strip-unneeded -o "$dir/lib/$(basename "$lib")" "$(readlink -f "$lib")" ;;
        *) echo "gpu-check --pack: $bin loads $lib, which the lean core must not need" >&2; exit 1 ;;
      esac
    done || return 1
  done
  cp "$models/pomona_assoc.safetensors" "$models/pomona_assoc.golden.safetensors" "$dir/share/pomona/models/" || return 1
  # The shared shape encoder the fruitlet model loads from beside itself.
  [[ -f "$models/pomona_shape_encoder.safetensors" ]] && cp "$models/pomona_shape_encoder.safetensors" "$dir/share/pomona/models/"
  cp "$self" "$dir/tools/gpu-check.sh" || return 1
  # The validation layer, gzip'd, where it fits: the GPU machine has only a loader and a driver.
  local layer json
  # The one the system's loader would load (ld.so's cache), not another program's private copy
  # (chromium ships its own, newer one in /usr/lib/chromium, which aborts at our exit).
  layer=$(ldconfig -p 2>/dev/null | awk '$1 == "libVkLayer_khronos_validation.so" {print $NF; exit}')
  [[ -n "$layer" ]] || layer=$(ls "/usr/lib/$(uname -m)-linux-gnu/libVkLayer_khronos_validation.so" 2>/dev/null)
  json=$(ls /usr/share/vulkan/explicit_layer.d/VkLayer_khronos_validation.json 2>/dev/null | head -1)
  if [[ -n "$layer" && -n "$json" ]] && command -v gzip > /dev/null; then
    mkdir -p "$dir/layers"
    gzip -9c "$layer" > "$dir/layers/libVkLayer_khronos_validation.so.gz"
    sed 's|"library_path": *"[^"]*"|"library_path": "./libVkLayer_khronos_validation.so"|' "$json" > "$dir/layers/VkLayer_khronos_validation.json"
    if (( $(du -sb "$dir" | cut -f1) > max_pack_bytes )); then
      echo "gpu-check --pack: the validation layer does not fit in 32 MiB; packed without it" >&2
      rm -rf "$dir/layers"
    fi
  fi
  {
    echo "Pomona GPU-check pack: bash tools/gpu-check.sh [OUT.json] from this folder."
    echo "source: $(git -C "$(dirname "$self")/.." rev-parse HEAD 2>/dev/null || echo unknown)"
    (cd "$dir" && find . -type f ! -name PACK.txt -printf '%s\t%p\n' | sort -k2)
  } > "$dir/PACK.txt"
  local bytes
  bytes=$(du -sb "$dir" | cut -f1)
  if (( bytes > max_pack_bytes )); then
    echo "gpu-check --pack: $dir is $bytes bytes, over 32 MiB" >&2
    return 1
  fi
  echo "gpu-check --pack: $dir, $bytes bytes" >&2
}

if [[ "${1:-}" == "--pack" ]]; then
  [[ $# -eq 3 ]] || { echo "usage: gpu-check.sh --pack BUILD DIR" >&2; exit 64; }
  pack "$2" "$3"
  exit $?
fi

# --- the run: from a pack (this script in DIR/tools) or from a build tree ---
root=$(dirname "$(dirname "$self")")
if [[ -x "$root/bin/pomona-core-tests" && ( $# -eq 0 || "${1:-}" == *.json ) ]]; then
  packed=true bin_tests="$root/bin/pomona-core-tests" bin_bench="$root/bin/pomona-core-bench" bin_info="$root/bin/pomona-core-info"
  out=${1:-$root/gpu-check.json}
  export LD_LIBRARY_PATH="$root/lib${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}"
else
  build=${1:-build}
  packed=false bin_tests="$build/tests/pomona_core_tests" bin_bench="$build/bench/pomona-core-bench" bin_info="$build/pomona-core-info"
  out=${2:-gpu-check.json}
fi
start=$(date +%s)
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT

# A JSON string of a file's last lines (control characters dropped).
json_tail() {
  if [[ -f "$1" ]]; then
    tail -n "${2:-30}" "$1" | tr -d '\000-\010\013-\037' | sed -e 's/\\/\\\\/g' -e 's/"/\\"/g' -e 's/\t/\\t/g' |
      awk 'BEGIN { printf "\"" } { printf "%s\\n", $0 } END { printf "\"" }'
  else
    echo null
  fi
}
json_file() {  # a file's JSON, or null where it is absent or cut short
  if [[ -s "$1" && -x "$bin_info" ]]; then "$bin_info" --json-or-null "$1" 2> /dev/null || echo null; else echo null; fi
}
failed_stage=null device=null validation=null
write_json() {
  {
    echo "{\"device\": $device, \"packed\": $packed, \"validation\": $validation, \"failed_stage\": $failed_stage,"
    echo "\"seconds\": $(( $(date +%s) - start )),"
    echo "\"info\": $(json_file "$tmp/info.json"), \"info_exit\": ${info_rc:-null}, \"info_log\": $(json_tail "$tmp/info.log"),"
    echo "\"tests\": $(json_file "$tmp/tests-summary.json"), \"tests_exit\": ${tests_rc:-null}, \"tests_log\": $(json_tail "$tmp/tests.log" 40),"
    echo "\"bench\": $(json_file "$tmp/bench.json"), \"bench_exit\": ${bench_rc:-null}, \"bench_log\": $(json_tail "$tmp/bench.log")}"
  } > "$out.tmp" && mv "$out.tmp" "$out"
  [[ -f "$tmp/tests.json" ]] && cp "$tmp/tests.json" "${out%.json}.tests.json"
}
fail() {  # stage, message
  [[ "$failed_stage" == null ]] && failed_stage="\"$1\""
  echo "gpu-check: $1: $2" >&2
}

# The packed validation layer, unpacked where the loader finds it.
if [[ -f "$root/layers/libVkLayer_khronos_validation.so.gz" ]] && command -v gzip > /dev/null; then
  mkdir -p "$tmp/layers" && gzip -dc "$root/layers/libVkLayer_khronos_validation.so.gz" > "$tmp/layers/libVkLayer_khronos_validation.so" &&
    cp "$root/layers/VkLayer_khronos_validation.json" "$tmp/layers/" &&
    export VK_LAYER_PATH="$tmp/layers${VK_LAYER_PATH:+:$VK_LAYER_PATH}" VK_ADD_LAYER_PATH="$tmp/layers"
fi

for f in "$bin_tests" "$bin_bench" "$bin_info"; do
  [[ -x "$f" ]] || { fail files "$f is missing (make a pack with --pack BUILD DIR, or build the core targets)"; write_json; exit 1; }
done
"$bin_info" > "$tmp/info.json" 2> "$tmp/info.log"
info_rc=$?
if [[ $info_rc -ne 0 ]]; then
  fail info "pomona-core-info exited $info_rc: $(head -1 "$tmp/info.log")"
  write_json
  exit 1
fi
# A top-level field of info.json as JSON text: a string with its quotes, or a bare value.
field() { grep -oE "^  \"$1\": *(\"[^\"]*\"|[^,}]*)" "$tmp/info.json" | head -1 | sed 's/^[^:]*: *//'; }
device=$(field vulkan_device_name)
[[ -z "$device" ]] && device=null
if [[ "$(field vulkan_device_type)" == '"cpu"' && -z "${POMONA_DEVICE:-}" ]]; then
  fail device "no Vulkan GPU on this machine (only $device); POMONA_DEVICE=NAME runs on another device"
  write_json
  exit 2
fi
if [[ -n "${GPU_CHECK_VALIDATION:-}" ]]; then
  validation=$([[ "$GPU_CHECK_VALIDATION" == 1 ]] && echo true || echo false)
else
  validation=$(field validation_layer)
fi
echo "gpu-check: on $device, validation $validation, native GEMMs $(field native_gemm)" >&2

# Tests: the whole core suite in one process (the native backend's side on this machine's CPU).
POMONA_VALIDATION=$([[ "$validation" == true ]] && echo 1 || echo 0) timeout "${GPU_CHECK_TEST_TIMEOUT:-300}" \
  "$bin_tests" --gtest_output=json:"$tmp/tests.json" > "$tmp/tests.log" 2>&1
tests_rc=$?
"$bin_info" --gtest-summary "$tmp/tests.json" > "$tmp/tests-summary.json" 2>> "$tmp/tests.log"
summary_rc=$?
[[ $tests_rc -eq 124 ]] && fail tests "timed out after ${GPU_CHECK_TEST_TIMEOUT:-300} s"
[[ $tests_rc -ne 0 || $summary_rc -ne 0 ]] && fail tests "exit $tests_rc: a test failed, or was skipped for no missing capability (tests.failed, tests.skips_refused in $out)"
tail -3 "$tmp/tests.log" >&2

# Benches: each op, the encoder and the matcher on the device, the native rows and Eigen beside
# them for the ratio. Written to a file of its own, so a cut-off run leaves valid JSON or none.
# The sizes of a season batch (256 and 4096 pairs), the encoder's two widest layers, the whole
# encoder and matcher: about 2 minutes on lavapipe, seconds on a GPU.
default_bench='^BM_add(_cpu_loop)?/|^BM_gemm(/(vulkan_tiled|vulkan_direct|vulkan_outer|vulkan_coop|native)|_eigen)/pairs:(256|4096)/N:512'
default_bench+='|^BM_softmax(_cpu)?/([a-z]+/)?pairs:4096|^BM_sparse_conv/(native|vulkan)/layer:[45]|^BM_sparse_conv_cpu/layer:5'
default_bench+='|^BM_encoder/(vulkan|native)/|^BM_encoder_macs|^BM_matcher_(vulkan|native)/(16|256)/'
# Without validation: the layer's checks of every dispatch would be timed too.
POMONA_VALIDATION=0 timeout "${GPU_CHECK_BENCH_TIMEOUT:-240}" "$bin_bench" \
  --benchmark_filter="${GPU_CHECK_BENCH:-$default_bench}" \
  --benchmark_min_time="${GPU_CHECK_BENCH_MIN_TIME:-0.05}" \
  --benchmark_out="$tmp/bench.json" --benchmark_out_format=json > "$tmp/bench.log" 2>&1
bench_rc=$?
[[ $bench_rc -ne 0 ]] && fail bench "exit $bench_rc$([[ $bench_rc -eq 124 ]] && echo ", timed out")"
write_json
echo "gpu-check: tests exit $tests_rc, bench exit $bench_rc, $(( $(date +%s) - start )) s; results in $out" >&2
[[ "$failed_stage" == null ]]
