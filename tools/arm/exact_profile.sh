#!/usr/bin/env bash
# Exact instructions per push by function on the Cortex-M4: the image's `bench` run
# twice under QEMU with every executed instruction logged (-singlestep -d exec,nochain,
# the exact method of issue 4), once with FEW and once with MANY measured pushes; the
# difference of the two per-address counts, divided by MANY - FEW, is what the extra
# pushes cost, function by function (the stream's parsing for them included: it is
# outside the timed push but inside the run). Slow: about 35 s for the defaults.
#
#   tools/arm/exact_profile.sh [IMAGE.elf] [-- image options, e.g. --window 80 --max-lag 200]
#
# IMAGE defaults to build/arm-cortex-m4f/firmware/mps2_an386/bodyschema_fw_mps2_an386_ia.elf.
# Environment: FEW (default 20) and MANY (default 220) measured pushes; TOP (default 30)
# functions printed.
set -euo pipefail
cd "$(dirname "$0")/../.."
image="build/arm-cortex-m4f/firmware/mps2_an386/bodyschema_fw_mps2_an386_ia.elf"
if [[ $# -gt 0 && "$1" != "--" ]]; then image="$1"; shift; fi
[[ "${1:-}" == "--" ]] && shift
[[ -f "$image" ]] || { echo "exact_profile: '$image' not found; build it first" >&2; exit 2; }
few="${FEW:-20}"
many="${MANY:-220}"
(( many > few )) || { echo "exact_profile: MANY ($many) must exceed FEW ($few)" >&2; exit 2; }

work="$(mktemp -d "${TMPDIR:-/tmp}/exact_profile.XXXXXX")"
trap 'rm -rf "$work"' EXIT

# One run: the exec log goes through a FIFO into a counter of executed addresses.
count() {  # pushes output [image options]
  local pushes="$1" out="$2"
  shift 2
  local fifo="$work/fifo" semihosting="enable=on,target=native,arg=$(basename "$image")"
  for arg in bench --samples "$pushes" "$@"; do semihosting+=",arg=${arg//,/,,}"; done
  mkfifo "$fifo"
  python3 - "$fifo" "$out" <<'EOF' &
import collections, sys
counts = collections.Counter()
with open(sys.argv[1], "rb") as log:
    for line in log:
        if line.startswith(b"Trace"):
            at = line.index(b"/") + 1
            counts[line[at:at + 8]] += 1
with open(sys.argv[2], "w") as out:
    for address, n in counts.items():
        out.write(f"{address.decode()} {n}\n")
EOF
  local counter=$!
  timeout 1200 qemu-system-arm -M mps2-an386 -nographic -semihosting-config "$semihosting" \
    -icount shift=0 -singlestep -d exec,nochain -D "$fifo" -kernel "$image" \
    </dev/null >"$out.out" 2>&1
  wait "$counter"
  rm -f "$fifo"
  grep -q "bench:" "$out.out" || { echo "exact_profile: the run failed:" >&2; cat "$out.out" >&2; exit 1; }
}
count "$few" "$work/few" "$@"
count "$many" "$work/many" "$@"
grep -h "bench:" "$work/many.out" | sed 's/^bodyschema mps2-an386: //'

python3 - "$image" "$work/few" "$work/many" "$((many - few))" "${TOP:-30}" <<'EOF'
import bisect, sys
image, few, many, pushes, top = sys.argv[1], sys.argv[2], sys.argv[3], int(sys.argv[4]), int(sys.argv[5])
def load(path):
    with open(path) as f:
        return {int(a, 16): int(n) for a, n in (line.split() for line in f)}
a, b = load(few), load(many)
sys.path.insert(0, "tools/arm")  # run from the repository root (cd above)
from arm_symbols import function_symbols
syms = function_symbols(image)
starts = [s[0] for s in syms]
per = {}
for address in set(a) | set(b):
    k = bisect.bisect_right(starts, address) - 1
    name = syms[k][2] if k >= 0 and address < syms[k][0] + max(syms[k][1], 2) else "?"
    per[name] = per.get(name, 0) + b.get(address, 0) - a.get(address, 0)
total = sum(per.values())
print(f"{total / pushes:.1f} instructions per push in all ({pushes} pushes; the stream's parsing included):")
for name, n in sorted(per.items(), key=lambda kv: -kv[1])[:top]:
    short = name if len(name) <= 100 else name[:97] + "..."
    print(f"  {n / pushes:9.1f}  {short}")
EOF
