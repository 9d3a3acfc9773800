#!/usr/bin/env bash
# Evidence for or against successive halving as the default of the coarse search: for each task
# and seed, the whole plan (MPPI over every sequence, then Gauss–Newton on the best) with the
# exhaustive search (mppi.prune_keep 1) and with halving (prune_keep KEEP, 3 rounds), and each
# plan applied to 32 new perturbed systems. What matters is the refined plan, not MPPI's cost.
# Usage: bench/halving.sh [KEEP] [SEEDS] [TASKS]   (defaults: 0.25, "1 2", "line curve s_shape pretzel")
# The numbers in docs/ were measured before MPPI's early iterations on fewer systems became the
# default: the tasks here set mppi.early_fraction to EARLY_FRACTION (default 0, every iteration
# on every system, as then; EARLY_FRACTION=0.9 runs today's default).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
if [[ -z "${DLOPLAN:-}" ]]; then "$root/scripts/build.sh" >/dev/null; fi
dloplan="${DLOPLAN:-$root/build/dloplan}"  # DLOPLAN=path runs another build
keep="${1:-0.25}"
seeds="${2:-1 2}"
tasks="${3:-line curve s_shape pretzel}"
early="${EARLY_FRACTION:-0}"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT

echo "machine: $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //'), $(nproc) threads"
echo "settings: task defaults (64 sequences, 30 MPPI iterations, at most 200 Gauss-Newton iterations); halving keeps $keep per round"
printf '%-8s %4s %-10s %-18s %8s %8s %9s %8s %8s %8s\n' task seed search sequence mppi refined new_32 coarse_s refine_s total_s
for task in $tasks; do
  for seed in $seeds; do
    for mode in exhaustive halving; do
      prune=1
      [[ $mode == halving ]] && prune="$keep"
      jq --argjson k "$prune" --argjson e "$early" '.mppi.prune_keep = $k | .mppi.early_fraction = $e' \
        "$root/examples/$task.json" >"$work/task.json"
      "$dloplan" plan "$work/task.json" --seed "$seed" --quiet -o "$work/plan.json"
      "$dloplan" evaluate "$work/task.json" --plan "$work/plan.json" --quiet -o "$work/eval.json"
      jq -r --arg task "$task" --arg seed "$seed" --arg mode "$mode" --slurpfile e "$work/eval.json" \
        '[$task, $seed, $mode, (.sequence | tostring), .stats.coarse_cost, .stats.cost, $e[0].mean_terminal_cost,
          .stats.coarse_seconds, .stats.refine_seconds, .stats.total_seconds] | @tsv' "$work/plan.json" |
        awk -F'\t' '{printf "%-8s %4s %-10s %-18s %8.3f %8.3f %9.3f %8.1f %8.1f %8.1f\n", $1, $2, $3, $4, $5, $6, $7, $8, $9, $10}'
    done
  done
done
