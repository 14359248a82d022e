#!/usr/bin/env bash
# Host build vs Cortex-M4 build, bit for bit: record an I-a stream with the host binary,
# replay it with `bodyschema replay --dump` on the host and with the mps2-an386 image
# under QEMU, and compare the two schema texts (firmware/app/schema_text.hpp: counters,
# F-hat, R-hat, last raw TDOA, positions, labels; floats as IEEE bit patterns).
#
#   tools/arm/compare_host_target.sh [--steps N] [--keep DIR] [--update-golden]
#
# Cases (each one QEMU run), the paper method: I-a on the I-a image; I-b (w 80, T 200)
# on the I-b image; 3-D MDS with K 5 and lambda 0.002 on the large image; I-a again on a
# copy of the stream with gaps, missing samples and malformed rows punched in. The
# robust method (the programs' default: confident TDOAs, smoothed-curve similarity with
# null pairs, stress refinement, similarity and zero-lag blends, path completion), on
# the large image since its smoothed curves do not fit the I-a and I-b arenas: I-a, I-a
# with the smoothed curves at every 4th lag (--similarity-lag-step 4), the 3-D K 5 case
# and the damaged I-a stream; and Experiment II (24 sensors, w 80, T 120)
# for 20,000 steps, long enough for the null-pair threshold and the clustering's split
# hysteresis to act (about 20 s under QEMU).
# Configures and builds what is missing: build/host-release (target bodyschema) and
# build/arm-cortex-m4f (the mps2-an386 images), or HOST_BUILD_DIR / ARM_BUILD_DIR.
# --update-golden rewrites tests/target/data/ia_avoid_3000.{csv,schema.txt}, the
# recording and host dump the cross build's golden test compares the image against.
# Prints one PASS or FAIL line per case and a summary; exits 1 on any mismatch.
set -euo pipefail
cd "$(dirname "$0")/../.."
root=$(pwd)

steps=3000
keep=""
update_golden=0
while [[ $# -gt 0 ]]; do
  case "$1" in
    --steps) steps="$2"; shift 2 ;;
    --keep) keep="$2"; shift 2 ;;
    --update-golden) update_golden=1; shift ;;
    -h|--help) sed -n '2,21p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) echo "compare_host_target: unknown option '$1' (see --help)" >&2; exit 2 ;;
  esac
done

host_dir="${HOST_BUILD_DIR:-$root/build/host-release}"
arm_dir="${ARM_BUILD_DIR:-$root/build/arm-cortex-m4f}"
jobs=$(nproc 2>/dev/null || echo 2)

configure() {  # dir preset [extra cmake args]
  local dir="$1" preset="$2"
  [[ -f "$dir/CMakeCache.txt" ]] && return 0
  if [[ "$dir" == "$root/build/$preset" ]]; then
    cmake --preset "$preset" >/dev/null
  elif [[ "$preset" == host-release ]]; then
    cmake -S "$root" -B "$dir" -G Ninja -DCMAKE_BUILD_TYPE=Release \
      -DCMAKE_CXX_FLAGS_RELEASE="-O2 -DNDEBUG" >/dev/null
  else
    cmake -S "$root" -B "$dir" -G Ninja --toolchain "$root/toolchain/arm-none-eabi-cortex-m4f.cmake" \
      -DCMAKE_BUILD_TYPE=Release -DCMAKE_C_FLAGS_RELEASE="-O2 -DNDEBUG" \
      -DCMAKE_CXX_FLAGS_RELEASE="-O2 -DNDEBUG" >/dev/null
  fi
}
build() {  # dir targets...: quiet unless it fails
  local dir="$1" log
  shift
  log="$(mktemp "${TMPDIR:-/tmp}/compare_host_target.build.XXXXXX")"
  if ! cmake --build "$dir" -j "$jobs" --target "$@" >"$log" 2>&1; then
    grep -E -A5 "error|FAILED" "$log" | head -40
    rm -f "$log"
    echo "compare_host_target: FAIL (cannot build $* in $dir)"
    exit 1
  fi
  rm -f "$log"
}
configure "$host_dir" host-release
configure "$arm_dir" arm-cortex-m4f
build "$host_dir" bodyschema
build "$arm_dir" bodyschema_fw_mps2_an386 bodyschema_fw_mps2_an386_ia bodyschema_fw_mps2_an386_ib
host_bin="$host_dir/firmware/host/bodyschema"
images="$arm_dir/firmware/mps2_an386"

