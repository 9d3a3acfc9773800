#!/usr/bin/env bash
# Which grasp sequence the line task of Table II uses matters more than the ensemble
# (docs/results.md, "Robustness study", item 1): five sequences of the line, each refined from a
# zero control with N_xi = 8 ("ours") and N_xi = 1 ("baseline"), tolerance |g| < 1e-4, then
# applied to 32 new perturbed ropes, as bench/table2.sh does for one sequence.
# Usage: bench/line_sequences.sh [MAX_ITERATIONS] [ENSEMBLE]
#   (default 80 and "paper": copies rebuilt from mass 0, one material; "ours": the task's
#   defaults, rigid fit with α and μ perturbed; about 2 minutes on two cores)
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
"$root/scripts/build.sh" >/dev/null
dloplan="$root/build/dloplan"
max_iterations="${1:-80}"
ensemble="${2:-paper}"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
sequences=('[[0], [18], [0]]' '[[18], [0], [18]]' '[[6], [12], [0]]' '[[12], [6], [18]]' '[[0], [18], [12]]')

echo "machine: $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //'), $(nproc) threads"
echo "line task, $ensemble ensemble, from zero, at most $max_iterations iterations, |g| < 1e-4; 32 new systems, sigma 0.2"
echo "| line sequence | baseline j̄_f / σ | ours j̄_f / σ | ours' training goal term |"
echo "|---|---|---|---|"
for sequence in "${sequences[@]}"; do
  for systems in 1 8; do
    base="$work/$systems"
    python3 "$root/bench/table2_task.py" "$root/examples/line.json" "$base.json" "$systems" "[$sequence]" \
      "$max_iterations" "$ensemble"
    "$dloplan" plan "$base.json" -o "$base.plan.json" --quiet
    "$dloplan" evaluate "$base.json" --plan "$base.plan.json" --systems 32 -o "$base.eval.json" --quiet
  done
  python3 - "$work" "$sequence" <<'PY'
import json, os, sys
work = sys.argv[1]
ev = {n: json.load(open(os.path.join(work, f"{n}.eval.json"))) for n in (1, 8)}
goal = json.load(open(os.path.join(work, "8.plan.json")))["stats"]["terms"]["goal"]
cell = lambda e: f"{e['mean_terminal_cost']:.3g} / {e['mean_position_std']:.2g}"
print(f"| {sys.argv[2]} | {cell(ev[1])} | {cell(ev[8])} | {goal:.3g} |")
PY
done
