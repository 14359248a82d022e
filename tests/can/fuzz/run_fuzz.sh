#!/usr/bin/env bash
# Runs each CAN fuzz target for SECONDS (default 20) from its seed corpus, in a
# scratch copy (the repository's corpus is not changed). Fails on any crash or
# sanitizer report; prints the executions done.
#   tests/can/fuzz/run_fuzz.sh FUZZER_DIR [SECONDS]
set -euo pipefail
dir=$1
secs=${2:-20}
here=$(cd "$(dirname "$0")" && pwd)
if [[ ! -x "$dir/candump_line_fuzz" ]]; then
  echo "run_fuzz.sh: SKIP: the fuzz targets were not built (clang++ with libFuzzer is needed)" >&2
  exit 77
fi
work=$(mktemp -d /tmp/bodyschema-fuzz.XXXXXX)
trap 'rm -rf "$work"' EXIT
status=0
for t in candump_line sample_frames; do
  mkdir -p "$work/$t"
  cp "$here/corpus/$t/"* "$work/$t/" 2>/dev/null || true
  if "$dir/${t}_fuzz" -max_total_time="$secs" -print_final_stats=1 -rss_limit_mb=1024 \
      -artifact_prefix="$work/" "$work/$t" > "$work/$t.log" 2>&1; then
    echo "$t: $(grep -E 'stat::number_of_executed_units' "$work/$t.log" | awk '{print $2}') executions in ${secs}s, no crash"
  else
    echo "$t: FAILED"
    tail -40 "$work/$t.log"
    status=1
  fi
done
exit $status