if [[ -n "$keep" ]]; then
  work="$(mkdir -p "$keep" && cd "$keep" && pwd)"
else
  work="$(mktemp -d "${TMPDIR:-/tmp}/compare_host_target.XXXXXX")"
  trap 'rm -rf "$work"' EXIT
fi

stream="$work/ia_avoid_$steps.csv"
"$host_bin" --no-progress run ia_avoid --steps "$steps" --record "$stream" >/dev/null

# The damaged copy: every 97th row dropped (a gap), s3 blank every 50th row (missing
# samples), a row of too few fields every 400th, one row going back in time.
damaged="$work/ia_avoid_${steps}_damaged.csv"
awk -F, -v OFS=, '
  NR == 1 { print; next }
  NR % 97 == 0 { next }
  NR % 50 == 0 { $5 = "" }
  NR % 400 == 0 { print $1, $2 }
  NR == 1000 { print 0, $2, $3, $4, $5, $6, $7, $8, $9, $10, $11, $12, $13 }
  { print }' "$stream" >"$damaged"

if [[ $update_golden == 1 ]]; then
  mkdir -p tests/target/data
  cp "$stream" tests/target/data/ia_avoid_3000.csv
  "$host_bin" --no-progress replay tests/target/data/ia_avoid_3000.csv --method paper \
    --dump tests/target/data/ia_avoid_3000.schema.txt >/dev/null
  echo "compare_host_target: rewrote tests/target/data/ia_avoid_3000.{csv,schema.txt} ($steps steps)"
fi

failures=0
compare() {  # name image stream method [options...]
  local name="$1" image="$2" input="$3" method="$4"
  shift 4
  local host_txt="$work/$name.host.txt" target_txt="$work/$name.target.txt"
  cases=$((cases + 1))
  if ! "$host_bin" --no-progress replay "$input" --method "$method" --dump "$host_txt" "$@" >"$work/$name.host.log" 2>&1; then
    echo "FAIL $name: the host replay failed:"; tail -5 "$work/$name.host.log"
    failures=$((failures + 1)); return
  fi
  if ! tools/arm/qemu-run.sh "$images/$image.elf" --icount --timeout 600 -- \
      run --stream "$input" --method "$method" --dump "$target_txt" "$@" >"$work/$name.target.log" 2>&1; then
    echo "FAIL $name: the QEMU run failed:"; tail -5 "$work/$name.target.log"
    failures=$((failures + 1)); return
  fi
  if cmp -s "$host_txt" "$target_txt"; then
    echo "PASS $name: host and $image bit-exact ($method, $(grep -c '^pair ' "$host_txt") pairs," \
         "$(sed -n 's/^counters //p' "$host_txt"))"
  else
    echo "FAIL $name: host and $image differ in $(diff "$host_txt" "$target_txt" | grep -c '^<') lines:"
    diff "$host_txt" "$target_txt" | head -20
    failures=$((failures + 1))
  fi
}

cases=0
compare ia bodyschema_fw_mps2_an386_ia "$stream" paper
compare ib bodyschema_fw_mps2_an386_ib "$stream" paper --window 80 --max-lag 200
compare 3d_k5 bodyschema_fw_mps2_an386 "$stream" paper --dims 3 --every 5 --learning-rate 0.002 --epsilon 0.05
compare ia_damaged bodyschema_fw_mps2_an386_ia "$damaged" paper
compare ia_robust bodyschema_fw_mps2_an386 "$stream" robust
compare ia_robust_lag4 bodyschema_fw_mps2_an386 "$stream" robust --similarity-lag-step 4
compare 3d_k5_robust bodyschema_fw_mps2_an386 "$stream" robust --dims 3 --every 5 --learning-rate 0.002 --epsilon 0.05
compare ia_damaged_robust bodyschema_fw_mps2_an386 "$damaged" robust
ii_stream="$work/ii_two_robots_20000.csv"
"$host_bin" --no-progress run ii_two_robots --steps 20000 --record "$ii_stream" >/dev/null
compare ii_robust bodyschema_fw_mps2_an386 "$ii_stream" robust --window 80 --max-lag 120

if [[ $failures -eq 0 ]]; then
  echo "compare_host_target: PASS ($cases cases, I-a streams of $steps steps, host $(uname -m) vs Cortex-M4 under QEMU)"
else
  echo "compare_host_target: FAIL ($failures of $cases cases differ; outputs in ${keep:-a temporary directory, rerun with --keep DIR})"
  exit 1
fi
