#!/usr/bin/env bash
# Where the instructions of a push go on the Cortex-M4: run the mps2-an386 image's
# `profile` command under QEMU with -icount (the PC is sampled every 1,160 instructions
# by a timer interrupt, hal/mps2_an386/pc_sampler.hpp) and attribute the samples to
# functions with the image's symbol table.
#
#   tools/arm/profile.sh [IMAGE.elf] [-- image options, e.g. --window 80 --max-lag 200]
#
# IMAGE defaults to build/arm-cortex-m4f/firmware/mps2_an386/bodyschema_fw_mps2_an386.elf
# (the image with the profiler). Prints the bench line (timings are ~3 % high: the
# sampling interrupt runs inside them) and the functions with at least 0.5 % of samples.
set -euo pipefail
cd "$(dirname "$0")/../.."
image="build/arm-cortex-m4f/firmware/mps2_an386/bodyschema_fw_mps2_an386.elf"
if [[ $# -gt 0 && "$1" != "--" ]]; then image="$1"; shift; fi
[[ "${1:-}" == "--" ]] && shift
[[ -f "$image" ]] || { echo "profile: '$image' not found; build it first" >&2; exit 2; }

out="$(mktemp "${TMPDIR:-/tmp}/profile.XXXXXX")"
trap 'rm -f "$out"' EXIT
tools/arm/qemu-run.sh "$image" --icount --timeout 600 -- profile "$@" >"$out"
grep -E "^bodyschema mps2-an386: (profile|phase)" "$out" | sed 's/^bodyschema mps2-an386: //'

python3 - "$image" "$out" <<'EOF'
import bisect, sys
image, log = sys.argv[1], sys.argv[2]
sys.path.insert(0, "tools/arm")  # run from the repository root (cd above)
from arm_symbols import function_symbols
syms = function_symbols(image)
starts = [s[0] for s in syms]
counts, total = {}, 0
for line in open(log):
    if not line.startswith("pc-bin "):
        continue
    _, addr, n = line.split()
    addr, n = int(addr, 16), int(n)
    total += n
    # A bin is 8 bytes; attribute it to the function containing its first byte.
    k = bisect.bisect_right(starts, addr + 7) - 1
    name = "?"
    if k >= 0 and addr < syms[k][0] + max(syms[k][1], 8):
        name = syms[k][2]
    counts[name] = counts.get(name, 0) + n
if total == 0:
    sys.exit("profile: no samples (is this the image with the profiler?)")
print(f"{total} samples of the program counter:")
for name, n in sorted(counts.items(), key=lambda kv: -kv[1]):
    if n * 200 < total:
        break
    short = name if len(name) <= 100 else name[:97] + "..."
    print(f"  {100.0 * n / total:5.1f} %  {short}")
EOF
