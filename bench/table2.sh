#!/usr/bin/env bash
# The paper's robustness study (Sec. V-A, Table II): for the line and curve tasks, refine from a
# zero control (no MPPI) with N_xi = 8 perturbed systems ("ours") and with N_xi = 1 (the
# nominal rope only, "baseline"), then apply each plan to 32 new perturbed systems.
# Usage: bench/table2.sh [MAX_ITERATIONS]   (default 150; the paper's tolerance is |g| < 1e-4)
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
"$root/scripts/build.sh" >/dev/null
dloplan="$root/build/dloplan"
max_iterations="${1:-150}"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT

# The grasp sequence of each task. The paper does not give Fig. 3's; docs/results.md compares
# five for the line. Both end by dragging the rope from an end along the target.
declare -A sequence=([line]='[[[0], [18], [0]]]' [curve]='[[[18], [12], [6]]]')

echo "machine: $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //'), $(nproc) threads"
echo "settings: refine from zero, gradient tolerance 1e-4, at most $max_iterations iterations; 32 new systems, sigma 0.2"
for task in line curve; do
  for systems in 8 1; do
    python3 - "$root/examples/$task.json" "$work/${task}_$systems.json" "$systems" "${sequence[$task]}" "$max_iterations" <<'PY'
import json, sys
task = json.load(open(sys.argv[1]))
task["robust"] = {"systems": int(sys.argv[3]), "perturbation_std": 0.2, "seed": 1}
task["mppi"] = {"iterations": 0}
task["grasps"] = {"sequences": json.loads(sys.argv[4])}
task["refine"] = {"gradient_tolerance": 1e-4, "function_tolerance": 0, "max_iterations": int(sys.argv[5])}  # the paper's stop: |g| only
json.dump(task, open(sys.argv[2], "w"), indent=2)
PY
    "$dloplan" plan "$work/${task}_$systems.json" -o "$work/${task}_$systems.plan.json" --quiet
    "$dloplan" evaluate "$work/${task}_$systems.json" --plan "$work/${task}_$systems.plan.json" --systems 32 \
      -o "$work/${task}_$systems.eval.json" --quiet
  done
done

python3 - "$work" <<'PY'
import json, sys, os
work = sys.argv[1]
paper = {"line": {"baseline": (1.84, 0.0251), "ours": (0.0181, 0.00391)},
         "curve": {"baseline": (1.29, 0.0250), "ours": (0.0956, 0.00723)}}
print()
print(f"{'task':6} {'':9} {'baseline N=1':>26} {'ours N=8':>26}   refine (N=1 | N=8)")
print(f"{'':6} {'':9} {'mean j_f':>12} {'avg sigma':>13} {'mean j_f':>12} {'avg sigma':>13}")
for task in ("line", "curve"):
    ev = {n: json.load(open(os.path.join(work, f"{task}_{n}.eval.json"))) for n in (1, 8)}
    pl = {n: json.load(open(os.path.join(work, f"{task}_{n}.plan.json"))) for n in (1, 8)}
    row = lambda e: f"{e['mean_terminal_cost']:12.4g} {e['mean_position_std']:13.5g}"
    print(f"{task:6} {'dloplan':9} {row(ev[1])} {row(ev[8])}   ", end="")
    for n in (1, 8):
        r = pl[n]["stats"]["sequences"][0]["refine"]
        print(f"{r['termination']} {len(r['iterations'])} it |g| {r['final_gradient_norm']:.2g} {r['seconds']:.1f} s", end=" | " if n == 1 else "\n")
    pb, po = paper[task]["baseline"], paper[task]["ours"]
    print(f"{'':6} {'paper':9} {pb[0]:12.4g} {pb[1]:13.4g} {po[0]:12.4g} {po[1]:13.4g}")
PY
