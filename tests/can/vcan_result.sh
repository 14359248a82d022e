#!/usr/bin/env bash
# One check of the vcan suite, from the results file it wrote (tests/can/vcan_suite.sh).
#   vcan_result.sh OUT_DIR CHECK
out=$1; name=$2
if [[ ! -f "$out/results.txt" ]]; then
  echo "SKIP: the vcan suite did not run (see the test can_vcan_suite for why)"
  [[ "${CI:-}" == "true" ]] && exit 1
  exit 77
fi
line=$(grep -E "^(PASS|FAIL) $name(:|$)" "$out/results.txt" || true)
echo "${line:-FAIL $name: not in $out/results.txt}"
[[ "$line" == "PASS $name" ]]
