#!/usr/bin/env bash
# The paper's comparisons with the prior work's abstracted model (ref. [16]; docs/abstracted.md,
# results in docs/results.md):
#   table2  Table II, third column: abstracted plans for the line and the curve (refined from zero,
#           N_xi = 8, |g| < 1e-4), applied to the same 32 new perturbed systems as bench/table2.sh,
#           both in the abstracted model and in the full model (the stand-in for the real rope).
#   fig6    Fig. 6: the bimanual stiff materials (rubber rope, steel wire), ours (MPPI + Gauss-Newton,
#           full model) against the abstracted model (refined from zero); both plans evaluated in
#           the full model; the gripper distance at its smallest shows the compression; pictures.
#   fig5    Fig. 5: cost per Gauss-Newton iteration, ours warm-started from MPPI against the prior
#           formulation (abstracted model from zero), S and pretzel; CSVs and final costs.
# Usage: bench/abstracted.sh [table2|fig6|fig5|all] [OUT_DIR]   (default all, a temporary folder)
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
"$root/scripts/build.sh" >/dev/null
dloplan="$root/build/dloplan"
what="${1:-all}"
out="${2:-$(mktemp -d)}"
mkdir -p "$out"
echo "machine: $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //'), $(nproc) threads; output in $out"

# variant SRC DST MODEL [key=json ...]: a copy of a task with "model" set (dt and mppi back to
# their defaults for that model) and the given top-level keys replaced.
variant() {
  python3 - "$@" <<'PY'
import json, sys
src, dst, model, *sets = sys.argv[1:]
task = json.load(open(src))
task["model"] = model
for key in ("dt", "abstracted"):
    task.pop(key, None)
if model == "abstracted":
    task.pop("mppi", None)
for kv in sets:
    key, value = kv.split("=", 1)
    task[key] = json.loads(value)
json.dump(task, open(dst, "w"), indent=1)
PY
}
seconds() { python3 -c "import json,sys; print(json.load(open(sys.argv[1]))['stats']['refine_seconds'])" "$1"; }

if [[ $what == table2 || $what == all ]]; then
  declare -A sequence=([line]='[[[0], [18], [0]]]' [curve]='[[[18], [12], [6]]]')
  for task in line curve; do
    common=("robust={\"systems\": 8, \"perturbation_std\": 0.2, \"seed\": 1}" "grasps={\"sequences\": ${sequence[$task]}}"
      'refine={"gradient_tolerance": 1e-4, "function_tolerance": 0, "max_iterations": 150}')
    variant "$root/examples/$task.json" "$out/${task}_abstracted.json" abstracted "${common[@]}"
    variant "$root/examples/$task.json" "$out/${task}_full.json" full "${common[@]}" 'mppi={"iterations": 0}'
    "$dloplan" plan "$out/${task}_abstracted.json" -o "$out/${task}_abstracted.plan.json" --quiet
    for model in abstracted full; do
      "$dloplan" evaluate "$out/${task}_$model.json" --plan "$out/${task}_abstracted.plan.json" --systems 32 \
        -o "$out/${task}_abstracted_in_$model.eval.json" --quiet
    done
    "$dloplan" render "$out/${task}_full.json" --plan "$out/${task}_abstracted.plan.json" \
      -o "$out/${task}_abstracted_in_full.png" --quiet
  done
  python3 - "$out" <<'PY'
import json, sys, os
out = sys.argv[1]
paper = {"line": (0.0186, 0.00218), "curve": (0.713, 0.00184)}
print("\nTable II, abstracted model [16] (32 new systems, sigma 0.2)")
print(f"{'task':6} {'evaluated in':14} {'mean j_f':>10} {'avg sigma':>10} {'diverged':>8}   refinement")
for task in ("line", "curve"):
    r = json.load(open(os.path.join(out, f"{task}_abstracted.plan.json")))["stats"]["sequences"][0]["refine"]
    for model in ("abstracted", "full"):
        e = json.load(open(os.path.join(out, f"{task}_abstracted_in_{model}.eval.json")))
        note = f"{r['termination']} {len(r['iterations'])} it |g| {r['final_gradient_norm']:.2g} {r['seconds']:.1f} s" if model == "abstracted" else ""
        print(f"{task:6} {model:14} {e['mean_terminal_cost']:10.4g} {e['mean_position_std']:10.4g} {e['diverged']:8d}   {note}")
    print(f"{task:6} {'paper':14} {paper[task][0]:10.4g} {paper[task][1]:10.4g}")
