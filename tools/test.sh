#!/usr/bin/env bash
# The whole test suite, as CI runs it. On a fresh Debian 12 machine it installs what
# it needs first.
#   tools/test.sh            # everything
#   tools/test.sh -L unit    # extra arguments go to ctest (e.g. a label subset)
set -euo pipefail
cd "$(dirname "$0")/.."
tools/deps.sh build test sim can gpio kernel

jobs=$(nproc 2>/dev/null || echo 2)
# ctest shows a skipped test only as "Skipped" (and nothing when a stage fails first);
# each skip prints why ("NAME: skipped: WHY", or "...SKIP: WHY" from the user-mode Linux
# and fuzz scripts), and this repeats those lines after a stage that passed.
say_skips() {
  local log="$1/Testing/Temporary/LastTest.log"
  [[ -f "$log" ]] && grep -aE '^[A-Za-z0-9_.-]+: skipped: |^([A-Za-z0-9_.-]+: )?SKIP: ' "$log" |
    sort -u | sed 's/^/test.sh: /' || true
}
# Tests labelled known_gap assert an acceptance bar the project does not meet yet; they
# are listed here, not run (run them with: ctest --preset host-release -L known_gap).
echo "test.sh: not run (label known_gap, see docs/REPRODUCTION.md): paper_scenarios_ib (I-b accuracy bar), paper_scenarios_ii_bar (Experiment II partition within 8,000 / 2,000 steps on every seed), gpio_uml.spi_adc_exact_codes (every SPI code exact through the polled ADC model in user-mode Linux, docs/UML_KERNEL.md)"
exclude=(-LE known_gap)
# The GPIO tests (label gpio) boot a user-mode Linux kernel with the gpio-sim driver,
# built from Debian's kernel sources once per machine and config, then cached
# (tools/uml/build-kernel.sh; a few minutes on 2 cores). It is built in the background,
# at low priority, while the sanitizer stage runs, and waited for before the release
# tests. With a label subset the test gpio_uml_kernel builds it when a gpio test needs it.
kernel_pid=""
if [[ $# -eq 0 ]]; then
  mkdir -p build
  kernel_start=$(date +%s)
  nice -n 10 tools/uml/build-kernel.sh >build/uml-kernel.log 2>&1 &
  kernel_pid=$!
fi
# 1. Every test under AddressSanitizer + UndefinedBehaviorSanitizer.
cmake --preset host-debug >/dev/null
cmake --build --preset host-debug -j "$jobs"
ctest --preset host-debug "${exclude[@]}" "$@"
say_skips build/host-debug
# 2. The optimised build: the same unit tests again (vectorised paths) and the
#    benchmark smoke run.
cmake --preset host-release >/dev/null
cmake --build --preset host-release -j "$jobs"
if [[ -n "$kernel_pid" ]]; then
  # (77: it cannot be built here and says why; the gpio tests then skip, except in CI)
  kernel_rc=0
  wait "$kernel_pid" || kernel_rc=$?
  if [[ $kernel_rc -ne 0 && $kernel_rc -ne 77 ]]; then
    echo "test.sh: building the GPIO test kernel failed (exit $kernel_rc); its log:" >&2
    tail -30 build/uml-kernel.log >&2
    exit "$kernel_rc"
  fi
  [[ $kernel_rc -eq 77 ]] && tail -3 build/uml-kernel.log
  [[ $kernel_rc -eq 0 ]] && echo "test.sh: GPIO test kernel ready $(( $(date +%s) - kernel_start ))s after it was started (in the background)"
fi
ctest --preset host-release "${exclude[@]}" "$@"
say_skips build/host-release
# 3. Cortex-M4: both boards build, the QEMU image tests (label target) pass, and the
#    image's schema equals the host build's bit for bit on recorded streams. Skipped
#    only when a label subset was asked for (the arguments are ctest's).
if [[ $# -eq 0 ]]; then
  tools/deps.sh arm
  cmake --preset arm-cortex-m4f >/dev/null
  cmake --build --preset arm-cortex-m4f -j "$jobs"
  ctest --preset arm-cortex-m4f
  say_skips build/arm-cortex-m4f
  tools/arm/compare_host_target.sh
else
  echo "test.sh: Cortex-M4 build and QEMU tests not run (a ctest label subset was given)"
fi
