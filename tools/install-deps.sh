#!/usr/bin/env bash
# Installs the Debian 12 packages Pomona needs, by role (one argument; default all):
#   build  what building and running need: the compilers, Vulkan (loader, lavapipe, glslang),
#          Eigen, OpenCV, PCL, AprilTag, SQLite, yaml-cpp, OpenBLAS (loaded at run time),
#          numpy and pybind11 for the Python module. Configure with
#          -DPOMONA_BUILD_TESTS=OFF -DPOMONA_BUILD_BENCH=OFF to build without the rest.
#   all    also the tests', benches' and training's: the validation layer, GoogleTest, Google
#          Benchmark, PyTorch (training, and the peer of the op tests), pytest, clang and its
#          sanitizer runtime (CI's ASan build), mmdebstrap (the GPU check's bare root), chromium
#          (the season report's headless-browser test), slurm-wlm and munge (the job-array test).
set -euo pipefail
role=${1:-all}
case "$role" in
  build | all) ;;
  *) echo "usage: bash tools/install-deps.sh [build|all]" >&2; exit 64 ;;
esac
SUDO=""
[[ $(id -u) -ne 0 ]] && SUDO="sudo"
export DEBIAN_FRONTEND=noninteractive
build=(
  build-essential cmake pkg-config git ca-certificates
  libvulkan-dev mesa-vulkan-drivers glslang-tools
  libeigen3-dev nlohmann-json3-dev libyaml-cpp-dev libopencv-dev libpng-dev libjpeg62-turbo-dev libdeflate-dev libapriltag-dev libpcl-dev libsqlite3-dev
  libopenblas0-pthread python3 python3-numpy pybind11-dev python3-pybind11
)
rest=(
  vulkan-validationlayers libgtest-dev libbenchmark-dev clang libclang-rt-14-dev
  python3-torch libopenblas-dev python3-pytest mmdebstrap chromium slurm-wlm munge
)
packages=("${build[@]}")
[[ "$role" == all ]] && packages+=("${rest[@]}")
$SUDO apt-get update
$SUDO apt-get install -y --no-install-recommends "${packages[@]}"
