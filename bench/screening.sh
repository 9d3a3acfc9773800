#!/usr/bin/env bash
# Evidence for the candidate screening (refine.candidates, refine.screen_iterations): for each
# task and seed, the whole plan with the paper's hand-off (refine.candidates 1: Gauss–Newton
# on the lowest MPPI cost) and with the default screening, and each plan applied to 32 new
# perturbed systems. The coarse search is the same in both; only the choice differs.
# Usage: bench/screening.sh [SEEDS] [TASKS]   (defaults: "1 2 3", "s_shape pretzel")
# The numbers in docs/ were measured before MPPI's early iterations on fewer systems became the
# default: the tasks here set mppi.early_fraction to EARLY_FRACTION (default 0, every iteration
# on every system, as then; EARLY_FRACTION=0.9 runs today's default).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
if [[ -z "${DLOPLAN:-}" ]]; then "$root/scripts/build.sh" >/dev/null; fi
dloplan="${DLOPLAN:-$root/build/dloplan}"  # DLOPLAN=path runs another build
seeds="${1:-1 2 3}"
tasks="${2:-s_shape pretzel}"
early="${EARLY_FRACTION:-0}"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT

echo "machine: $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //'), $(nproc) threads"
echo "settings: task defaults (64 sequences, 30 MPPI iterations, Gauss-Newton's default stop); screening: the task defaults' refine.candidates and screen_iterations"
printf '%-8s %4s %-10s %-18s %8s %8s %9s %8s %8s\n' task seed choice sequence mppi refined new_32 refine_s total_s
for task in $tasks; do
  for seed in $seeds; do
    for mode in lowest_mppi screened; do
      if [[ $mode == lowest_mppi ]]; then
        jq --argjson e "$early" '.refine.candidates = 1 | .mppi.early_fraction = $e' \
          "$root/examples/$task.json" >"$work/task.json"
      else
        jq --argjson e "$early" '.mppi.early_fraction = $e' "$root/examples/$task.json" >"$work/task.json"
      fi
      "$dloplan" plan "$work/task.json" --seed "$seed" --quiet -o "$work/plan.json"
      "$dloplan" evaluate "$work/task.json" --plan "$work/plan.json" --quiet -o "$work/eval.json"
      jq -r --arg task "$task" --arg seed "$seed" --arg mode "$mode" --slurpfile e "$work/eval.json" \
        '[$task, $seed, $mode, (.sequence | tostring), .stats.coarse_cost, .stats.cost, $e[0].mean_terminal_cost,
          .stats.refine_seconds, .stats.total_seconds] | @tsv' "$work/plan.json" |
        awk -F'\t' '{printf "%-8s %4s %-10s %-18s %8.3f %8.3f %9.3f %8.1f %8.1f\n", $1, $2, $3, $4, $5, $6, $7, $8, $9}'
    done
  done
done
