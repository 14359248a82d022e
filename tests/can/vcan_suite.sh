#!/usr/bin/env bash
# The vcan suite: runs inside user-mode Linux (tools/vcan/uml-run.sh) with vcan0 and
# vcan1 up, once for all checks. Writes OUT/results.txt, one line per check:
#   PASS name | FAIL name: why
# and each check's files and logs into OUT/ (the host-side checks read them after).
#   vcan_suite.sh BUILD_DIR SOURCE_DIR OUT_DIR
set -u
B=$1
S=$2
OUT=$3
FW=$B/firmware/host_can/bodyschema-can
NODE=$B/host_sim/tools/bodyschema-can-node
PY=/usr/bin/python3
mkdir -p "$OUT"
: > "$OUT/results.txt"
cd "$OUT"

pass() { echo "PASS $1" >> results.txt; echo "PASS $1"; }
fail() { echo "FAIL $1: $2" >> results.txt; echo "FAIL $1: $2"; }
# kv FILE KEY: a value from a --summary file (empty when absent)
kv() { sed -n "s/^$2=//p" "$1" 2>/dev/null | head -1; }
# Sample frames / schema frames of a candump log, as ID#DATA in order.
samples_of() { awk '$3 ~ /^1[08][0-9A-F]#/ {print $3}' "$1"; }
# (positions and labels; the counters are compared in the CSV, and heartbeats between
# publications depend on timing)
schema_of() { awk '$3 ~ /^51[01]#/ {print $3}' "$1"; }
steps=1000
speed=10

# ---------------------------------------------------------------------------------
# A. virtual sensor node -> vcan0 -> firmware -> schema frames; candump captures all.
candump -L vcan0 > capture.log &
dump=$!
timeout 60 "$FW" --iface vcan0 --params ia_avoid --idle-exit-ms 1000 --schema-csv can.csv \
  --schema-log can_schema.log --summary can.sum 2> can.err &
fw=$!
sleep 0.4
timeout 60 "$NODE" ia_avoid --steps $steps --iface vcan0 --speed $speed --log node_sent.log --csv node.csv 2> node.err
wait $fw
fw_rc=$?
sleep 0.2
kill $dump 2>/dev/null
wait $dump 2>/dev/null
timeout 60 "$FW" --scenario ia_avoid --steps $steps --schema-iface none --schema-csv direct.csv \
  --schema-log direct_schema.log --summary direct.sum 2> direct.err

why=""
# A machine too busy to keep the pace loses frames for real; say so rather than guess.
overloaded() { grep -h 'skipped: more than 100 periods late' "$@" 2>/dev/null | head -1; }
[[ $fw_rc -eq 0 ]] || why="firmware exit $fw_rc ($(tail -1 can.err))"
[[ -z "$why" && "$(kv can.sum samples)" != "$steps" ]] && why="firmware got $(kv can.sum samples) samples, expected $steps"
[[ -z "$why" && "$(kv can.sum frames_lost)" != 0 ]] && why="$(kv can.sum frames_lost) frames lost on a lossless bus"
[[ -z "$why" && "$(kv can.sum malformed)" != 0 ]] && why="$(kv can.sum malformed) malformed"
[[ -z "$why" ]] && ! cmp -s direct.csv can.csv && why="schema over CAN differs from the direct host run (diff direct.csv can.csv)"
[[ -z "$why" ]] && ! diff -q <(schema_of capture.log) <(schema_of direct_schema.log) >/dev/null &&
  why="schema frames on vcan0 differ from the direct run's frames"
[[ -z "$why" && $(schema_of capture.log | wc -l) -lt 100 ]] && why="too few schema frames captured"
[[ -n "$why" && -n "$(overloaded node.err)" ]] && why="$why; $(overloaded node.err)"
[[ -z "$why" ]] && pass sensor_to_schema || fail sensor_to_schema "$why"

why=""
diff -q <(samples_of capture.log) <(samples_of node_sent.log) >/dev/null || why="candump's capture differs from what the node sent"
[[ -z "$why" && $(samples_of capture.log | wc -l) -ne $((steps * 3)) ]] && why="captured $(samples_of capture.log | wc -l) sample frames, sent $((steps * 3))"
[[ -z "$why" ]] && pass candump_capture || fail candump_capture "$why"

