#!/usr/bin/env bash
# uml-run.sh: run a command as root inside user-mode Linux booted from the kernel
# tools/uml/build-kernel.sh builds (GPIO simulator, SocketCAN with vcan, everything
# built in). For tests that need a kernel GPIO chip on a machine without one.
#
#   tools/uml/uml-run.sh [--kernel PATH] [--shim uml_xstate_shim.so] [--timeout 120]
#                        [--mem 256M] [--keep] -- COMMAND [ARG...]
#
# The guest's root file system is the host's (hostfs), so COMMAND, its arguments and
# the files it writes are the host's; it starts in the current directory, with proc,
# sysfs, configfs (/sys/kernel/config, where gpio-sim chips are made: see
# tools/uml/gpio-sim-setup.sh) and the guest's own devtmpfs on /dev. Its output is
# copied to this script's stdout/stderr after the kernel stops; UML does not pass an
# exit status back, so the guest writes it to a file and this script exits with it.
# Variables named BODYSCHEMA_*, GPIO_* and CI are passed into the guest.
#
# The kernel: --kernel, else $UML_KERNEL, else tools/uml/build-kernel.sh's cached one
# (built first if it is not cached: minutes). Exit 77 (with the reason) when it cannot
# be built or started here; with CI=true that is a failure (exit 1).
#
# The shim (tools/vcan/uml_xstate_shim.cpp) is needed on hosts whose XSAVE state is
# larger than UML 6.1 handles (AVX-512): without it the guest's first process dies; a
# kernel built from Debian's sources needs it as Debian's own does. Default: $UML_SHIM,
# else on a host with AVX-512 or AMX one built from that source into the kernel cache.
set -euo pipefail

here="$(cd "$(dirname "$0")" && pwd)"
kernel="${UML_KERNEL:-}"
shim="${UML_SHIM:-}"
timeout_s=120
mem=256M
keep=0
while [[ $# -gt 0 ]]; do
  case "$1" in
    --kernel) kernel="$2"; shift 2 ;;
    --shim) shim="$2"; shift 2 ;;
    --timeout) timeout_s="$2"; shift 2 ;;
    --mem) mem="$2"; shift 2 ;;
    --keep) keep=1; shift ;;
    --) shift; break ;;
    *) echo "uml-run.sh: unknown option $1" >&2; exit 2 ;;
  esac
