#!/usr/bin/env bash
# One check of the GPIO suite, from the results file it wrote (gpio_suite.sh).
#   gpio_result.sh OUT_DIR CHECK
out=$1; name=$2
if [[ ! -f "$out/results.txt" ]]; then
  echo "SKIP: the GPIO suite did not run (see the test gpio_uml_suite for why)"
  [[ "${CI:-}" == "true" ]] && exit 1
  exit 77
fi
line=$(grep -E "^(PASS|FAIL) $name(:|$)" "$out/results.txt" || true)
echo "${line:-FAIL $name: not in $out/results.txt}"
[[ "$line" == "PASS $name" ]]
