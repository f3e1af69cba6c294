# Sourced by tools/bare-root-check.sh and tools/consumer-root-check.sh: a Debian 12 (bookworm)
# minbase root with the given packages, made once by mmdebstrap and kept as a tarball in
# $POMONA_BARE_ROOT_CACHE (default /var/cache/pomona), extracted into a fresh $work/root that an
# EXIT trap unmounts and removes.
#
#   debian_root NAME PACKAGES      (PACKAGES comma-separated; sets $work)
debian_root() {
  local name=$1 packages=$2
  local cache=${POMONA_BARE_ROOT_CACHE:-/var/cache/pomona}
  local tarball="$cache/$name.tar"
  if [[ ! -s "$tarball" ]]; then
    mkdir -p "$cache"
    rm -rf "$tarball" "$tarball.tmp"
    echo "$(basename "$0"): making the root $tarball" >&2
    # --format=tar: mmdebstrap takes the format from the name's extension, and ".tmp" has none
    # (it would make a directory).
    mmdebstrap --quiet --format=tar --variant=minbase --include="$packages" bookworm "$tarball.tmp"
    mv "$tarball.tmp" "$tarball"
  fi
  work=$(mktemp -d)
  trap 'umount "$work/root/proc" 2> /dev/null || true; rm -rf "$work"' EXIT
  mkdir -p "$work/root"
  tar -xf "$tarball" -C "$work/root"
}
