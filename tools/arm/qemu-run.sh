#!/usr/bin/env bash
# Run a Cortex-M4 image on QEMU's mps2-an386 board with semihosting, and exit with the
# image's own exit status (the code its main() returned, via SYS_EXIT_EXTENDED).
#
#   tools/arm/qemu-run.sh IMAGE.elf [options] [-- guest-args...]
#
# This is CMAKE_CROSSCOMPILING_EMULATOR for toolchain/arm-none-eabi-cortex-m4f.cmake:
# CTest runs "qemu-run.sh <image> <test arguments>", so options may follow the image.
# Options (also accepted before the image):
#   --icount            deterministic virtual time: one instruction = 1 ns
#                       (-icount shift=0); SysTick then counts instructions / 40
#   --timeout SECONDS   kill QEMU after SECONDS (default $QEMU_RUN_TIMEOUT or 60); exit 124
#   --expect REGEX      also fail (exit 1) unless the output matches the extended REGEX
#   --expect-exit CODE  the image must exit with CODE; then this script exits 0
#   --machine NAME      QEMU machine (default mps2-an386)
#   -- ARGS...          command line for the image (semihosting SYS_GET_CMDLINE);
#                       the image name is passed first, as argv[0]
# Environment: QEMU_RUN_ICOUNT=1 is the same as --icount; QEMU_SYSTEM_ARM overrides the
# qemu-system-arm binary.
set -u

usage() { sed -n '2,21p' "$0" | sed 's/^# \{0,1\}//' >&2; exit 2; }

image=""
icount="${QEMU_RUN_ICOUNT:-0}"
timeout_s="${QEMU_RUN_TIMEOUT:-60}"
expect=""
expect_exit=""
machine="mps2-an386"
guest_args=()

while [[ $# -gt 0 ]]; do
  case "$1" in
    --icount) icount=1; shift ;;
    --timeout) [[ $# -ge 2 ]] || usage; timeout_s="$2"; shift 2 ;;
    --expect) [[ $# -ge 2 ]] || usage; expect="$2"; shift 2 ;;
    --expect-exit) [[ $# -ge 2 ]] || usage; expect_exit="$2"; shift 2 ;;
    --machine) [[ $# -ge 2 ]] || usage; machine="$2"; shift 2 ;;
    --) shift; guest_args=("$@"); break ;;
    -h|--help) usage ;;
    -*) echo "qemu-run: unknown option '$1' (see --help)" >&2; exit 2 ;;
    *)
      if [[ -n "$image" ]]; then
        echo "qemu-run: two images given ('$image', '$1'); guest arguments go after --" >&2
        exit 2
      fi
      image="$1"; shift ;;
  esac
done

[[ -n "$image" ]] || usage
if [[ ! -f "$image" ]]; then
  echo "qemu-run: image '$image' not found; build it first (e.g. cmake --build <dir>)" >&2
  exit 2
fi
qemu="${QEMU_SYSTEM_ARM:-qemu-system-arm}"
if ! command -v "$qemu" >/dev/null 2>&1; then
  echo "qemu-run: '$qemu' not found; install it with: apt-get install qemu-system-arm" >&2
  exit 2
fi

# QEMU option values separate fields with commas; a literal comma is written ",,".
semihosting="enable=on,target=native"
for arg in "$(basename "$image")" "${guest_args[@]+"${guest_args[@]}"}"; do
  semihosting+=",arg=${arg//,/,,}"
done

cmd=("$qemu" -M "$machine" -nographic -semihosting-config "$semihosting")
[[ "$icount" == 1 ]] && cmd+=(-icount shift=0)
# -kernel must come last, directly before the image (CTest appends nothing after it).
cmd+=(-kernel "$image")

log="$(mktemp "${TMPDIR:-/tmp}/qemu-run.XXXXXX")"
trap 'rm -f "$log"' EXIT

# stdin from /dev/null: -nographic would otherwise read the terminal (and set it raw).
timeout --kill-after=5 "$timeout_s" "${cmd[@]}" </dev/null 2>&1 | tee "$log"
status=${PIPESTATUS[0]}

if [[ $status -eq 124 || $status -eq 137 ]]; then
  echo "qemu-run: '$image' still running after ${timeout_s} s, killed (a hang, or raise --timeout)" >&2
  exit 124
fi
if [[ -n "$expect" ]] && ! grep -Eq -- "$expect" "$log"; then
  echo "qemu-run: output of '$image' has no line matching '$expect' (exit status $status)" >&2
  exit 1
fi
if [[ -n "$expect_exit" ]]; then
  if [[ $status -ne $expect_exit ]]; then
    echo "qemu-run: '$image' exited with $status, expected $expect_exit" >&2
    exit 1
  fi
  exit 0
fi
exit "$status"
