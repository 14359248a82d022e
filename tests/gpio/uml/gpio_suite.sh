#!/usr/bin/env bash
# The GPIO suite: runs inside user-mode Linux (tools/uml/uml-run.sh, the kernel from
# tools/uml/build-kernel.sh: gpio-sim built in), once for all checks. Each check makes
# its own simulated chip through configfs (tools/uml/gpio-sim-setup.sh). Writes
# OUT/results.txt, one line per check:
#   PASS name | FAIL name: why
# and each check's files and logs into OUT/ (the host reads them after).
#   gpio_suite.sh BUILD_DIR SOURCE_DIR OUT_DIR
# The checks of the project's GPIO programs run when those are built (BUILD_DIR has
# them); tests/gpio/uml/CMakeLists.txt registers them under the same condition.
set -u
B=$(cd "$1" && pwd)
S=$(cd "$2" && pwd)
OUT=$3
SETUP=$S/tools/uml/gpio-sim-setup.sh
mkdir -p "$OUT"
: > "$OUT/results.txt"
cd "$OUT" || exit 1
start_s=$(date +%s.%N)

pass() { echo "PASS $1" >> results.txt; echo "PASS $1"; }
fail() { echo "FAIL $1: $2" >> results.txt; echo "FAIL $1: $2"; }
# sim DEV LINES LABEL [LINE_NAME...]: make a chip; sets chip= sysfs= name= label=
# lines=, or sim_error= (and returns 1)
sim() {
  local out
  sysfs="" sim_error=""
  out=$("$SETUP" create "$@" 2>&1) || { sim_error="gpio-sim-setup.sh create $*: $out"; return 1; }
  eval "$(tr ' ' '\n' <<< "$out")"
}
# wait_used LABEL OFFSET: until a consumer has requested the line (at most 5 s)
wait_used() {
  for _ in $(seq 100); do
    gpioinfo "$1" 2>/dev/null | grep -Eq "^\s*line\s+$2:.*\[used" && return 0
    sleep 0.05
  done
  return 1
}

# ---------------------------------------------------------------------------------
# A. The kernel's GPIO simulator seen through Debian's libgpiod 1.6.3 tools: the
#    chip this suite's other checks stand on.
sim smoke 4 bodyschema-smoke
smoke_sysfs=$sysfs
why=$sim_error
gap_s=0.2
gpiomon -b -n 6 -F '%o %e %s %n' bodyschema-smoke 2 > gpiomon.txt 2> gpiomon.err &
mon=$!
[[ -z "$why" ]] && ! wait_used bodyschema-smoke 2 && why="gpiomon never requested line 2 ($(cat gpiomon.err))"
if [[ -z "$why" ]]; then
  for _ in 1 2 3; do
    echo pull-up > "$smoke_sysfs/sim_gpio2/pull"; sleep $gap_s
    echo pull-down > "$smoke_sysfs/sim_gpio2/pull"; sleep $gap_s
  done
fi
( sleep 5; kill $mon 2>/dev/null ) &
wait $mon
mon_rc=$?
[[ -z "$why" && $mon_rc -ne 0 ]] && why="gpiomon exit $mon_rc ($(cat gpiomon.err))"
[[ -z "$why" && $(wc -l < gpiomon.txt) -ne 6 ]] && why="gpiomon reported $(wc -l < gpiomon.txt) events for 6 edges"
[[ -z "$why" && "$(awk '{printf "%s%s", $1, $2}' gpiomon.txt)" != "212021202120" ]] &&
  why="events (offset type) not rising/falling on line 2 in turn: $(tr '\n' ';' < gpiomon.txt)"
# (timestamps: each edge at least half the pause after the one before; the pauses are
# sleeps, so only the lower bound holds on a loaded machine)
if [[ -z "$why" ]]; then
  gaps=$(awk '{t = $3 + $4 / 1e9; if (NR > 1) printf "%.3f ", t - p; p = t}' gpiomon.txt)
  echo "gpiomon_edges: gaps between edge timestamps (s): $gaps (pulls flipped every ${gap_s}s)" >&2
  for g in $gaps; do
    awk -v g="$g" -v p=$gap_s 'BEGIN {exit !(g >= p / 2)}' || why="edge timestamps $g s apart for pulls ${gap_s}s apart: $gaps"
  done
fi
[[ -z "$why" ]] && pass gpiomon_edges || fail gpiomon_edges "$why"

