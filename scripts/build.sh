#!/usr/bin/env bash
# Configures and builds dloplan into build/ (Release). Extra arguments go to cmake's configure
# step, e.g. scripts/build.sh -DDLOPLAN_WERROR=ON.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
"$root/scripts/setup.sh"
cmake -S "$root" -B "$root/build" -DCMAKE_BUILD_TYPE=Release "$@" >/dev/null
cmake --build "$root/build" -j "$(nproc)"
