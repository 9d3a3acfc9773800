#!/usr/bin/env bash
# Installs what is missing, builds, and runs the whole test suite. Reuses the build of
# scripts/run_example.sh (the same flags); extra arguments go to cmake's configure step (CI
# adds -DDLOPLAN_WERROR=ON).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
"$root/scripts/build.sh" "$@"
ctest --test-dir "$root/build" --output-on-failure --no-tests=error -j "$(nproc)"
