#!/usr/bin/env bash
# Issue 16, less search where the plans stay as good: MPPI's early iterations on fewer systems
# (mppi.early_fraction, mppi.early_systems; docs/mppi.md) against every iteration on the whole
# ensemble. Per task and seed, two whole plans (MPPI over every sequence, screening,
# Gauss–Newton) that differ only in those two fields, each applied to the same 32 held-out ropes
# (`dloplan evaluate --systems 32 --seed 7`: σ 0.2 rad, material std 0.2, rigid fit; draws that
# neither the optimization nor the screening's validation systems use). Plan time is the wall
# clock and the CPU time (user + system) of `dloplan plan`; on a shared machine the CPU time is
# the steadier measure of the work.
# Usage: bench/early_systems.sh [SEEDS] [TASKS] [FRACTION] [SYSTEMS]
#   defaults: "1 2 3", "s_shape pretzel curve line", and the defaults' fraction and systems
# KEEP=DIR keeps every task, plan and evaluation there.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
if [[ -z "${DLOPLAN:-}" ]]; then "$root/scripts/build.sh" >/dev/null; fi
dloplan="${DLOPLAN:-$root/build/dloplan}"  # DLOPLAN=path runs another build
seeds="${1:-1 2 3}"
tasks="${2:-s_shape pretzel curve line}"
fraction="${3:-}"
systems="${4:-}"
work="${KEEP:-$(mktemp -d)}"
mkdir -p "$work"
[[ -n "${KEEP:-}" ]] || trap 'rm -rf "$work"' EXIT

echo "machine: $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //'), $(nproc) threads, load $(cut -d' ' -f1-3 /proc/loadavg)"
echo "dloplan: $dloplan ($("$dloplan" --version 2>/dev/null || echo unknown))"
echo "settings: each task's own otherwise (the bundled ones: 64 sequences, 30 MPPI iterations, 8 systems, 5 screened candidates);"
echo "  all: mppi.early_fraction 0; early: mppi.early_fraction ${fraction:-default}, mppi.early_systems ${systems:-default}"
echo "held-out: dloplan evaluate --systems 32 --seed 7"
printf '%-8s %4s %-6s %-20s %8s %8s %9s %8s %9s %8s %8s %8s\n' \
  task seed mppi sequence mppi_cost refined held_out success median_cm coarse_s wall_s cpu_s
for task in $tasks; do
  for seed in $seeds; do
    for mode in all early; do
      name="$task.$seed.$mode"
      if [[ $mode == all ]]; then
        jq '.mppi.early_fraction = 0' "$root/examples/$task.json" >"$work/$name.task.json"
      else
        jq --arg f "$fraction" --arg n "$systems" \
          'if $f != "" then .mppi.early_fraction = ($f | tonumber) else . end |
           if $n != "" then .mppi.early_systems = ($n | tonumber) else . end' \
          "$root/examples/$task.json" >"$work/$name.task.json"
      fi
      /usr/bin/time -f "%e %U %S" -o "$work/$name.time" \
        "$dloplan" plan "$work/$name.task.json" --seed "$seed" --quiet -o "$work/$name.plan.json"
      "$dloplan" evaluate "$work/$name.task.json" --plan "$work/$name.plan.json" --systems 32 --seed 7 \
        --quiet -o "$work/$name.eval.json"
      jq -r --arg task "$task" --arg seed "$seed" --arg mode "$mode" --slurpfile e "$work/$name.eval.json" \
        --arg wall "$(cut -d' ' -f1 "$work/$name.time")" \
        --arg cpu "$(awk '{print $2 + $3}' "$work/$name.time")" \
        '[$task, $seed, $mode, (.sequence | tostring | gsub(" "; "")), .stats.coarse_cost, .stats.cost,
          $e[0].mean_terminal_cost, $e[0].success_rate, 100 * $e[0].median_rms, .stats.coarse_seconds,
          $wall, $cpu] | @tsv' "$work/$name.plan.json" |
        awk -F'\t' '{printf "%-8s %4s %-6s %-20s %8.3f %8.3f %9.4f %8.2f %9.2f %8.1f %8.1f %8.1f\n", $1, $2, $3, $4, $5, $6, $7, $8, $9, $10, $11, $12}'
    done
  done
done