# ---------------------------------------------------------------------------------
# B. canplayer replays the capture (sample frames only) into our receiver, with foreign
#    traffic from cangen; python-can listens to our schema frames.
grep -E ' vcan0 1[08][0-9A-F]#' capture.log > samples_only.log
rm -f py_ready
timeout 60 "$PY" "$S/tests/can/py_schema_listener.py" vcan0 py_schema.txt py_ready 2> py.err &
py=$!
for _ in $(seq 100); do [[ -f py_ready ]] && break; sleep 0.05; done
timeout 60 "$FW" --iface vcan0 --params ia_avoid --idle-exit-ms 1000 --schema-csv replay.csv --summary replay.sum 2> replay.err &
fw=$!
timeout 60 "$FW" --iface vcan0 --params ia_avoid --idle-exit-ms 1000 --no-kernel-filter --schema-iface none \
  --schema-csv nofilter.csv --summary nofilter.sum 2> nofilter.err &
fw2=$!
sleep 0.4
cangen vcan0 -I 300 -L 8 -g 3 -n 1000 &
gen1=$!
cangen vcan0 -e -I 1ABCDE00 -L 4 -g 5 -n 600 &
gen2=$!
timeout 60 canplayer -I samples_only.log
wait $gen1 $gen2 2>/dev/null
wait $fw
fw_rc=$?
wait $fw2
wait $py
py_rc=$?

why=""
[[ $fw_rc -eq 0 ]] || why="firmware exit $fw_rc ($(tail -1 replay.err))"
[[ -z "$why" ]] && ! cmp -s direct.csv replay.csv && why="schema from the canplayer replay differs from the direct run"
[[ -z "$why" ]] && pass canplayer_replay || fail canplayer_replay "$why"

why=""
[[ "$(kv replay.sum unknown_id)" == 0 && "$(kv replay.sum malformed)" == 0 ]] ||
  why="with kernel filters, foreign frames reached the receiver (unknown_id $(kv replay.sum unknown_id))"
[[ -z "$why" && "$(kv nofilter.sum unknown_id)" -lt 1000 ]] && why="without kernel filters, only $(kv nofilter.sum unknown_id) foreign frames counted"
[[ -z "$why" ]] && ! cmp -s direct.csv nofilter.csv && why="foreign traffic changed the schema (no kernel filter)"
[[ -z "$why" ]] && pass foreign_traffic_ignored || fail foreign_traffic_ignored "$why"

why=""
[[ $py_rc -eq 0 ]] || why="python-can listener exit $py_rc ($(tail -1 py.err))"
[[ -z "$why" ]] && ! diff -q <(grep -E '^51[01]#' py_schema.txt) <(schema_of direct_schema.log) >/dev/null &&
  why="python-can received different schema frames ($(wc -l < py_schema.txt) lines)"
[[ -z "$why" ]] && pass python_can_receives_schema || fail python_can_receives_schema "$why"

# ---------------------------------------------------------------------------------
# C. Faults on the way: frames left out, cut short, 300 whole instants lost (more than
#    the counter's 256: only the receive times tell), garbage on a sample id.
# (idle exit after 3 s: the run of 300 lost instants is 1.9 s of silence)
timeout 60 "$FW" --iface vcan0 --params ia_avoid --idle-exit-ms 3000 --schema-iface none --summary loss.sum 2> loss.err &
fw=$!
sleep 0.4
timeout 60 "$NODE" ia_avoid --steps $steps --iface vcan0 --speed $speed --drop-every 7 --malformed-every 11 \
  --drop-instants 400:300 2> loss_node.err
cansend vcan0 100#01
cansend vcan0 101#0102030405060708
wait $fw
left=$(sed -n 's/.*cut short), \([0-9]*\) left out.*/\1/p' loss_node.err)
cut=$(sed -n 's/.*(\([0-9]*\) cut short).*/\1/p' loss_node.err)
why=""
[[ "$(kv loss.sum samples)" == "$steps" ]] || why="$(kv loss.sum samples) samples, expected $steps: time was joined or invented"
[[ -z "$why" && "$(kv loss.sum instants_lost)" != 300 ]] && why="$(kv loss.sum instants_lost) whole instants lost, expected 300"
[[ -z "$why" && "$(kv loss.sum frames_lost)" != $((left + cut)) ]] && why="frames_lost $(kv loss.sum frames_lost), expected $left left out + $cut cut short"
[[ -z "$why" && "$(kv loss.sum frames_malformed)" != $((cut + 2)) ]] && why="frames_malformed $(kv loss.sum frames_malformed), expected $cut + 2"
[[ -z "$why" && "$(kv loss.sum samples_missing)" -lt $((300 * 12)) ]] && why="samples_missing $(kv loss.sum samples_missing)"
[[ -z "$why" ]] && pass lost_and_malformed_frames || fail lost_and_malformed_frames "$why"

