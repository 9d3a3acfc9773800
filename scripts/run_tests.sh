#!/usr/bin/env bash
# Installs what is missing, builds, and runs the whole test suite.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
"$root/scripts/build.sh" -DDLOPLAN_WERROR=ON "$@"
ctest --test-dir "$root/build" --output-on-failure --no-tests=error -j "$(nproc)"
