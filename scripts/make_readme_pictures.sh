#!/usr/bin/env bash
# Remakes the README's pictures: plans the S example (scripts/run_example.sh), renders the plan
# into docs/images/s_shape_plan.png, draws its sweep over σ into docs/images/s_shape_sweep.png,
# animates it into out/s_shape_plan.html and takes that page in headless Chromium at mid time
# into docs/images/s_shape_animation.png (tests/browser/).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
"$root/scripts/run_example.sh" --quiet
"$root/build/dloplan" render "$root/examples/s_shape.json" --plan "$root/out/s_shape_plan.json" \
  -o "$root/docs/images/s_shape_plan.png" --width 1200 --height 800
"$root/build/dloplan" render "$root/examples/s_shape.json" --plan "$root/out/s_shape_plan.json" \
  -o "$root/out/s_shape_plan.html"
# The sweep of the plan over σ beside that of commit f9909ed's plan (docs/robustness.md).
"$root/build/dloplan" evaluate "$root/examples/s_shape.json" --plan "$root/out/s_shape_plan.json" --systems 32 \
  --sweep --plot "$root/docs/images/s_shape_sweep.png" --compare "$root/docs/s_shape_sweep_f9909ed.json" \
  -o "$root/out/s_shape_evaluation.json" --quiet
"$root/tests/browser/install.sh"
node "$root/tests/browser/screenshot.mjs" "$root/out/s_shape_plan.html" \
  "$root/docs/images/s_shape_animation.png" --time 1.5 --width 1200 --height 760
