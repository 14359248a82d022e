#!/usr/bin/env bash
# Golden outputs: runs a scenario through the host firmware and compares its CSV
# outputs with the committed copies, byte for byte, so any numeric change shows up in
# review as a diff. To accept a deliberate change: BODYSCHEMA_UPDATE_GOLDEN=1 ctest -R golden
#   check_golden.sh BODYSCHEMA_BINARY GOLDEN_DIR SCENARIO STEPS [METHOD]
# METHOD: paper (files SCENARIO_STEPS_*.csv) or robust (SCENARIO_STEPS_robust_*.csv).
set -euo pipefail
bin=$1 golden=$2 scenario=$3 steps=$4 method=${5:-paper}
tag="${scenario}_${steps}"
[[ "$method" == paper ]] || tag="${tag}_${method}"
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
"$bin" run "$scenario" --steps "$steps" --seed 1 --method "$method" --no-progress --out "$work" >/dev/null
status=0
for f in errors.csv distance.csv similarity.csv; do
  want="$golden/${tag}_$f"
  if [[ "${BODYSCHEMA_UPDATE_GOLDEN:-0}" == 1 ]]; then
    cp "$work/$f" "$want"
    echo "updated $want"
  elif ! diff -u "$want" "$work/$f" > "$work/diff"; then
    echo "GOLDEN MISMATCH: $f differs from $want:"
    head -40 "$work/diff"
    status=1
  fi
done
[[ $status == 0 ]] && echo "golden outputs match: $scenario, $steps steps, method $method"
exit $status
