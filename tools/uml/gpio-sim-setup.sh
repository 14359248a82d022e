#!/bin/sh
# gpio-sim-setup.sh: make (or remove) a simulated GPIO chip with the kernel's gpio-sim
# driver, through configfs. Runs where gpio-sim is built in and configfs is mounted
# (inside tools/uml/uml-run.sh's guest; Documentation/admin-guide/gpio/gpio-sim.rst).
#
#   gpio-sim-setup.sh create DEV LINES LABEL [LINE_NAME...]
#   gpio-sim-setup.sh remove DEV
#
# create prints, one per line:
#   chip=/dev/gpiochipM                              the character device
#   sysfs=/sys/devices/platform/gpio-sim.N/gpiochipM the simulator's side of it:
#                                                    sim_gpioK/pull (pull-up / pull-down:
#                                                    what an input line reads) and
#                                                    sim_gpioK/value (what the line is)
#   name=gpiochipM label=LABEL lines=LINES
# LINE_NAMEs name lines 0, 1, ... in order. Exit 1 with the reason when it cannot.
set -eu

cfg=/sys/kernel/config/gpio-sim
die() { echo "gpio-sim-setup.sh: $*" >&2; exit 1; }

case "${1:-}" in
  create)
    [ $# -ge 4 ] || die "usage: gpio-sim-setup.sh create DEV LINES LABEL [LINE_NAME...]"
    dev=$2 lines=$3 label=$4
    shift 4
    [ -d "$cfg" ] || die "no $cfg: configfs is not mounted (mount -t configfs configfs /sys/kernel/config) or the kernel has no CONFIG_GPIO_SIM"
    [ ! -e "$cfg/$dev" ] || die "$cfg/$dev exists already (gpio-sim-setup.sh remove $dev)"
    mkdir "$cfg/$dev" "$cfg/$dev/bank0"
    echo "$lines" > "$cfg/$dev/bank0/num_lines"
    echo "$label" > "$cfg/$dev/bank0/label"
    k=0
    for n in "$@"; do
      mkdir "$cfg/$dev/bank0/line$k"
      echo "$n" > "$cfg/$dev/bank0/line$k/name"
      k=$((k + 1))
    done
    echo 1 > "$cfg/$dev/live" || die "cannot bring $dev live (dmesg says why)"
    platform=$(cat "$cfg/$dev/dev_name")
    name=$(cat "$cfg/$dev/bank0/chip_name")
    [ -c "/dev/$name" ] || die "$dev is live as $platform but /dev/$name is missing (devtmpfs not on /dev?)"
    sysfs="/sys/devices/platform/$platform/$name"
    [ -e "$sysfs/sim_gpio0/pull" ] || die "$dev: no $sysfs/sim_gpio0/pull"
    echo "chip=/dev/$name"
    echo "sysfs=$sysfs"
    echo "name=$name label=$label lines=$lines"
    ;;
  remove)
    [ $# -eq 2 ] || die "usage: gpio-sim-setup.sh remove DEV"
    dev=$2
    [ -d "$cfg/$dev" ] || die "no chip $dev under $cfg"
    echo 0 > "$cfg/$dev/live"
    for d in "$cfg/$dev"/bank*/line*; do [ -d "$d" ] && rmdir "$d"; done
    for d in "$cfg/$dev"/bank*; do [ -d "$d" ] && rmdir "$d"; done
    rmdir "$cfg/$dev"
    ;;
  *)
    die "usage: gpio-sim-setup.sh create DEV LINES LABEL [LINE_NAME...] | remove DEV"
    ;;
esac