# ---------------------------------------------------------------------------------
# D. The interface goes down and up, then is deleted and re-created, mid-stream. The
# firmware waits 5 s without frames before it ends: on a loaded machine the user-mode
# kernel can stall for seconds around the re-creation, and an earlier exit would drop
# the stream's last instants (seen as "996 samples, expected 1000" at load 6).
timeout 90 "$FW" --iface vcan0 --params ia_avoid --idle-exit-ms 5000 --summary down.sum 2> down.err &
fw=$!
sleep 0.4
# Slower than the other checks: user-mode Linux runs the node and the firmware on one
# virtual CPU, and at 10x real time a stall there made the node skip instants (it says
# so) and the receiver count them, which this check would read as invented time.
timeout 90 "$NODE" ia_avoid --steps 1000 --iface vcan0 --speed 4 --drop-while-down 2> down_node.err &
node=$!
sleep 1.2
ip link set down vcan0
sleep 0.6
ip link set up vcan0
sleep 1.0
ip link del vcan0
sleep 0.4
ip link add dev vcan0 type vcan
ip link set up vcan0
wait $node
wait $fw
fw_rc=$?
lost_down=$(sed -n 's/.*, \([0-9]*\) lost while the interface was down.*/\1/p' down_node.err)
why=""
[[ $fw_rc -eq 0 ]] || why="firmware exit $fw_rc ($(tail -1 down.err))"
[[ -z "$why" && "$(kv down.sum went_down)" -lt 2 ]] && why="went_down $(kv down.sum went_down), expected 2"
[[ -z "$why" && "$(kv down.sum came_back)" -lt 2 ]] && why="came_back $(kv down.sum came_back), expected 2"
[[ -z "$why" && "$(kv down.sum samples)" != 1000 ]] && why="$(kv down.sum samples) samples, expected 1000"
# The node loses what it sends while down; the receiver also what was sent in the
# moments before it had re-bound to the re-created interface. How many that is depends
# on scheduling (a user-mode kernel on a loaded machine can stall for most of a second),
# so only the lower bound is asserted: every loss is counted, none is hidden. That the
# lost instants are delivered as missing samples, not joined, is the samples check above.
lost=$(kv down.sum frames_lost)
[[ -z "$why" && $lost -lt ${lost_down:-0} ]] && why="frames_lost $lost, the node lost $lost_down"
echo "interface_down_up_recreated: the node lost ${lost_down:-0} frames while down, the receiver counted $lost" >&2
[[ -z "$why" && "${lost_down:-0}" -lt 30 ]] && why="the node lost only ${lost_down:-0} frames while down"
[[ -z "$why" ]] && ! grep -q "vcan0 is down: 'ip link set up vcan0'" down.err && why="no clear 'down' message: $(head -3 down.err)"
[[ -z "$why" ]] && ! grep -q "vcan0 is back" down.err && why="no 'back' message"
[[ -z "$why" && "$(kv down.sum publications)" -lt 8 ]] && why="only $(kv down.sum publications) publications"
[[ -z "$why" && "$(kv down.sum schema_frames_unsent)" != 0 ]] && why="$(kv down.sum schema_frames_unsent) schema frames never sent"
[[ -n "$why" && -n "$(overloaded down_node.err)" ]] && why="$why; $(overloaded down_node.err)"
[[ -z "$why" ]] && pass interface_down_up_recreated || fail interface_down_up_recreated "$why"

why=""
timeout 20 "$FW" --iface vcan9 --sensors 12 2> missing.err
rc=$?
[[ $rc -eq 2 ]] || why="exit $rc for a missing interface"
[[ -z "$why" ]] && ! grep -q "vcan9: no such network interface.*ip link add dev vcan9 type vcan" missing.err && why="message: $(cat missing.err)"
ip link set vcan1 down && ip link set vcan1 mtu 16 && ip link set vcan1 up
timeout 20 "$FW" --iface vcan1 --sensors 12 --fd 2> nofd.err
rc=$?
ip link set vcan1 down && ip link set vcan1 mtu 72 && ip link set vcan1 up
[[ -z "$why" && $rc -ne 2 ]] && why="exit $rc for CAN FD on a classic-only interface"
[[ -z "$why" ]] && ! grep -q "vcan1 does not do CAN FD (MTU 16): for a vcan, 'ip link set vcan1 mtu 72'" nofd.err && why="message: $(cat nofd.err)"
[[ -z "$why" ]] && pass clear_interface_errors || fail clear_interface_errors "$why"

