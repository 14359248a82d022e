#!/usr/bin/env bash
# On real hardware only: with a GPIO chip (/dev/gpiochipN) and BODYSCHEMA_GPIO_HW_CONFIG
# naming a config for its lines (hal/gpiod/examples/), bodyschema-gpio opens the lines
# and delivers 200 samples (edges: whatever the sensors see; SPI: with rate and jitter
# measured). Otherwise it says why and skips (exit 77).
#   gpio_hw_test.sh GPIO_FIRMWARE OUT_DIR
set -u
gpio=$1 out=$2
if ! ls /dev/gpiochip* > /dev/null 2>&1; then
  echo "gpio_hw: skipped: no /dev/gpiochipN on this machine (a Raspberry Pi or another board with GPIO runs it)"
  exit 77
fi
if [ -z "${BODYSCHEMA_GPIO_HW_CONFIG:-}" ]; then
  echo "gpio_hw: skipped: set BODYSCHEMA_GPIO_HW_CONFIG to a config for this board's lines (hal/gpiod/examples/)"
  exit 77
fi
mkdir -p "$out"
"$gpio" --config "$BODYSCHEMA_GPIO_HW_CONFIG" --steps 200 --window 20 --max-lag 10 --summary "$out/summary.txt" ||
  { echo "gpio_hw: bodyschema-gpio failed"; exit 1; }
cat "$out/summary.txt"
grep -q '^samples=200$' "$out/summary.txt" || { echo "gpio_hw: not 200 samples"; exit 1; }
