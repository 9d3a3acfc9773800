#!/usr/bin/env bash
# The memory estimate of `dloplan plan` against the measured peak (docs/results.md, "Memory"), on
# four variants of the S task made here from examples/s_shape.json:
#   A  all 64 sequences, MPPI 2 iterations, Gauss–Newton 3 (θ of 72)
#   B  one bimanual sequence of 6 steps × 16 pieces, 8 systems, MPPI 2, Gauss–Newton 1 (θ of 2304)
#   C  8 grasp points over 4 steps = 4096 sequences, 1 piece, MPPI 1 iteration, Gauss–Newton 1 (θ of 48)
#   D  bimanual 4 steps × 16 pieces, 64 systems, from zero (no MPPI), Gauss–Newton 1 (θ of 1536)
#   E  7 grasp points over 4 steps = 2401 sequences, the beam search (width 4), MPPI 2, Gauss–Newton 1
# B and D run 0.1 s grasps, so that one Gauss–Newton iteration takes seconds: their peak is the
# per-system Hessians and per-thread buffers, which do not grow with the horizon.
# Prints the estimate (stats.memory.estimate_bytes), the peak the plan records (VmHWM) and
# /usr/bin/time's maximum resident size (which includes writing the plan file). Usage:
# bench/memory.sh [VARIANTS] (default "A B C D E"; about 8 minutes on two shared cores, 6 of them
# C's search over 4096 sequences)
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
"$root/scripts/build.sh" >/dev/null
variants="${1:-A B C D E}"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT

echo "machine: $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //'), $(nproc) threads"
echo "| variant | θ size | estimate | measured peak (VmHWM) | /usr/bin/time max RSS | plan time |"
echo "|---|---:|---:|---:|---:|---:|"
for v in $variants; do
  python3 - "$root/examples/s_shape.json" "$work/$v.json" "$v" <<'PY'
import json, sys
task = json.load(open(sys.argv[1]))
v = sys.argv[3]
bimanual = [[0, 18], [6, 12]]
if v == "A":
    task["mppi"] = {"iterations": 2}
    task["refine"] = {"max_iterations": 3}
elif v == "B":
    task["grasps"] = {"sequences": [[bimanual[k % 2] for k in range(6)]], "pieces": 16, "duration": 0.1}
    task["robust"] = {"systems": 8}
    task["mppi"] = {"iterations": 2}
    task["refine"] = {"max_iterations": 1}
elif v == "C":
    task["grasps"] = {"points": [0, 3, 6, 9, 12, 14, 16, 18], "sequence_length": 4, "pieces": 1}
    task["mppi"] = {"iterations": 1}
    task["refine"] = {"max_iterations": 1}
elif v == "D":
    task["grasps"] = {"sequences": [[bimanual[k % 2] for k in range(4)]], "pieces": 16, "duration": 0.1}
    task["robust"] = {"systems": 64}
    task["mppi"] = {"iterations": 0}
    task["refine"] = {"max_iterations": 1}
elif v == "E":
    task["grasps"] = {"points": [0, 3, 6, 9, 12, 15, 18], "sequence_length": 4, "search": "beam", "beam_width": 4}
    task["mppi"] = {"iterations": 2}
    task["refine"] = {"max_iterations": 1}
else:
    sys.exit(f"unknown variant {v}")
json.dump(task, open(sys.argv[2], "w"))
PY
  start=$SECONDS
  /usr/bin/time -f %M -o "$work/$v.rss" "$root/build/dloplan" plan "$work/$v.json" -o "$work/$v.plan.json" --quiet
  python3 - "$work/$v.plan.json" "$work/$v.rss" "$v" "$((SECONDS - start))" <<'PY'
import json, sys
plan = json.load(open(sys.argv[1]))
memory = plan["stats"]["memory"]
theta = sum(len(piece) for step in plan["controls"] for gripper in step for channel in gripper for piece in channel)
rss_kib = float(open(sys.argv[2]).read().split()[-1])
mib = lambda b: f"{b / 2**20:.1f} MiB"
print(f"| {sys.argv[3]} | {theta} | {mib(memory['estimate_bytes'])} | {mib(memory['peak_bytes'])} | {mib(rss_kib * 1024)} | {sys.argv[4]} s |")
PY
done
