#!/usr/bin/env bash
# The main job: the host-simulated firmware on the paper's experiments, its default
# being Experiment I-a condition (c) (obstacle avoidance, 10,000 steps), with the error
# table beside the paper's numbers; then the other experiments for the figures.
#   tools/run.sh                 # one run per experiment, outputs in out/
#   tools/run.sh --runs 10       # average 10 seeds, as the paper's figures do
#   OUT=/tmp/o tools/run.sh      # another output folder
# Installs what it needs on a fresh Debian 12 machine first.
set -euo pipefail
cd "$(dirname "$0")/.."
tools/deps.sh build sim

out=${OUT:-out}
jobs=$(nproc 2>/dev/null || echo 2)
# Its own build tree without the test suite, so the main job needs no test packages.
cmake --preset host-release -B build/run -DBODYSCHEMA_TESTS=OFF -DBODYSCHEMA_BENCHMARKS=OFF >/dev/null
cmake --build build/run -j "$jobs" --target bodyschema >/dev/null
bin=build/run/firmware/host/bodyschema

# The main job: I-a (c).
"$bin" run ia_avoid --out "$out/ia_avoid" "$@"
# The rest of the paper, for Figs. 6-11 (I-a (a), (b); I-b; II).
for s in ia_rotate ia_random ib_walk ii_two_robots; do
  "$bin" run "$s" --out "$out/$s" "$@"
done
# Experiment II with the paper's literal similarity (eq. 8) as well, for Figs. 10 and 11.
"$bin" run ii_two_robots --method paper --out "$out/ii_two_robots_paper" "$@"
# Debian's interpreter, which has python3-matplotlib (a python3 earlier on PATH may not).
/usr/bin/python3 tools/figures.py "$out"
echo "figures and CSV files in $out/"
