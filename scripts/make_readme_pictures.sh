#!/usr/bin/env bash
# Remakes the README's picture: plans the S example (scripts/run_example.sh) and renders the
# plan into docs/images/s_shape_plan.png.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
"$root/scripts/run_example.sh" --quiet
"$root/build/dloplan" render "$root/examples/s_shape.json" --plan "$root/out/s_shape_plan.json" \
  -o "$root/docs/images/s_shape_plan.png" --width 1200 --height 800