PY
fi

if [[ $what == fig6 || $what == all ]]; then
  for task in rubber_rope steel_wire; do
    variant "$root/examples/$task.json" "$out/${task}_full.json" full
    # The prior work's plans on the paper's 8 systems: with the examples' 16 the abstracted steel
    # wire's refinement from zero stalls (12 of 28 trial steps diverge, |g| 220 after 10 iterations).
    variant "$root/examples/$task.json" "$out/${task}_abstracted.json" abstracted 'robust={"systems": 8}'
    "$dloplan" plan "$out/${task}_full.json" -o "$out/${task}_ours.plan.json" --quiet
    "$dloplan" plan "$out/${task}_abstracted.json" -o "$out/${task}_abstracted.plan.json" --quiet
    for plan in ours abstracted; do
      # The held-out ropes of bench/fig6_heldout.sh (evaluate --seed 7) at the task's σ 0.2 and at 0.07.
      "$dloplan" evaluate "$out/${task}_full.json" --plan "$out/${task}_$plan.plan.json" --systems 32 --seed 7 \
        -o "$out/${task}_${plan}_in_full.eval.json" --quiet
      "$dloplan" evaluate "$out/${task}_full.json" --plan "$out/${task}_$plan.plan.json" --systems 32 --seed 7 \
        --perturbation-std 0.07 -o "$out/${task}_${plan}_in_full_s0.07.eval.json" --quiet
      "$dloplan" simulate "$out/${task}_full.json" --plan "$out/${task}_$plan.plan.json" --every 50 \
        -o "$out/${task}_${plan}_in_full.traj.json" --quiet
      "$dloplan" render "$out/${task}_full.json" --plan "$out/${task}_$plan.plan.json" \
        -o "$out/${task}_${plan}_in_full.png" --quiet
    done
    "$dloplan" simulate "$out/${task}_abstracted.json" --plan "$out/${task}_abstracted.plan.json" \
      -o "$out/${task}_abstracted_in_abstracted.traj.json" --quiet
    "$dloplan" render "$out/${task}_abstracted.json" --plan "$out/${task}_abstracted.plan.json" \
      -o "$out/${task}_abstracted_in_abstracted.png" --quiet
  done
  python3 - "$out" <<'PY'
import json, sys, os
import math
out = sys.argv[1]
print("\nFig. 6, bimanual stiff materials: plans evaluated in the full model (32 new systems)")
print(f"{'task':12} {'plan':11} {'mean j_f':>10} {'avg sigma':>10} {'min grip dist/L':>15} {'max |e|/l-1 <0':>15}   plan cost")
for task in ("rubber_rope", "steel_wire"):
    for plan in ("ours", "abstracted"):
        e = json.load(open(os.path.join(out, f"{task}_{plan}_in_full.eval.json")))
        p = json.load(open(os.path.join(out, f"{task}_{plan}.plan.json")))
        runs = [("full", f"{task}_{plan}_in_full.traj.json")]
        if plan == "abstracted":
            runs.append(("abstracted", f"{task}_abstracted_in_abstracted.traj.json"))
        for model, name in runs:
            t = json.load(open(os.path.join(out, name)))
            first = t["positions"][0]
            length = sum(math.dist(first[i], first[i + 1]) for i in range(len(first) - 1))
            # Distance between the two grasp midpoints, and the most compressed edge.
            dists, squeeze = [], 0.0
            for frame in t["positions"]:
                a = [(frame[0][k] + frame[1][k]) / 2 for k in (0, 1)]
                b = [(frame[-2][k] + frame[-1][k]) / 2 for k in (0, 1)]
                dists.append(math.dist(a, b))
                edges = [math.dist(frame[i], frame[i + 1]) / math.dist(first[i], first[i + 1]) - 1 for i in range(len(frame) - 1)]
                squeeze = min(squeeze, min(edges))
            label = plan if model == "full" else "  (own model)"
            cols = f"{e['mean_terminal_cost']:10.4g} {e['mean_position_std']:10.4g}" if model == "full" else f"{'':10} {'':10}"
            print(f"{task:12} {label:11} {cols} {min(dists) / dists[0]:15.3f} {squeeze:15.4f}   {p['stats']['sequences'][0]['cost']:.4g}")
        for suffix, sigma in (("", 0.2), ("_s0.07", 0.07)):
            h = json.load(open(os.path.join(out, f"{task}_{plan}_in_full{suffix}.eval.json")))
            within = sum(1 for r in h["rms"] if r <= h["tolerance"])
            print(f"{'':12}   σ {sigma}: {within} of 32 within 1 cm, RMS median {1000 * h['median_rms']:.1f} mm, "
                  f"p90 {1000 * h['p90_rms']:.1f} mm, max {1000 * h['max_rms']:.1f} mm")
