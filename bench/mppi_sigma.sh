#!/usr/bin/env bash
# MPPI's σ in our units (docs/mppi.md): MPPI alone (no refinement) on one sequence of a task at
# the paper's other settings, for several σ; prints the best cost after the iterations and the
# effective samples of the first and last iteration, from the plan's stats.
# Usage: bench/mppi_sigma.sh [TASK.json] [SEQUENCE] [SIGMAS]
#   (defaults: the S task, [[18], [6], [0]], "1e-3 3e-3 1e-2 3e-2 1e-1"; about 3 s per σ)
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
"$root/scripts/build.sh" >/dev/null
task="${1:-$root/examples/s_shape.json}"
sequence="${2:-[[18], [6], [0]]}"
sigmas="${3:-1e-3 3e-3 1e-2 3e-2 1e-1}"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT

echo "machine: $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //'), $(nproc) threads"
echo "task: $task, sequence $sequence, MPPI only (refine.max_iterations 0), other settings the task's"
echo "| σ | best cost after the iterations | effective samples, first / last iteration | cost of the zero control |"
echo "|---|---|---|---|"
for sigma in $sigmas; do
  python3 - "$task" "$work/task.json" "$sequence" "$sigma" <<'PY'
import json, sys
task = json.load(open(sys.argv[1]))
task["grasps"] = dict(task.get("grasps", {}), sequences=[json.loads(sys.argv[3])])
task["mppi"] = dict(task.get("mppi", {}), sigma=float(sys.argv[4]))
task["refine"] = dict(task.get("refine", {}), max_iterations=0)
json.dump(task, open(sys.argv[2], "w"))
PY
  "$root/build/dloplan" plan "$work/task.json" -o "$work/plan.json" --quiet
  python3 - "$work/plan.json" "$sigma" <<'PY'
import json, sys
mppi = json.load(open(sys.argv[1]))["stats"]["sequences"][0]["mppi"]
ess = mppi["effective_samples"]
print(f"| {sys.argv[2]} | {mppi['final_cost']:.3g} | {ess[0]:.2g} / {ess[-1]:.2g} | {mppi['initial_cost']:.3g} |")
PY
done
