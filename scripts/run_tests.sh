#!/usr/bin/env bash
# Installs what is missing, builds, and runs the whole test suite. Reuses the build of
# scripts/run_example.sh (the same flags); extra arguments go to cmake's configure step (CI
# adds -DDLOPLAN_WERROR=ON).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
# The GoogleTest suite as 16 processes and its own sources at -O0 (tests/CMakeLists.txt): 55 s
# instead of 115 s on 2 cores, and a shorter build. -DDLOPLAN_TEST_SHARDS=0 gives one ctest test
# per GoogleTest test (ctest -R NAME).
"$root/scripts/build.sh" -DDLOPLAN_TEST_SHARDS=16 -DDLOPLAN_TESTS_UNOPTIMIZED=ON "$@"
ctest --test-dir "$root/build" --output-on-failure --no-tests=error -j "$(nproc)"
