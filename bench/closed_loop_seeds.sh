#!/usr/bin/env bash
# The closed loop's evidence over tasks and seeds (docs/closed_loop.md, "Over tasks and seeds"):
# for each of the S, U and C tasks and each seed, a plan of its own (robust.seed = the seed) run
# open loop and with the loop a robot runs ("first": a look before the first step, then a
# replan after every step) on 16 fine "real" ropes of that seed, observed with 1 mm of noise.
# Every share is printed with its count and 95 % Wilson interval. About 40 minutes on two cores.
# Usage: bench/closed_loop_seeds.sh [--seeds 1,2,3] [--tasks s_shape,u_shape,c_shape] [other options of
# dloplan_bench_closed_loop, e.g. --ropes 8 --modes open,replan,first]
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
seeds=1,2,3
tasks=s_shape,u_shape,c_shape
rest=()
while [ $# -gt 0 ]; do
  case "$1" in
    --seeds) seeds="$2"; shift 2 ;;
    --tasks) tasks="$2"; shift 2 ;;
    *) rest+=("$1"); shift ;;
  esac
done
"$root/scripts/build.sh" --target dloplan_bench_closed_loop >/dev/null
echo "commit $(git -C "$root" rev-parse --short HEAD)$(git -C "$root" diff --quiet || echo ' (with uncommitted changes)')"
for seed in ${seeds//,/ }; do
  "$root/build/bench/dloplan_bench_closed_loop" --tasks "$tasks" --modes open,first --ropes 16 \
    --seed "$seed" --plan-seed "$seed" "${rest[@]}"
done
