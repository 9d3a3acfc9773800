#!/usr/bin/env bash
# The main job on the bundled example, from a fresh clone: installs what is missing, builds,
# and rolls out the bundled S-shape plan; writes out/s_shape_trajectory.json.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
"$root/scripts/build.sh"
mkdir -p "$root/out"
"$root/build/dloplan" simulate "$root/examples/s_shape.json" \
  --plan "$root/examples/plans/s_shape_hand.json" -o "$root/out/s_shape_trajectory.json" --every 10 "$@"
