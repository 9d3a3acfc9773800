#!/usr/bin/env bash
# Issue 16, bigger grasp spaces: the default exhaustive search (4 points × 3 steps, 64 sequences)
# against the beam search over 7 points × 4 steps (2401 sequences), whole plans (MPPI,
# screening, Gauss–Newton), each plan applied to 32 held-out ropes (`dloplan evaluate`: σ 0.2
# rad, material std 0.2, rigid fit; the same ropes for every plan of a task). Plan time is the
# wall clock and the CPU time (user + system) of `dloplan plan` in this run; on a shared machine
# the CPU time is the steadier measure of the work.
# Usage: bench/beam.sh [SEEDS] [TASKS] [WIDTH] [PREFIX_ITERATIONS] [MODES]
#   defaults: "1", "s_shape pretzel", 4, 10, "exhaustive beam"
#   MODES may also hold beam43: the beam search over the default 4 × 3 space (a control that
#   separates the larger space from the pruning).
# The numbers in docs/ were measured before MPPI's early iterations on fewer systems became the
# default: the tasks here set mppi.early_fraction to EARLY_FRACTION (default 0, every iteration
# on every system, as then; EARLY_FRACTION=0.9 runs today's default).
# KEEP=DIR keeps every task, plan and evaluation there (the exhaustive plans are written with
# --reproducible, so they can be compared byte for byte with another build's).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
if [[ -z "${DLOPLAN:-}" ]]; then "$root/scripts/build.sh" >/dev/null; fi
dloplan="${DLOPLAN:-$root/build/dloplan}"  # DLOPLAN=path runs another build
seeds="${1:-1}"
tasks="${2:-s_shape pretzel}"
width="${3:-4}"
prefix_iterations="${4:-10}"
modes="${5:-exhaustive beam}"
early="${EARLY_FRACTION:-0}"
work="${KEEP:-$(mktemp -d)}"
mkdir -p "$work"
[[ -n "${KEEP:-}" ]] || trap 'rm -rf "$work"' EXIT

echo "machine: $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //'), $(nproc) threads, load $(cut -d' ' -f1-3 /proc/loadavg)"
echo "dloplan: $dloplan ($("$dloplan" --version 2>/dev/null || echo unknown))"
echo "settings: task defaults otherwise (30 MPPI iterations, 5 screened candidates, at most 200 Gauss-Newton iterations)"
echo "  exhaustive: grasps.points [0, 6, 12, 18], sequence_length 3 (64 sequences)"
echo "  beam: grasps.points [0, 3, 6, 9, 12, 15, 18], sequence_length 4 (2401 sequences), beam_width $width, beam_iterations $prefix_iterations"
echo "  beam43: the beam search over the default 4 × 3 space, beam_width $width, beam_iterations $prefix_iterations"
echo "held-out: dloplan evaluate, 32 ropes, the task's robust settings, evaluation seed = the task's robust.seed"
printf '%-8s %4s %-10s %8s %-24s %8s %8s %9s %8s %9s %8s %8s\n' \
  task seed search searched sequence mppi refined held_out success median_cm wall_s cpu_s
for task in $tasks; do
  for seed in $seeds; do
    for mode in $modes; do
      name="$task.$seed.$mode"
      case "$mode" in
        exhaustive) jq '.' "$root/examples/$task.json" >"$work/$name.task.json" ;;
        beam) jq --argjson w "$width" --argjson i "$prefix_iterations" \
          '.grasps.points = [0, 3, 6, 9, 12, 15, 18] | .grasps.sequence_length = 4 |
           .grasps.search = "beam" | .grasps.beam_width = $w | .grasps.beam_iterations = $i' \
          "$root/examples/$task.json" >"$work/$name.task.json" ;;
        beam43) jq --argjson w "$width" --argjson i "$prefix_iterations" \
          '.grasps.search = "beam" | .grasps.beam_width = $w | .grasps.beam_iterations = $i' \
          "$root/examples/$task.json" >"$work/$name.task.json" ;;
        *) echo "unknown mode $mode" >&2; exit 2 ;;
      esac
      jq --argjson e "$early" '.mppi.early_fraction = $e' "$work/$name.task.json" >"$work/$name.tmp" &&
        mv "$work/$name.tmp" "$work/$name.task.json"
      /usr/bin/time -f "%e %U %S" -o "$work/$name.time" \
        "$dloplan" plan "$work/$name.task.json" --seed "$seed" --quiet --reproducible -o "$work/$name.plan.json"
      "$dloplan" evaluate "$work/$name.task.json" --plan "$work/$name.plan.json" --quiet -o "$work/$name.eval.json"
      jq -r --arg task "$task" --arg seed "$seed" --arg mode "$mode" --slurpfile e "$work/$name.eval.json" \
        --arg wall "$(cut -d' ' -f1 "$work/$name.time")" \
        --arg cpu "$(awk '{print $2 + $3}' "$work/$name.time")" \
        '[$task, $seed, $mode, ([.stats.sequences[] | select(.mppi != null)] | length), (.sequence | tostring),
          .stats.coarse_cost, .stats.cost, $e[0].mean_terminal_cost, $e[0].success_rate, 100 * $e[0].median_rms,
          $wall, $cpu] | @tsv' "$work/$name.plan.json" |
        awk -F'\t' '{printf "%-8s %4s %-10s %8d %-24s %8.3f %8.3f %9.3f %8.2f %9.2f %8.1f %8.1f\n", $1, $2, $3, $4, $5, $6, $7, $8, $9, $10, $11, $12}'
    done
  done
done