why=$sim_error
echo pull-up > "$smoke_sysfs/sim_gpio3/pull"
v_up=$(gpioget bodyschema-smoke 3 2>&1)
echo pull-down > "$smoke_sysfs/sim_gpio3/pull"
v_down=$(gpioget bodyschema-smoke 3 2>&1)
[[ -n "$why" || "$v_up/$v_down" == "1/0" ]] || why="gpioget read '$v_up' with pull-up and '$v_down' with pull-down"
[[ -z "$why" ]] && pass gpioget_reads_pull || fail gpioget_reads_pull "$why"

why=$sim_error
gpioset --mode=signal bodyschema-smoke 1=1 2> gpioset.err &
set_pid=$!
[[ -z "$why" ]] && ! wait_used bodyschema-smoke 1 && why="gpioset never requested line 1 ($(cat gpioset.err))"
held=$(cat "$smoke_sysfs/sim_gpio1/value" 2>&1)
info=$(gpioinfo bodyschema-smoke | grep -E '^\s*line\s+1:')
kill $set_pid 2>/dev/null
wait $set_pid 2>/dev/null
[[ -z "$why" && "$held" != 1 ]] && why="sim_gpio1/value read '$held' while gpioset drove the line high"
[[ -z "$why" ]] && ! grep -q '"gpioset".*output' <<< "$info" && why="gpioinfo does not show gpioset's output: $info"
[[ -z "$why" ]] && pass gpioset_drives_value || fail gpioset_drives_value "$why"
[[ -n "$sim_error" ]] || "$SETUP" remove smoke || echo "gpio suite: cannot remove the smoke chip" >&2

# ---------------------------------------------------------------------------------
# The project's GPIO programs (built when libgpiod was found).
FW=$B/firmware/host_gpio/bodyschema-gpio
if [[ -x "$FW" ]]; then
  # B. Errors a user meets first: the chip is not there, a line is held by another
  #    program. The message names the chip, the line, the holder and the fix.
  sim errs 4 bodyschema-errs
  why=$sim_error
  printf 'chip = "bodyschema-nochip"\nmode = "edges"\nsample_period_us = 6400\nlines = [0, 1]\n' > nochip.toml
  timeout 20 "$FW" --config nochip.toml --params ia_avoid 2> nochip.err
  rc=$?
  [[ -z "$why" && $rc -ne 2 ]] && why="exit $rc for a missing chip (expected 2): $(cat nochip.err)"
  [[ -z "$why" ]] && ! grep -q "gpio chip 'bodyschema-nochip': no such chip.*gpiodetect" nochip.err &&
    why="message does not name the chip and the fix: $(cat nochip.err)"
  [[ -z "$why" ]] && pass missing_chip || fail missing_chip "$why"

  why=$sim_error
  printf 'chip = "bodyschema-errs"\nmode = "edges"\nsample_period_us = 6400\nlines = [0, 1, 2, 3]\n' > busy.toml
  gpioset --mode=signal bodyschema-errs 2=1 2> busy_gpioset.err &
  holder=$!
  [[ -z "$why" ]] && ! wait_used bodyschema-errs 2 && why="gpioset never took line 2 ($(cat busy_gpioset.err))"
  timeout 20 "$FW" --config busy.toml --params ia_avoid 2> busy.err
  rc=$?
  kill $holder 2>/dev/null
  wait $holder 2>/dev/null
  [[ -z "$why" && $rc -ne 2 ]] && why="exit $rc for a busy line (expected 2): $(cat busy.err)"
  [[ -z "$why" ]] && ! grep -Eq "gpio chip 'bodyschema-errs', (sensor 2: )?line 2: busy, held by 'gpioset'.*gpioinfo" busy.err &&
    why="message does not name the line and its holder: $(cat busy.err)"
  # (and the lines it did take are given back: the same config now opens)
  if [[ -z "$why" ]]; then
    timeout 20 "$FW" --config busy.toml --params ia_avoid --idle-exit-ms 300 2> busy_after.err
    rc=$?
    [[ $rc -eq 0 ]] || why="once gpioset let go, the same config failed (exit $rc): $(tail -2 busy_after.err)"
  fi
  [[ -z "$why" ]] && pass busy_line || fail busy_line "$why"
  [[ -n "$sim_error" ]] || "$SETUP" remove errs || echo "gpio suite: cannot remove the errs chip" >&2
else
  echo "gpio suite: $FW not built: its checks not run (tests/gpio/uml/CMakeLists.txt registers them only with it)"
fi

# Completed: each check's verdict is in results.txt (the CTest cases gpio_uml.* read it).
echo "gpio suite: $(grep -c '^PASS' results.txt) passed, $(grep -c '^FAIL' results.txt) failed in $(awk -v s="$start_s" -v e="$(date +%s.%N)" 'BEGIN {printf "%.1f", e - s}') s"
exit 0
