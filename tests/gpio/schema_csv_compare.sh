#!/usr/bin/env bash
# bodyschema-gpio --replay writes the schema CSV of bodyschema-can byte for byte: the
# direct run of a scenario (bodyschema-can --scenario) and the replay of the same
# stream recorded as CSV (bodyschema-can-node --csv) through bodyschema-gpio give files
# that cmp equal. So a GPIO run and a direct replay are compared the same way.
#   schema_csv_compare.sh CAN_FIRMWARE CAN_NODE GPIO_FIRMWARE OUT_DIR
set -eu
can=$1 node=$2 gpio=$3 out=$4
rm -rf "$out" && mkdir -p "$out" && cd "$out"
"$node" ia_avoid --steps 1500 --csv stream.csv
"$can" --scenario ia_avoid --steps 1500 --schema-iface none --schema-csv direct.csv --summary direct.txt
"$gpio" --replay stream.csv --params ia_avoid --schema-csv replay.csv --summary replay.txt
grep -q '^samples=1500$' replay.txt || { echo "replay: not 1500 samples: $(cat replay.txt)"; exit 1; }
[ "$(wc -l < direct.csv)" -gt 100 ] || { echo "direct.csv has too few rows"; exit 1; }
cmp direct.csv replay.csv
# --steps stops early; the option set of the bodyschema CLI overrides --params.
"$gpio" --replay stream.csv --params ia_avoid --steps 700 --window 40 --summary short.txt
grep -q '^samples=700$' short.txt || { echo "--steps 700: $(cat short.txt)"; exit 1; }
echo "schema CSV of bodyschema-gpio --replay equals bodyschema-can --scenario: $(wc -l < direct.csv) lines"