done
[[ $# -ge 1 ]] || { echo "usage: uml-run.sh [options] -- COMMAND [ARG...]" >&2; exit 2; }

cannot_run() {
  if [[ "${CI:-}" == "true" ]]; then
    echo "uml-run.sh: FAIL (CI must run the user-mode Linux tests): $1" >&2
    exit 1
  fi
  echo "uml-run.sh: SKIP: $1" >&2
  exit 77
}

[[ "$(uname -s)" == "Linux" ]] || cannot_run "user-mode Linux runs only on Linux hosts (this is $(uname -s))"
if [[ -z "$kernel" ]]; then
  set +e
  kernel="$("$here/build-kernel.sh" --quiet | tail -1)"
  rc=$?
  set -e
  [[ $rc -eq 0 ]] || exit "$rc"   # (build-kernel.sh said why; 77 or 1 as above)
fi
[[ -x "$kernel" ]] || cannot_run "no user-mode Linux kernel at $kernel (tools/uml/build-kernel.sh builds one)"
if [[ -z "$shim" ]] && grep -qwE 'avx512f|amx_tile' /proc/cpuinfo; then
  # (built once beside the cached kernels, from the same source the CMake target uses)
  src="$here/../vcan/uml_xstate_shim.cpp"
  shim="${BODYSCHEMA_CACHE:-${XDG_CACHE_HOME:-$HOME/.cache}/bodyschema}/uml_xstate_shim-$(sha256sum < "$src" | cut -c1-12).so"
  if [[ ! -f "$shim" ]]; then
    command -v g++ >/dev/null || cannot_run "this host has AVX-512: the xstate shim is needed and g++ is missing to build it"
    mkdir -p "$(dirname "$shim")"
    g++ -std=c++20 -O2 -shared -fPIC -fno-exceptions -o "$shim.$$" "$src" -ldl && mv "$shim.$$" "$shim"
  fi
fi
if [[ -n "$shim" && ! -f "$shim" ]]; then
  echo "uml-run.sh: shim $shim not found" >&2
  exit 2
fi

work="$(mktemp -d /tmp/bodyschema-uml.XXXXXX)"
cleanup() { if [[ $keep -eq 0 ]]; then rm -rf "$work"; else echo "uml-run.sh: kept $work" >&2; fi; }
trap cleanup EXIT

# The guest's init: everything it needs is written here with absolute paths.
{
  echo '#!/bin/sh'
  echo 'export PATH=/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin'
  echo "export HOME=/root LANG=C.UTF-8 UML_GUEST=1 CI=$(printf %q "${CI:-}")"
  for v in $(compgen -e | grep -E '^(BODYSCHEMA_|GPIO_)' || true); do
    echo "export $v=$(printf %q "${!v}")"
  done
  echo "W=$(printf %q "$work")"
  echo 'exec > "$W/guest.out" 2> "$W/guest.err"'
  echo 'ok=1'
  echo 'mount -t proc proc /proc && mount -t sysfs sysfs /sys || ok=0'
  echo 'mount -t configfs configfs /sys/kernel/config || { echo "uml-run: cannot mount configfs" >&2; ok=0; }'
  # (the kernel mounts devtmpfs on /dev itself, CONFIG_DEVTMPFS_MOUNT; the guest's own
  # /dev, so /dev/gpiochipN are the guest's chips. Mounted here if it did not.)
  echo '[ -c /dev/null ] && grep -q "^devtmpfs /dev " /proc/mounts || mount -t devtmpfs devtmpfs /dev || ok=0'
  echo 'ln -sf /proc/self/fd /dev/fd; ln -sf /proc/self/fd/0 /dev/stdin'
  echo 'ln -sf /proc/self/fd/1 /dev/stdout; ln -sf /proc/self/fd/2 /dev/stderr'
  echo 'mkdir -p /dev/shm && mount -t tmpfs tmpfs /dev/shm'
  echo "cd $(printf %q "$PWD")"
  printf 'if [ $ok = 1 ]; then'
  printf ' %q' "$@"
  printf '; echo $? > "$W/status"; else echo 1 > "$W/status"; fi\n'
  echo 'sync'
  echo 'poweroff -f > /dev/null 2>&1'
} > "$work/init.sh"
chmod +x "$work/init.sh"

preload=()
[[ -n "$shim" ]] && preload=(env "LD_PRELOAD=$shim")
set +e
"${preload[@]}" timeout --kill-after=5 "$timeout_s" "$kernel" mem="$mem" root=/dev/root rootfstype=hostfs \
  rootflags=/ rw init="$work/init.sh" quiet con=null con0=fd:0,fd:1 < /dev/null > "$work/uml.log" 2>&1
uml_rc=$?
set -e
[[ -f "$work/guest.out" ]] && cat "$work/guest.out"
[[ -f "$work/guest.err" ]] && cat "$work/guest.err" >&2
if [[ ! -f "$work/status" ]]; then
  echo "uml-run.sh: the guest did not finish (kernel exit $uml_rc; timeout ${timeout_s}s). Kernel log:" >&2
  grep -v '^\s*\[<' "$work/uml.log" | tail -25 >&2
  if grep -q 'ptrace set fp regs failed' "$work/uml.log"; then
    echo "uml-run.sh: this host's XSAVE state is larger than UML 6.1 handles: pass --shim uml_xstate_shim.so" >&2
  fi
  exit 1
fi
exit "$(cat "$work/status")"
