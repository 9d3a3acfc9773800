#!/usr/bin/env bash
# Strong scaling of `dloplan plan` over MPI processes (docs/scaling.md): the same task planned
# by 1 process on 1 thread, 1 process on 2 threads and 2 processes on 1 thread each (the honest
# comparison on a machine of 2 cores: both use 2 cores), then the model to 64 processes from
# the one-thread run's per-sequence times and the messages' sizes. Also checks that the three
# plans agree (everything but times, thread and process counts, memory).
# Usage: bench/scaling.sh [TASK.json]   (default: the S task, about 5 minutes on 2 cores)
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
"$root/scripts/build.sh" --target dloplan_cli >/dev/null
task="${1:-$root/examples/s_shape.json}"
cli="$root/build/dloplan"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
launch=(mpirun --oversubscribe --bind-to none)
[ "$(id -u)" -eq 0 ] && launch+=(--allow-run-as-root)

echo "machine: $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //'), $(nproc) threads; $(mpirun --version | head -1)"
echo "task: $task (its own settings); load average before: $(cut -d' ' -f1-3 /proc/loadavg)"
run() {  # name, then the command; prints the wall time
  local name="$1"; shift
  local start end
  start=$(date +%s.%N)
  "$@" -o "$work/$name.json" -q
  end=$(date +%s.%N)
  python3 -c "print(f'{\"$name\":>12}: {$end - $start:.1f} s wall')"
}
run p1t1 "$cli" plan "$task" --threads 1
run p1t2 "$cli" plan "$task" --threads 2
run p2t1 "${launch[@]}" -n 2 "$cli" plan "$task" --threads 1
python3 - "$work" <<'PY'
import json, sys
work = sys.argv[1]
def strip(value):
    if isinstance(value, dict):
        return {k: strip(v) for k, v in value.items()
                if not k.endswith("seconds") and k not in ("threads", "processes", "memory")}
    if isinstance(value, list):
        return [strip(v) for v in value]
    return value
plans = {n: json.load(open(f"{work}/{n}.json")) for n in ("p1t1", "p1t2", "p2t1")}
same = all(strip(plans[n]) == strip(plans["p1t1"]) for n in plans)
print("plans agree (all but times, counts, memory):", "yes" if same else "NO")
print("| run | coarse s | refine s | total s | processes | threads |")
print("|---|---:|---:|---:|---:|---:|")
for n, p in plans.items():
    s = p["stats"]
    print(f"| {n} | {s['coarse_seconds']:.1f} | {s['refine_seconds']:.1f} | {s['total_seconds']:.1f} | {s['processes']} | {s['threads']} |")
t1 = plans["p1t1"]["stats"]["total_seconds"]
for n in ("p1t2", "p2t1"):
    print(f"speedup of {n} over p1t1: {t1 / plans[n]['stats']['total_seconds']:.2f}")
if not same:
    sys.exit(1)
PY
echo
echo "model (bench/scaling_model.py) from the one-thread run:"
t2=$(python3 -c "import json;print(json.load(open('$work/p2t1.json'))['stats']['total_seconds'])")
python3 "$root/bench/scaling_model.py" "$work/p1t1.json" --measured "1=$(python3 -c "import json;print(json.load(open('$work/p1t1.json'))['stats']['total_seconds'])")" "2=$t2"
echo
echo "same model on one machine's shared memory (1 µs, 10 GB/s):"
python3 "$root/bench/scaling_model.py" "$work/p1t1.json" --latency 1e-6 --bandwidth 1e10 --max 2
