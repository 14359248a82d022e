#!/usr/bin/env bash
# The whole test suite, as CI runs it. On a fresh Debian 12 machine it installs what
# it needs first.
#   tools/test.sh            # everything
#   tools/test.sh -L unit    # extra arguments go to ctest (e.g. a label subset)
set -euo pipefail
cd "$(dirname "$0")/.."
tools/deps.sh build test sim

jobs=$(nproc 2>/dev/null || echo 2)
# 1. Every test under AddressSanitizer + UndefinedBehaviorSanitizer.
cmake --preset host-debug >/dev/null
cmake --build --preset host-debug -j "$jobs"
ctest --preset host-debug "$@"
# 2. The optimised build: the same unit tests again (vectorised paths) and the
#    benchmark smoke run.
cmake --preset host-release >/dev/null
cmake --build --preset host-release -j "$jobs"
ctest --preset host-release "$@"
