#!/usr/bin/env bash
# The paper's robustness study (Sec. V-A, Table II): for the line and curve tasks, refine from a
# zero control (no MPPI) with N_xi = 8 perturbed systems ("ours") and with N_xi = 1 (the
# nominal rope only, "baseline"), then apply each plan to 32 new perturbed systems. Twice: with
# the paper's ensemble (copies rebuilt from mass 0, one material) and with ours (placed by rigid
# fit, alpha and mu log-normal with std 0.2; docs/robustness.md), each evaluated on new ropes of
# its own kind.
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
for ensemble in paper ours; do
for task in line curve; do
  for systems in 8 1; do
    python3 "$root/bench/table2_task.py" "$root/examples/$task.json" "$work/${ensemble}_${task}_$systems.json" \
      "$systems" "${sequence[$task]}" "$max_iterations" "$ensemble"
    base="$work/${ensemble}_${task}_$systems"
    "$dloplan" plan "$base.json" -o "$base.plan.json" --quiet
    "$dloplan" evaluate "$base.json" --plan "$base.plan.json" --systems 32 -o "$base.eval.json" --quiet
  done
done
done

python3 - "$work" <<'PY'
import json, sys, os
work = sys.argv[1]
paper = {"line": {"baseline": (1.84, 0.0251), "ours": (0.0181, 0.00391)},
         "curve": {"baseline": (1.29, 0.0250), "ours": (0.0956, 0.00723)}}
for ensemble in ("paper", "ours"):
    print()
    print(f"ensemble: {ensemble}" + (" (copies from mass 0, one material)" if ensemble == "paper" else
                                     " (rigid fit, alpha and mu std 0.2)"))
    print(f"{'task':6} {'':9} {'baseline N=1':>34} {'ours N=8':>34} {'ratio':>6}   refine (N=1 | N=8)")
    print(f"{'':6} {'':9} {'mean j_f':>12} {'avg sigma':>11} {'success':>9} {'mean j_f':>12} {'avg sigma':>11} {'success':>9}")
    for task in ("line", "curve"):
        ev = {n: json.load(open(os.path.join(work, f"{ensemble}_{task}_{n}.eval.json"))) for n in (1, 8)}
        pl = {n: json.load(open(os.path.join(work, f"{ensemble}_{task}_{n}.plan.json"))) for n in (1, 8)}
        row = lambda e: f"{e['mean_terminal_cost']:12.4g} {e['mean_position_std']:11.5g} {100 * e['success_rate']:8.0f}%"
        ratio = ev[1]['mean_terminal_cost'] / ev[8]['mean_terminal_cost']
        print(f"{task:6} {'dloplan':9} {row(ev[1])} {row(ev[8])} {ratio:6.1f}   ", end="")
        for n in (1, 8):
            r = pl[n]["stats"]["sequences"][0]["refine"]
            print(f"{r['termination']} {len(r['iterations'])} it |g| {r['final_gradient_norm']:.2g} {r['seconds']:.1f} s", end=" | " if n == 1 else "\n")
        if ensemble == "paper":
            pb, po = paper[task]["baseline"], paper[task]["ours"]
            print(f"{'':6} {'paper':9} {pb[0]:12.4g} {pb[1]:11.4g} {'':>9} {po[0]:12.4g} {po[1]:11.4g} {'':>9} {pb[0] / po[0]:6.1f}")
PY
