#!/usr/bin/env bash
# The replan's pace (docs/closed_loop.md, "The replan's pace"): on the S, U and C tasks, the loop a
# robot runs ("first": a look before the first step, then a replan after every step; "replan":
# after every step only) with a replan's budget and, on the same plan, real ropes and camera
# noise, with the task's budget ("_thorough", `replan --thorough`), which is the baseline. Prints
# the machine, each mode's success shares and mean cost on 16 fine "real" ropes, and the time of
# each replan before the first step and after a step (median, mean, max). About 15 minutes on
# two cores; times mean something only on a machine doing nothing else.
# Usage: bench/replan_pace.sh [options of dloplan_bench_closed_loop, e.g. --ropes 8 --seed 2 --plan-seed 2]
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
"$root/scripts/build.sh" --target dloplan_bench_closed_loop >/dev/null
echo "commit $(git -C "$root" rev-parse --short HEAD)$(git -C "$root" diff --quiet || echo ' (with uncommitted changes)')"
"$root/build/bench/dloplan_bench_closed_loop" --tasks s_shape,u_shape,c_shape \
  --modes open,replan,first,replan_thorough,first_thorough --ropes 16 "$@"
