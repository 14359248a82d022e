#!/usr/bin/env bash
# The whole test suite, as CI runs it. On a fresh Debian 12 machine it installs what
# it needs first.
#   tools/test.sh            # everything
#   tools/test.sh -L unit    # extra arguments go to ctest (e.g. a label subset)
set -euo pipefail
cd "$(dirname "$0")/.."
tools/deps.sh build test sim can gpio kernel

jobs=$(nproc 2>/dev/null || echo 2)
# Tests labelled known_gap assert an acceptance bar the project does not meet yet; they
# are listed here, not run (run them with: ctest --preset host-release -L known_gap).
echo "test.sh: not run (label known_gap, see docs/REPRODUCTION.md): paper_scenarios_ib (I-b accuracy bar), paper_scenarios_ii_bar (Experiment II partition within 8,000 / 2,000 steps on every seed), gpio_uml.spi_adc_exact_codes (every SPI code exact through the polled ADC model in user-mode Linux, docs/UML_KERNEL.md)"
exclude=(-LE known_gap)
# 1. Every test under AddressSanitizer + UndefinedBehaviorSanitizer.
cmake --preset host-debug >/dev/null
cmake --build --preset host-debug -j "$jobs"
ctest --preset host-debug "${exclude[@]}" "$@"
# 2. The optimised build: the same unit tests again (vectorised paths) and the
#    benchmark smoke run.
cmake --preset host-release >/dev/null
cmake --build --preset host-release -j "$jobs"
#    The GPIO tests (label gpio) boot a user-mode Linux kernel with the gpio-sim driver,
#    built from Debian's kernel sources once per machine and config, then cached
#    (tools/uml/build-kernel.sh; a few minutes on 2 cores). With a label subset the
#    test gpio_uml_kernel builds it when one of the gpio tests needs it.
if [[ $# -eq 0 ]]; then
  kernel_start=$(date +%s)
  # (77: it cannot be built here and says why; the gpio tests then skip, except in CI)
  kernel_rc=0
  tools/uml/build-kernel.sh >/dev/null || kernel_rc=$?
  [[ $kernel_rc -eq 0 || $kernel_rc -eq 77 ]] || exit "$kernel_rc"
  [[ $kernel_rc -eq 0 ]] && echo "test.sh: GPIO test kernel ready in $(( $(date +%s) - kernel_start ))s"
fi
ctest --preset host-release "${exclude[@]}" "$@"
# 3. Cortex-M4: both boards build, the QEMU image tests (label target) pass, and the
#    image's schema equals the host build's bit for bit on recorded streams. Skipped
#    only when a label subset was asked for (the arguments are ctest's).
if [[ $# -eq 0 ]]; then
  tools/deps.sh arm
  cmake --preset arm-cortex-m4f >/dev/null
  cmake --build --preset arm-cortex-m4f -j "$jobs"
  ctest --preset arm-cortex-m4f
  tools/arm/compare_host_target.sh
else
  echo "test.sh: Cortex-M4 build and QEMU tests not run (a ctest label subset was given)"
fi
