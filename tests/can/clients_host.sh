#!/usr/bin/env bash
# The independent clients on logs made on this host (no CAN kernel needed): our node
# writes sensor frames, the firmware replays them and writes schema frames, then
# python-can, canmatrix (with the committed DBC file) and tshark read them.
#   clients_host.sh BUILD_DIR SOURCE_DIR OUT_DIR
set -euo pipefail
B=$1; S=$2; OUT=$3
rm -rf "$OUT"; mkdir -p "$OUT"; cd "$OUT"
"$B/host_sim/tools/bodyschema-can-node" ia_avoid --steps 1000 --log node_sent.log --csv node.csv 2> node.err
"$B/host_sim/tools/bodyschema-can-node" ia_avoid --steps 200 --fd --log fd_sent.log 2> fd_node.err
"$B/firmware/host_can/bodyschema-can" --candump node_sent.log --params ia_avoid --schema-log direct_schema.log \
  --schema-csv direct.csv 2> fw.err
# A clustering that changes within 1000 steps (the paper's similarity, lambda = 0.05,
# epsilon = 0.3: 16 splits and merges), so there are morphology event frames to decode.
"$B/firmware/host_can/bodyschema-can" --candump node_sent.log --params ia_avoid --method paper --learning-rate 0.05 \
  --epsilon 0.3 --schema-log events_schema.log --events-csv events_direct.csv 2> events_fw.err
exec /usr/bin/python3 "$S/tests/can/check_clients.py" "$OUT" --dbc "$S/hal/can_protocol/bodyschema.dbc"
