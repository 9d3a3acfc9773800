#!/usr/bin/env bash
# The main job on the bundled example, from a fresh clone: installs what is missing, builds,
# plans the S task end to end (MPPI over all 64 grasp sequences, Gauss–Newton on the best),
# then rolls the plan out and evaluates it on 32 new perturbed ropes (the share within 1 cm of
# the target) and over perturbation sizes 1e-4 ... 0.2 rad (a sweep, drawn). Writes out/.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
"$root/scripts/build.sh" --target dloplan_cli  # only what the job runs
mkdir -p "$root/out"
dloplan="$root/build/dloplan"
task="$root/examples/s_shape.json"
"$dloplan" plan "$task" -o "$root/out/s_shape_plan.json" "$@"
"$dloplan" simulate "$task" --plan "$root/out/s_shape_plan.json" -o "$root/out/s_shape_trajectory.json" --every 10
"$dloplan" evaluate "$task" --plan "$root/out/s_shape_plan.json" --systems 32 --sweep \
  --plot "$root/out/s_shape_sweep.png" -o "$root/out/s_shape_evaluation.json"
