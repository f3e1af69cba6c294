#!/usr/bin/env bash
# Installs every Debian 12 package Pomona needs to build, test, benchmark and train.
set -euo pipefail
SUDO=""
[[ $(id -u) -ne 0 ]] && SUDO="sudo"
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update
$SUDO apt-get install -y --no-install-recommends \
  build-essential cmake pkg-config git ca-certificates \
  libvulkan-dev mesa-vulkan-drivers vulkan-validationlayers glslang-tools \
  libeigen3-dev nlohmann-json3-dev libyaml-cpp-dev libopencv-dev libapriltag-dev libpcl-dev \
  libgtest-dev libbenchmark-dev clang libclang-rt-14-dev \
  python3 python3-numpy python3-torch libopenblas0-pthread libopenblas-dev libsqlite3-dev \
  pybind11-dev python3-pybind11 python3-pytest \
  mmdebstrap