# ---------------------------------------------------------------------------------
# E. A full transmit queue: vcan1 behind a token bucket (8 kbit/s, 5 frames) so writes
#    fail with ENOBUFS; every schema frame must still arrive, in order.
why=""
if tc qdisc add dev vcan1 root tbf rate 8kbit burst 80 limit 80 2> tc.err; then
  candump -L vcan1 > tbf_capture.log &
  dump=$!
  timeout 60 "$FW" --iface vcan0 --schema-iface vcan1 --params ia_avoid --idle-exit-ms 1000 --summary tbf.sum \
    --schema-log tbf_schema.log 2> tbf.err &
  fw=$!
  sleep 0.4
  timeout 60 "$NODE" ia_avoid --steps $steps --iface vcan0 --speed $speed 2> tbf_node.err
  wait $fw
  sleep 0.5
  kill $dump 2>/dev/null
  wait $dump 2>/dev/null
  tc qdisc del dev vcan1 root
  [[ "$(kv tbf.sum tx_busy)" -gt 0 ]] || why="the token bucket never refused a frame (tx_busy 0)"
  [[ -z "$why" && "$(kv tbf.sum schema_frames_unsent)" != 0 ]] && why="$(kv tbf.sum schema_frames_unsent) frames never sent"
  [[ -z "$why" ]] && ! diff -q <(awk '{print $3}' tbf_capture.log) <(awk '{print $3}' tbf_schema.log) >/dev/null &&
    why="captured $(wc -l < tbf_capture.log) schema frames, published $(wc -l < tbf_schema.log): output was lost or reordered"
  [[ -z "$why" && $(wc -l < tbf_capture.log) -lt 100 ]] && why="only $(wc -l < tbf_capture.log) frames"
else
  why="tc tbf: $(cat tc.err)"
fi
[[ -z "$why" ]] && pass transmit_queue_full || fail transmit_queue_full "$why"

# ---------------------------------------------------------------------------------
# F. Error frames are counted; a receive queue too small for the sender: the kernel's
#    drops (SO_RXQ_OVFL) are counted and their samples delivered as missing.
timeout 60 "$FW" --iface vcan0 --params ia_avoid --idle-exit-ms 1000 --schema-iface none --rcvbuf 1024 \
  --publish-every 0 --summary ovfl.sum 2> ovfl.err &
fw=$!
sleep 0.4
cansend vcan0 20000040#0000000000000000
cansend vcan0 20000004#0001000000000000
timeout 60 "$NODE" ia_avoid --steps 20000 --iface vcan0 --speed 0 2> ovfl_node.err
wait $fw
why=""
[[ "$(kv ovfl.sum error_frames)" == 2 && "$(kv ovfl.sum bus_off)" == 1 && "$(kv ovfl.sum controller_errors)" == 1 ]] ||
  why="error frames $(kv ovfl.sum error_frames), bus-off $(kv ovfl.sum bus_off), controller $(kv ovfl.sum controller_errors); expected 2, 1, 1"
[[ -z "$why" ]] && pass error_frames_counted || fail error_frames_counted "$why"
why=""
dropped=$(kv ovfl.sum rx_dropped)
lost=$(kv ovfl.sum frames_lost)
n=$(kv ovfl.sum samples)
[[ "${dropped:-0}" -gt 0 ]] || why="no drops provoked (rx_dropped 0)"
# Drops after the last frame received are neither reported nor known lost: a tail.
[[ -z "$why" && ( $lost -lt $((dropped - 150)) || $lost -gt $((dropped + 150)) ) ]] && why="frames_lost $lost for $dropped dropped by the kernel"
[[ -z "$why" && ( $n -gt 20000 || $n -lt 18000 ) ]] && why="$n samples for 20000 instants sent"
[[ -z "$why" && "$(kv ovfl.sum instants)" != "$n" ]] && why="instants $(kv ovfl.sum instants) but $n samples"
[[ -z "$why" && "$(kv ovfl.sum samples_missing)" -lt 1 ]] && why="no samples marked missing"
[[ -z "$why" ]] && pass receive_overflow_counted || fail receive_overflow_counted "$why"

# ---------------------------------------------------------------------------------
# G. CAN FD: 12 sensors in one 20-byte frame per instant.
timeout 60 "$FW" --iface vcan0 --fd --params ia_avoid --idle-exit-ms 1000 --schema-iface none --schema-csv fd.csv \
  --summary fd.sum 2> fd.err &
