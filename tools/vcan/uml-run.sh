#!/usr/bin/env bash
# uml-run.sh: run a command as root inside user-mode Linux (a real Linux 6.1 kernel
# running as an ordinary process: Debian's user-mode-linux package), with SocketCAN
# loaded and virtual CAN interfaces up. For tests that need CAN on a kernel without it.
#
#   tools/vcan/uml-run.sh [--shim uml_xstate_shim.so] [--ifaces "vcan0 vcan1"]
#                         [--timeout 110] [--mem 384M] [--keep] -- COMMAND [ARG...]
#
# The guest's root file system is the host's (hostfs), so COMMAND, its arguments and
# the files it writes are the host's; it starts in the current directory. Its output is
# copied to this script's stdout/stderr after the kernel stops; UML does not pass an
# exit status back, so the guest writes it to a file and this script exits with it.
# Exit 77 (with the reason) when the kernel cannot start here: not Linux, no
# user-mode-linux package, no modules. With CI=true those are failures (exit 1).
#
# The shim (tools/vcan/uml_xstate_shim.cpp, built as uml_xstate_shim.so) is needed on
# hosts with AVX-512: without it the first guest process dies. Default: $UML_SHIM, else
# none. $UML_BINARY overrides the kernel (default: linux.uml on the PATH).
set -euo pipefail

shim="${UML_SHIM:-}"
ifaces="vcan0"
timeout_s=110
mem=384M
keep=0
while [[ $# -gt 0 ]]; do
  case "$1" in
    --shim) shim="$2"; shift 2 ;;
    --ifaces) ifaces="$2"; shift 2 ;;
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
    echo "uml-run.sh: FAIL (CI must run the vcan tests): $1" >&2
    exit 1
  fi
  echo "uml-run.sh: SKIP: $1" >&2
  exit 77
}

[[ "$(uname -s)" == "Linux" ]] || cannot_run "user-mode Linux runs only on Linux hosts (this is $(uname -s))"
uml="${UML_BINARY:-$(command -v linux.uml || true)}"
[[ -n "$uml" && -x "$uml" ]] || cannot_run "user-mode-linux is not installed (apt-get install user-mode-linux, or tools/deps.sh can)"
moddir=""
for d in /usr/lib/uml/modules/*/; do [[ -d "$d/kernel/net/can" ]] && moddir="${d%/}"; done
[[ -n "$moddir" ]] || cannot_run "no CAN modules under /usr/lib/uml/modules (reinstall user-mode-linux)"
kver="$(basename "$moddir")"
for tool in ip modprobe; do
  command -v "$tool" >/dev/null || cannot_run "'$tool' is missing (apt-get install iproute2 kmod)"
done
if [[ -n "$shim" && ! -f "$shim" ]]; then
  echo "uml-run.sh: shim $shim not found" >&2
  exit 2
fi

work="$(mktemp -d /tmp/bodyschema-uml.XXXXXX)"
cleanup() { if [[ $keep -eq 0 ]]; then rm -rf "$work"; else echo "uml-run.sh: kept $work" >&2; fi; }
trap cleanup EXIT
mkdir -p "$work/mods"

# The guest's init: everything it needs is written here with absolute paths.
{
  echo '#!/bin/sh'
  echo 'export PATH=/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin'
  echo "export HOME=/root LANG=C.UTF-8 UML_GUEST=1 CI=$(printf %q "${CI:-}")"
  for v in $(compgen -e | grep -E '^(BODYSCHEMA_|VCAN_)' || true); do
    echo "export $v=$(printf %q "${!v}")"
  done
  echo 'mount -t proc proc /proc; mount -t sysfs sysfs /sys'
  echo '[ -e /dev/fd ] || ln -s /proc/self/fd /dev/fd'
  echo "W=$(printf %q "$work")"
  echo 'mount -t tmpfs tmpfs "$W/mods" && mkdir -p "$W/mods/lib/modules/'"$kver"'"'
  echo 'mount -t hostfs -o '"$moddir"' hostfs "$W/mods/lib/modules/'"$kver"'"'
  echo 'exec > "$W/guest.out" 2> "$W/guest.err"'
  echo 'ok=1'
  echo 'for m in vcan can-raw; do modprobe -d "$W/mods" "$m" || { echo "uml-run: modprobe $m failed" >&2; ok=0; }; done'
  echo 'modprobe -d "$W/mods" sch_tbf 2>/dev/null || true'
  for i in $ifaces; do
    echo "ip link add dev $i type vcan && ip link set up $i || { echo 'uml-run: cannot create $i' >&2; ok=0; }"
  done
  echo "cd $(printf %q "$PWD")"
  printf 'if [ $ok = 1 ]; then'
  printf ' %q' "$@"
  printf '; echo $? > "$W/status"; else echo 1 > "$W/status"; fi\n'
  echo 'sync'
  echo 'poweroff -f'
} > "$work/init.sh"
chmod +x "$work/init.sh"

preload=()
[[ -n "$shim" ]] && preload=(env "LD_PRELOAD=$shim")
set +e
"${preload[@]}" timeout --kill-after=5 "$timeout_s" "$uml" mem="$mem" rootfstype=hostfs rootflags=/ rw \
  init="$work/init.sh" quiet con=null con0=fd:0,fd:1 < /dev/null > "$work/uml.log" 2>&1
uml_rc=$?
set -e
[[ -f "$work/guest.out" ]] && cat "$work/guest.out"
[[ -f "$work/guest.err" ]] && cat "$work/guest.err" >&2
if [[ ! -f "$work/status" ]]; then
  echo "uml-run.sh: the guest did not finish (linux.uml exit $uml_rc; timeout ${timeout_s}s). Kernel log:" >&2
  grep -v '^\s*\[<' "$work/uml.log" | tail -25 >&2
  if grep -q 'ptrace set fp regs failed' "$work/uml.log"; then
    echo "uml-run.sh: this host's XSAVE state is larger than UML 6.1 handles: pass --shim uml_xstate_shim.so" >&2
  fi
  exit 1
fi
exit "$(cat "$work/status")"
