#!/usr/bin/env bash
# The paper's Fig. 5 as numbers: cost per Gauss–Newton iteration on one sequence of a task,
# warm-started from MPPI against started from a zero control. Writes a CSV
# (iteration, cost_warm, cost_zero) to stdout or to the file given.
# Usage: bench/fig5.sh [TASK.json] [SEQUENCE] [MAX_ITERATIONS] [OUT.csv]
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
"$root/scripts/build.sh" >/dev/null
task="${1:-$root/examples/s_shape.json}"
sequence="${2:-[[6], [0], [18]]}"
max_iterations="${3:-100}"
out="${4:-/dev/stdout}"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
for start in warm zero; do
  python3 - "$task" "$work/$start.json" "$sequence" "$max_iterations" "$start" <<'PY'
import json, sys
task = json.load(open(sys.argv[1]))
task["grasps"] = dict(task.get("grasps", {}), sequences=[json.loads(sys.argv[3])])
task["refine"] = {"function_tolerance": 0, "max_iterations": int(sys.argv[4])}  # every iteration, for the curve
if sys.argv[5] == "zero":
    task["mppi"] = {"iterations": 0}
json.dump(task, open(sys.argv[2], "w"))
PY
  "$root/build/dloplan" plan "$work/$start.json" -o "$work/$start.plan.json" --quiet
done
python3 - "$work" "$out" <<'PY'
import json, sys, os
work, out = sys.argv[1], sys.argv[2]
runs = {}
for start in ("warm", "zero"):
    s = json.load(open(os.path.join(work, f"{start}.plan.json")))["stats"]["sequences"][0]
    r = s["refine"]
    runs[start] = [r["initial_cost"]] + [it["cost"] for it in r["iterations"]]
n = max(len(v) for v in runs.values())
with open(out, "w") as f:
    f.write("iteration,cost_warm_from_mppi,cost_from_zero\n")
    for i in range(n):
        cells = [f"{runs[k][i]:.8g}" if i < len(runs[k]) else "" for k in ("warm", "zero")]
        f.write(f"{i},{cells[0]},{cells[1]}\n")
PY
