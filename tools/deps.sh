#!/usr/bin/env bash
# Installs the Debian 12 packages a task needs, and only those that are missing.
#   tools/deps.sh build sim        # groups: build test sim arm can gpio kernel
# Idempotent: when every package is present it changes nothing and needs no network.
set -euo pipefail

declare -A GROUP=(
  [build]="cmake ninja-build g++ make pkg-config libeigen3-dev"
  [test]="libgtest-dev libgmock-dev libbenchmark-dev valgrind"
  [sim]="libtomlplusplus-dev libcli11-dev python3 python3-matplotlib python3-numpy"
  [arm]="gcc-arm-none-eabi libnewlib-arm-none-eabi libstdc++-arm-none-eabi-newlib qemu-system-arm"
  [can]="user-mode-linux can-utils iproute2 kmod python3-can python3-canmatrix tshark clang libclang-rt-14-dev"
  [gpio]="libgpiod-dev gpiod"
  # the user-mode Linux kernel with gpio-sim, from Debian's sources (tools/uml/build-kernel.sh)
  [kernel]="linux-source-6.1 make gcc libc6-dev bc bison flex xz-utils util-linux"
)

want=()
for g in "$@"; do
  [[ -n "${GROUP[$g]:-}" ]] || { echo "deps.sh: unknown group '$g' (known: ${!GROUP[*]})" >&2; exit 2; }
  for p in ${GROUP[$g]}; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || want+=("$p")
  done
done
[[ ${#want[@]} -eq 0 ]] && exit 0

echo "deps.sh: installing ${want[*]}"
sudo=()
if [[ $(id -u) -ne 0 ]]; then
  command -v sudo >/dev/null || { echo "deps.sh: need root (or sudo) to apt-get install ${want[*]}" >&2; exit 1; }
  sudo=(sudo)
fi
export DEBIAN_FRONTEND=noninteractive
# tshark asks whether non-root users may capture; answer no without a prompt.
echo "wireshark-common wireshark-common/install-setuid boolean false" | "${sudo[@]}" debconf-set-selections 2>/dev/null || true
"${sudo[@]}" apt-get update -qq
"${sudo[@]}" apt-get install -y -qq --no-install-recommends "${want[@]}"
