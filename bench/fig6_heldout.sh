#!/usr/bin/env bash
# The paper's Fig. 6 stiff ropes (examples/rubber_rope.json, examples/steel_wire.json; both ends
# grasped, compressed into an arch) on held-out ropes (issue on Fig. 6, docs/results.md): our plan
# made with N_xi optimized systems and planner seeds 1..3, each evaluated on the same 32 new ropes
# (evaluate --seed 7, material std 0.2) at shape std 0.2 (the task's), 0.07 (one camera frame's
# edge-angle noise: 1 mm on 2 cm edges, sqrt(2)/20; the uncertainty model of a stiff rope,
# docs/robustness.md "Shape and rest shape") and 0.05; success = RMS within 1 cm. The examples
# plan on 16 systems; N_xi overrides it.
# Prints one line per plan and writes a CSV. FIG6_ROBUST='{"growth_rounds": 0}' merges more
# fields into each task's "robust" (0 rounds: without ensemble growth, docs/robustness.md).
# Usage: bench/fig6_heldout.sh [OUT_DIR] [SYSTEMS...]   (default a temporary folder; 8 16 32)
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
"$root/scripts/build.sh" >/dev/null
dloplan="$root/build/dloplan"
out="${1:-$(mktemp -d)}"
shift || true
systems=("$@")
[ ${#systems[@]} -gt 0 ] || systems=(8 16 32)
mkdir -p "$out"
echo "machine: $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //'), $(nproc) threads;" \
  "commit $(git -C "$root" rev-parse --short HEAD); robust overrides ${FIG6_ROBUST:-none}; output in $out"
csv="$out/fig6_heldout.csv"
echo "task,systems,seed,plan_seconds,plan_cost,growth_rounds_kept,sigma,success,within_1cm,median_mm,p90_mm,max_mm" >"$csv"
for task in rubber_rope steel_wire; do
  for n in "${systems[@]}"; do
    for seed in 1 2 3; do
      name="$out/${task}_n${n}_s${seed}"
      python3 - "$root/examples/$task.json" "$name.json" "$n" "$seed" "${FIG6_ROBUST:-{\}}" <<'PY'
import json, sys
src, dst, n, seed, extra = sys.argv[1:]
task = json.load(open(src))
task.setdefault("robust", {}).update({"systems": int(n), "seed": int(seed)})
task["robust"].update(json.loads(extra))
json.dump(task, open(dst, "w"), indent=1)
PY
      start=$(date +%s.%N)
      "$dloplan" plan "$name.json" -o "$name.plan.json" --quiet
      seconds=$(python3 -c "print(f'{$(date +%s.%N) - $start:.1f}')")
      for sigma in 0.2 0.07 0.05; do
        "$dloplan" evaluate "$root/examples/$task.json" --plan "$name.plan.json" --systems 32 --seed 7 \
          --perturbation-std "$sigma" -o "$name.s$sigma.eval.json" --quiet
      done
      python3 - "$name" "$task" "$n" "$seed" "$seconds" "$csv" <<'PY'
import json, sys
name, task, n, seed, seconds, csv = sys.argv[1:]
stats = json.load(open(name + ".plan.json"))["stats"]
cost = stats["cost"]
kept = sum(1 for s in stats["sequences"] for g in s.get("ensemble_growth", []) if g["kept"])
parts = []
with open(csv, "a") as f:
    for sigma in ("0.2", "0.07", "0.05"):
        e = json.load(open(f"{name}.s{sigma}.eval.json"))
        within = sum(1 for r in e["rms"] if r <= e["tolerance"])
        f.write(f"{task},{n},{seed},{seconds},{cost:.4f},{kept},{sigma},{e['success_rate']:.3f},{within},"
                f"{1000 * e['median_rms']:.1f},{1000 * e['p90_rms']:.1f},{1000 * e['max_rms']:.1f}\n")
        parts.append(f"σ {sigma}: {within}/32, median {1000 * e['median_rms']:.1f} mm, max {1000 * e['max_rms']:.1f} mm")
print(f"{task} N_xi {n} seed {seed} ({seconds} s, cost {cost:.3f}, growth rounds kept {kept}): " + "; ".join(parts))
PY
    done
  done
done
echo "wrote $csv"
