#!/usr/bin/env bash
# build-kernel.sh: the user-mode Linux kernel with a GPIO simulator (and SocketCAN with
# vcan), built from Debian's own kernel sources (package linux-source-6.1) and cached
# outside the build tree, so only the first run on a machine pays for the build.
#
#   tools/uml/build-kernel.sh [--jobs N] [--quiet]
#
# Prints the kernel's path as the last line of stdout (everything else goes to stderr):
#   ${BODYSCHEMA_CACHE:-${XDG_CACHE_HOME:-$HOME/.cache}/bodyschema}/uml-<ver>-<hash>/linux
# with config (the full .config), build-info (how long it took) and build.log beside it.
# keyed by the source package's version and a hash of the config fragment
# (tools/uml/kernel.config) and this script. A cached kernel returns at once; a lock
# makes a second caller wait for the first one's build instead of building again.
#
# The config is `make ARCH=um allnoconfig` with the fragment applied (KCONFIG_ALLCONFIG):
# everything built in, nothing else; the sources' one change is UML's HZ, 100 -> 1000. Every option the fragment marks "# required" is
# checked in the result; the build fails naming any one Kconfig dropped.
# Exit 77 (with the reason) when it cannot build here: not Linux, no linux-source-6.1,
# no compiler or kernel build tools. With CI=true those are failures (exit 1).
set -euo pipefail

here="$(cd "$(dirname "$0")" && pwd)"
fragment="$here/kernel.config"
pkg=linux-source-6.1
tarball="${BODYSCHEMA_KERNEL_TARBALL:-/usr/src/$pkg.tar.xz}"
jobs="$(nproc 2>/dev/null || echo 2)"
quiet=0
while [[ $# -gt 0 ]]; do
  case "$1" in
    --jobs) jobs="$2"; shift 2 ;;
    --quiet) quiet=1; shift ;;
    *) echo "build-kernel.sh: unknown option $1" >&2; exit 2 ;;
  esac
done
say() { [[ $quiet -eq 1 ]] || echo "build-kernel.sh: $*" >&2; }

cannot_build() {
  if [[ "${CI:-}" == "true" ]]; then
    echo "build-kernel.sh: FAIL (CI must build the GPIO test kernel): $1" >&2
    exit 1
  fi
  echo "build-kernel.sh: SKIP: $1" >&2
  exit 77
}

[[ "$(uname -s)" == "Linux" ]] || cannot_build "user-mode Linux builds and runs only on Linux hosts (this is $(uname -s))"
[[ "$(uname -m)" == "x86_64" ]] || cannot_build "the kernel config is for x86_64 hosts (this is $(uname -m))"
[[ -f "$tarball" ]] || cannot_build "no kernel source $tarball (apt-get install $pkg, or: tools/deps.sh kernel)"
for tool in make gcc bc bison flex xz flock sha256sum; do
  command -v "$tool" >/dev/null || cannot_build "'$tool' is missing (tools/deps.sh kernel installs the build tools)"
done

ver="$(dpkg-query -W -f='${Version}' "$pkg" 2>/dev/null || true)"
# (a tarball from elsewhere: its size and time stand in for the version)
[[ -n "$ver" ]] || ver="local$(stat -c %s-%Y "$tarball")"
hash="$(cat "$fragment" "$0" | sha256sum | cut -c1-12)"
cache="${BODYSCHEMA_CACHE:-${XDG_CACHE_HOME:-$HOME/.cache}/bodyschema}"
name="uml-$ver-$hash"
dir="$cache/$name"
kernel="$dir/linux"

report_cached() {
  say "cached kernel $kernel ($(cat "$dir/build-info" 2>/dev/null || echo 'build time unknown'))"
  echo "$kernel"
  exit 0
}
[[ -x "$kernel" ]] && report_cached

mkdir -p "$cache"
exec 9> "$cache/$name.lock"
if ! flock -n 9; then
  say "another build of $name is running; waiting for it"
  flock 9