fw=$!
sleep 0.4
candump -L vcan0 > fd_capture.log &
dump=$!
timeout 60 "$NODE" ia_avoid --steps 800 --iface vcan0 --fd --speed 20 --log fd_sent.log 2> fd_node.err
wait $fw
kill $dump 2>/dev/null
wait $dump 2>/dev/null
timeout 60 "$FW" --scenario ia_avoid --steps 800 --schema-iface none --schema-csv fd_direct.csv 2> /dev/null
why=""
[[ "$(kv fd.sum samples)" == 800 && "$(kv fd.sum frames_received)" == 800 ]] || why="samples $(kv fd.sum samples), frames $(kv fd.sum frames_received); expected 800 each"
[[ -z "$why" ]] && ! cmp -s fd.csv fd_direct.csv && why="schema over CAN FD differs from the direct run"
[[ -z "$why" ]] && ! grep -Eq ' 180##[1357]' fd_capture.log && why="no CAN FD frames with BRS captured"
[[ -z "$why" ]] && pass can_fd_live || fail can_fd_live "$why"

# ---------------------------------------------------------------------------------
# H. Morphology events: a clustering that changes within 1000 steps (the paper's
#    similarity with lambda = 0.05 and epsilon = 0.3 gives 16 splits and merges on
#    ia_avoid) publishes BS_Event frames on vcan0; candump and python-can see them, equal
#    to the direct run's, and they carry the events the estimator reported.
ev_method=(--params ia_avoid --method paper --learning-rate 0.05 --epsilon 0.3)
candump -L vcan0 > events_capture.log &
dump=$!
rm -f py_ev_ready
timeout 60 "$PY" "$S/tests/can/py_schema_listener.py" vcan0 py_events.txt py_ev_ready 2> py_ev.err &
py=$!
for _ in $(seq 100); do [[ -f py_ev_ready ]] && break; sleep 0.05; done
timeout 60 "$FW" --iface vcan0 "${ev_method[@]}" --idle-exit-ms 1000 --events-csv events_can.csv \
  --summary events.sum 2> events.err &
fw=$!
sleep 0.4
timeout 60 "$NODE" ia_avoid --steps $steps --iface vcan0 --speed 20 2> events_node.err
wait $fw
fw_rc=$?
sleep 0.2
kill $dump 2>/dev/null
wait $dump 2>/dev/null
wait $py
py_rc=$?
timeout 60 "$FW" --scenario ia_avoid --steps $steps "${ev_method[@]}" --schema-iface none \
  --schema-log events_direct_schema.log --events-csv events_direct.csv 2> events_direct.err
events_of() { awk '$3 ~ /^503#/ {print $3}' "$1"; }
n_events=$(($(wc -l < events_direct.csv) - 1))
why=""
[[ $fw_rc -eq 0 ]] || why="firmware exit $fw_rc ($(tail -1 events.err))"
[[ -z "$why" && "$(kv events.sum samples)" != "$steps" ]] && why="firmware got $(kv events.sum samples) samples, expected $steps"
[[ -z "$why" && $n_events -lt 1 ]] && why="the direct run reported no morphology event"
[[ -z "$why" ]] && ! cmp -s events_direct.csv events_can.csv && why="events over CAN differ from the direct run's (diff events_direct.csv events_can.csv)"
[[ -z "$why" && "$(kv events.sum events_sent)" != "$n_events" ]] && why="events_sent $(kv events.sum events_sent), $n_events events"
[[ -z "$why" && $(events_of events_capture.log | wc -l) -ne $((2 * n_events)) ]] &&
  why="captured $(events_of events_capture.log | wc -l) BS_Event frames for $n_events events (2 pages each)"
[[ -z "$why" ]] && ! diff -q <(events_of events_capture.log) <(events_of events_direct_schema.log) >/dev/null &&
  why="BS_Event frames on vcan0 differ from the direct run's"
[[ -z "$why" && $py_rc -ne 0 ]] && why="python-can listener exit $py_rc ($(tail -1 py_ev.err))"
[[ -z "$why" ]] && ! diff -q <(grep -E '^503#' py_events.txt) <(events_of events_direct_schema.log) >/dev/null &&
  why="python-can received different BS_Event frames ($(grep -c '^503#' py_events.txt))"
[[ -n "$why" && -n "$(overloaded events_node.err)" ]] && why="$why; $(overloaded events_node.err)"
[[ -z "$why" ]] && pass morphology_events_on_bus || fail morphology_events_on_bus "$why"

# Completed: each check's verdict is in results.txt (the CTest cases can_vcan.* read it).
echo "vcan suite: $(grep -c '^PASS' results.txt) passed, $(grep -c '^FAIL' results.txt) failed"
exit 0
