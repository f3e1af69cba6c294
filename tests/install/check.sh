#!/usr/bin/env bash
# Installs the build into a temporary prefix, builds tests/install against it with
# find_package(Pomona), and runs both the consumer and the installed CLI from /tmp.
set -euo pipefail
build=$1 src=$2
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
cmake --install "$build" --prefix "$tmp/prefix" > /dev/null
# The installed headers are the public ones alone (include/pomona, no project-internal folder),
# each compiles on its own against the installed tree (no source tree on the include path), and
# what it reaches is the tree, the C++ library, Eigen and OpenCV: never Vulkan's headers or
# nlohmann, yaml-cpp, PCL or SQLite, the pipeline's private dependencies.
inc="$tmp/prefix/include"
for h in $(cd "$inc" && find pomona -name '*.h' | sort); do
  deps=$(echo "#include \"$h\"" | g++ -std=c++20 -x c++ -fsyntax-only -M -I"$inc" \
    -I/usr/include/eigen3 -I/usr/include/opencv4 - 2>&1) || { echo "installed header $h does not compile alone:"; echo "$deps" | head -5; exit 1; }
  if echo "$deps" | grep -Eq "nlohmann|yaml-cpp|/pcl|sqlite3|vulkan/|$src/"; then
    echo "installed header $h reaches a private dependency or the source tree:"
    echo "$deps" | tr ' ' '\n' | grep -E "nlohmann|yaml-cpp|/pcl|sqlite3|vulkan/|$src/" | head -5
    exit 1
  fi
done
[[ -f "$inc/pomona/pomona.h" && -z "$(find "$inc/pomona" -mindepth 1 -type d)" ]] || { echo "the installed headers are not the public set"; exit 1; }
cmake -S "$src/tests/install" -B "$tmp/consumer" -DCMAKE_PREFIX_PATH="$tmp/prefix" -DCMAKE_BUILD_TYPE=Release > /dev/null
cmake --build "$tmp/consumer" > /dev/null
cd /tmp
model="$tmp/prefix/share/pomona/models/pomona_assoc.safetensors"
if [ -f "$src/models/pomona_assoc.safetensors" ]; then
  "$tmp/consumer/consumer" "$model"   # the installed model loads (with its shared encoder file)
else
  "$tmp/consumer/consumer"
fi
"$tmp/prefix/bin/pomona" devices --json > /dev/null
if [[ -x "$tmp/prefix/bin/pomona-bench" ]]; then  # absent when built with POMONA_BUILD_BENCH=OFF
  "$tmp/prefix/bin/pomona-bench" --benchmark_filter='BM_add/native' --benchmark_min_time=0.01 \
    --benchmark_format=json > "$tmp/bench.json"
  grep -q '"name": "BM_add/native' "$tmp/bench.json"
fi
# The Python module against the installed tree (absent when pybind11 was not found).
site="$tmp/prefix/lib/python3/dist-packages"
if [[ -d "$site/pomona" ]]; then
  PYTHONPATH="$site" POMONA_CLI="$tmp/prefix/bin/pomona" POMONA_MODELS="" \
    /usr/bin/python3 -m pytest -q -p no:cacheprovider "$src/tests/python"
fi
echo "installed package works"