fi
[[ -x "$kernel" ]] && report_cached

start=$(date +%s)
# Built in RAM (/dev/shm) when it has room: unpacking, and above all deleting, the
# 70,000 files of the source tree took minutes on this machine's disk. 3 GiB is ample
# (1.3 GB of source, 0.2 GB of objects).
root="${BODYSCHEMA_KERNEL_BUILD_ROOT:-}"
if [[ -z "$root" ]]; then
  root="$cache"
  if [[ -d /dev/shm && -w /dev/shm ]] && (( $(df -Pk /dev/shm | awk 'NR == 2 {print $4}') > 3 * 1024 * 1024 )); then
    root=/dev/shm
  fi
fi
# The trees are named after the cache too: /dev/shm is shared by every cache on the
# machine, and the lock above is the cache's, so a build for another cache (a second
# clone's test run) may be running there and must not be touched.
tag="$(printf '%s' "$cache" | md5sum | cut -c1-8)"
# (what a build killed before its cleanup left: 1.3 GB each; the lock says none runs)
rm -rf "$root/bodyschema-build-$name-$tag."* "$cache/bodyschema-build-$name-$tag."* "$dir.tmp"
build="$(mktemp -d "$root/bodyschema-build-$name-$tag.XXXXXX")"
log="$cache/$name.build.log"
trap 'rm -rf "$build"' EXIT
say "building $name with $jobs jobs in $build (log: $log)"

# (no documentation, bar the Kconfig file the menu sources: a fifth of the files)
excludes=(--exclude="$pkg/Documentation/[!K]*")
tar -C "$build" -xf "$tarball" "${excludes[@]}"
src="$build/$pkg"

# The one change to Debian's sources: UML's fixed HZ of 100 made 1000 (why: the
# fragment, CONFIG_HZ). Checked below with the config.
sed -i '/^config HZ$/,/^$/ s/^\tdefault 100$/\tdefault 1000/' "$src/arch/um/Kconfig"
sed -e 's/[[:space:]]*#.*//' -e '/^$/d' "$fragment" > "$build/fragment.config"
make -C "$src" ARCH=um KCONFIG_ALLCONFIG="$build/fragment.config" allnoconfig > "$log" 2>&1 || {
  tail -20 "$log" >&2
  echo "build-kernel.sh: make allnoconfig failed (log: $log)" >&2
  exit 1
}
missing=()
while read -r opt; do
  grep -qx "$opt" "$src/.config" || missing+=("$opt")
done < <(sed -n 's/^\(CONFIG_[A-Z0-9_]*=[^[:space:]#]*\).*# required.*/\1/p' "$fragment")
if [[ ${#missing[@]} -gt 0 ]]; then
  echo "build-kernel.sh: the kernel config lacks ${missing[*]}: Kconfig dropped them (an unmet" \
       "dependency in $fragment; see 'make ARCH=um menuconfig' in $src, kept)" >&2
  trap - EXIT
  exit 1
fi

if ! make -C "$src" ARCH=um -j "$jobs" linux >> "$log" 2>&1; then
  grep -E 'error|Error' "$log" | head -20 >&2
  echo "build-kernel.sh: the kernel build failed (log: $log)" >&2
  exit 1
fi
secs=$(( $(date +%s) - start ))

rm -rf "$dir.tmp"
mkdir -p "$dir.tmp"
cp "$src/linux" "$dir.tmp/linux"
cp "$src/.config" "$dir.tmp/config"
echo "built in ${secs}s with $jobs jobs on $(date -u +%Y-%m-%dT%H:%MZ), $pkg $ver" > "$dir.tmp/build-info"
mv "$log" "$dir.tmp/build.log"
rm -rf "$dir"
mv "$dir.tmp" "$dir"
exec 9>&-  # (a caller waiting for this build may go on while the tree is deleted)
say "built $kernel in ${secs}s ($jobs jobs, in $root)"
echo "$kernel"