PY
fi

if [[ $what == fig5 || $what == all ]]; then
  declare -A seq5=([s_shape]='[[6], [0], [18]]' [pretzel]='[[6], [12], [6]]')
  for task in s_shape pretzel; do
    variant "$root/examples/$task.json" "$out/${task}_full.json" full "grasps={\"sequences\": [${seq5[$task]}]}" \
      'refine={"function_tolerance": 0, "max_iterations": 100}'
    variant "$root/examples/$task.json" "$out/${task}_abstracted.json" abstracted \
      "grasps={\"sequences\": [${seq5[$task]}]}" 'refine={"function_tolerance": 0, "max_iterations": 100}'
    "$dloplan" plan "$out/${task}_full.json" -o "$out/${task}_ours.plan.json" --quiet
    "$dloplan" plan "$out/${task}_abstracted.json" -o "$out/${task}_prior.plan.json" --quiet
    for plan in ours prior; do
      "$dloplan" evaluate "$out/${task}_full.json" --plan "$out/${task}_$plan.plan.json" --systems 32 \
        -o "$out/${task}_${plan}_in_full.eval.json" --quiet
      "$dloplan" render "$out/${task}_full.json" --plan "$out/${task}_$plan.plan.json" \
        -o "$out/${task}_${plan}_in_full.png" --quiet
    done
  done
  python3 - "$out" <<'PY'
import json, sys, os
out = sys.argv[1]
print("\nFig. 5: ours (full model, MPPI warm start) vs the prior formulation (abstracted, from zero)")
for task in ("s_shape", "pretzel"):
    runs = {}
    for plan in ("ours", "prior"):
        s = json.load(open(os.path.join(out, f"{task}_{plan}.plan.json")))["stats"]["sequences"][0]
        r = s["refine"]
        runs[plan] = [r["initial_cost"]] + [it["cost"] for it in r["iterations"]]
        e = json.load(open(os.path.join(out, f"{task}_{plan}_in_full.eval.json")))
        print(f"{task:8} {plan:6} refine {r['termination']} {len(r['iterations'])} it {r['seconds']:.1f} s, cost "
              f"{runs[plan][0]:.4g} -> {runs[plan][-1]:.4g} (own model); in the full model on 32 new systems: "
              f"j_f {e['mean_terminal_cost']:.4g}, avg sigma {e['mean_position_std']:.4g}")
    with open(os.path.join(out, f"fig5_{task}_prior.csv"), "w") as f:
        f.write("iteration,cost_ours_warm_from_mppi,cost_prior_abstracted_from_zero\n")
        for i in range(max(len(v) for v in runs.values())):
            cells = [f"{runs[k][i]:.8g}" if i < len(runs[k]) else "" for k in ("ours", "prior")]
            f.write(f"{i},{cells[0]},{cells[1]}\n")
PY
fi
