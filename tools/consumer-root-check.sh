#!/usr/bin/env bash
# The installed package used by another CMake project on a machine that has only what README
# lists for consumers (tools/consumer-packages.txt), none of the project's other build
# dependencies (nlohmann, yaml-cpp's and PCL's headers, SQLite's, AprilTag's, glslang): a Debian 12
# root made by mmdebstrap, the build installed into its /usr/local, tests/install configured,
# built and run inside it (find_package(Pomona), the public headers, the shipped model).
#
#   bash tools/consumer-root-check.sh BUILD
#
# The root is made once and kept as a tarball in $POMONA_BARE_ROOT_CACHE (default
# /var/cache/pomona), named by its package list. Needs root (chroot). CI runs it (.ci/run).
set -euo pipefail
build=${1:?usage: consumer-root-check.sh BUILD}
here=$(cd "$(dirname "$0")/.." && pwd)
packages=$(grep -v '^#' "$here/tools/consumer-packages.txt" | xargs | tr ' ' ',')
source "$here/tools/debian-root.sh"
debian_root "consumer-root-bookworm-$(echo "$packages" | sha256sum | cut -c1-12)" "$packages"
# The root must lack the private dependencies, or the check proves nothing.
for private in usr/include/nlohmann usr/include/yaml-cpp usr/include/pcl-1.13 usr/include/sqlite3.h \
    usr/include/apriltag usr/bin/glslangValidator; do
  if [[ -e "$work/root/$private" ]]; then
    echo "consumer-root-check: the consumer root has /$private" >&2
    exit 1
  fi
done
cmake --install "$build" --prefix "$work/root/usr/local" > /dev/null
cp -r "$here/tests/install" "$work/root/opt/consumer-src"
mount -t proc proc "$work/root/proc"
chroot "$work/root" /usr/bin/env -i PATH=/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin HOME=/root POMONA_DEVICE=cpu-native \
  bash -euo pipefail -c '
    ldconfig
    cmake -S /opt/consumer-src -B /tmp/consumer -DCMAKE_BUILD_TYPE=Release > /tmp/configure.log 2>&1 ||
      { tail -20 /tmp/configure.log; exit 1; }
    cmake --build /tmp/consumer > /tmp/build.log 2>&1 || { tail -30 /tmp/build.log; exit 1; }
    model=/usr/local/share/pomona/models/pomona_assoc.safetensors
    if [[ -f $model ]]; then /tmp/consumer/consumer "$model"; else /tmp/consumer/consumer; fi > /tmp/run.log ||
      { tail -20 /tmp/run.log; exit 1; }
    tail -1 /tmp/run.log
    pomona devices > /dev/null'
echo "consumer-root-check: tests/install built and ran against the installed package in a root with only tools/consumer-packages.txt" >&2
