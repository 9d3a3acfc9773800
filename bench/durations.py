#!/usr/bin/env python3
"""Durations as a decision (issue 28, docs/limits.md): one task planned with fixed step durations
(a sweep) and with a duration range, each plan checked at 1 kHz against the task's limits
(export) and evaluated on held-out ropes; the same run, the same machine.

  bench/durations.py --task examples/yumi_s_shape.json [--sweep 1,1.5,2,2.5,3] [--range 1,3,3]
  bench/durations.py --task examples/c_shape.json --speed-cap 0.6 [--cut-workspace]

--speed-cap F first plans the task as it is (the free plan), then gives it max_speed at F times
that plan's peak speed (and with --cut-workspace a workspace box cut halfway into the side where
the free plan's gripper paths go farthest beyond the rope, as bench/limits_targets.py does).
Prints one row per plan: durations, held-out share within 1 cm (count, 95 % Wilson interval),
median RMS, limit violations at 1 kHz, nominal cost, executed time and plan time.
"""
import argparse
import json
import math
import os
import platform
import subprocess
import sys
import time

from limits_targets import cut_workspace


def run(cmd):
    start = time.monotonic()
    done = subprocess.run(cmd, capture_output=True, text=True)
    if done.returncode != 0:
        sys.exit(f"{' '.join(cmd)} failed ({done.returncode}): {done.stderr.strip()}")
    return time.monotonic() - start, done.stderr


def wilson(k, n, z=1.96):
    if n == 0:
        return 0.0, 1.0
    p = k / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return max(0.0, centre - half), min(1.0, centre + half)


def peak_speed(export_path):
    data = json.load(open(export_path))
    peak = 0.0
    for g in data["grippers"]:
        s = g["samples"]
        for a, b in zip(s, s[1:]):
            if b["time"] > a["time"]:
                peak = max(peak, math.hypot(b["x"] - a["x"], b["y"] - a["y"]) / (b["time"] - a["time"]))
    return peak


def paths_of(export_path):
    return [[(s["x"], s["y"]) for s in g["samples"]] for g in json.load(open(export_path))["grippers"]]


class Bench:
    def __init__(self, args):
        self.args = args
        self.rows = []

    def measure(self, label, task_path, out):
        a = self.args
        plan = os.path.join(a.out, f"{out}.json")
        seconds, _ = run([a.dloplan, "plan", task_path, "-o", plan, "-q", "--threads", str(a.threads)])
        exported = os.path.join(a.out, f"{out}_grippers.json")
        _, export_err = run([a.dloplan, "export", task_path, "--plan", plan, "--rate", "1000", "-o", exported])
        violations = sum(1 for line in export_err.splitlines() if "limits." in line)
        evaluation = os.path.join(a.out, f"{out}_eval.json")
        run([a.dloplan, "evaluate", task_path, "--plan", plan, "--systems", str(a.systems), "--seed", str(a.seed),
             "-o", evaluation, "-q", "--threads", str(a.threads)])
        ev = json.load(open(evaluation))
        trajectory = os.path.join(a.out, f"{out}_trajectory.json")
        run([a.dloplan, "simulate", task_path, "--plan", plan, "-o", trajectory, "--every", "100000000", "-q"])
        final = json.load(open(trajectory))["positions"][-1]
        target = json.load(open(task_path))["target"]
        weight = json.load(open(task_path)).get("weights", {}).get("goal", 100.0)
        nominal = weight * sum((x - tx) ** 2 + (y - ty) ** 2 for (x, y), (tx, ty) in zip(final, target))
        p = json.load(open(plan))
        durations = p.get("durations") or [p["duration"]] * len(p["sequence"])
        stats = p["stats"]
        ok = sum(1 for r in ev["rms"] if r is not None and r < ev["tolerance"])
        row = {"label": label, "durations": durations, "executed": sum(durations) + (p.get("settle") or 0.0),
               "success": ok, "n": len(ev["rms"]), "median_mm": 1e3 * ev["median_rms"],
               "p90_mm": 1e3 * ev["p90_rms"], "max_mm": 1e3 * ev["max_rms"], "violations": violations,
               "cost": stats["cost"], "nominal": nominal, "plan_seconds": seconds,
               "sequence": p["sequence"], "warnings": [w for w in stats.get("warnings", []) if "no duration" in w],
               "export": exported}
        self.rows.append(row)
        lo, hi = wilson(ok, row["n"])
        print(f"{label:>26}: durations {','.join(f'{d:g}' for d in durations)} s, executed {row['executed']:.2f} s; "
              f"held-out {ok}/{row['n']} within 1 cm (95 % {100 * lo:.0f}-{100 * hi:.0f} %), median "
              f"{row['median_mm']:.1f} mm, p90 {row['p90_mm']:.1f}, worst {row['max_mm']:.1f}; violations at 1 kHz "
              f"{violations}; nominal goal cost {nominal:.4f}, robust cost {row['cost']:.4f}; plan {seconds:.1f} s; "
              f"sequence {row['sequence']}", flush=True)
        for w in row["warnings"]:
            print(f"{'':>28}warning: {w}", flush=True)
        return row


def with_grasps(task, **grasps):
    t = json.loads(json.dumps(task))
    t.setdefault("grasps", {}).update(grasps)
    return t


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--task", required=True)
    ap.add_argument("--dloplan", default="build/dloplan")
    ap.add_argument("--out", default="out/durations")
    ap.add_argument("--sweep", default="1,1.5,2,2.5,3", help="fixed durations, s (empty: none)")
    ap.add_argument("--range", default="1,3,3", help="min,max,levels of the duration range")
    ap.add_argument("--time-weight", type=float, help="weights.time (default: the task's)")
    ap.add_argument("--speed-cap", type=float, help="max_speed at this fraction of the free plan's peak")
    ap.add_argument("--cut-workspace", action="store_true")
    ap.add_argument("--systems", type=int, default=32)
    ap.add_argument("--seed", type=int, default=7)
    ap.add_argument("--threads", type=int, default=0)
    args = ap.parse_args()
    os.makedirs(args.out, exist_ok=True)
    print(f"machine: {platform.node()} {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
          f"load {os.getloadavg()[0]:.2f}; task {args.task}; dloplan {args.dloplan}; held-out: {args.systems} "
          f"ropes, seed {args.seed}", flush=True)
    name = os.path.splitext(os.path.basename(args.task))[0]
    task = json.load(open(args.task))
    if args.time_weight is not None:
        task.setdefault("weights", {})["time"] = args.time_weight
    bench = Bench(args)

    def write(t, suffix):
        path = os.path.join(args.out, f"{name}_{suffix}_task.json")
        json.dump(t, open(path, "w"), indent=1)
        return path

    free = None
    if args.speed_cap:
        free = bench.measure("free plan (no limits)", write(task, "free"), f"{name}_free")
        peak = peak_speed(free["export"])
        limits = {"max_speed": args.speed_cap * peak}
        if args.cut_workspace:
            paths = [p for path in paths_of(free["export"]) for p in path]
            box, side, axis = cut_workspace(task["initial"] + task["target"], paths)
            # The free paths' farthest point beyond the cut side.
            far = min(p[axis] for p in paths) if side == "min" else max(p[axis] for p in paths)
            cut = box[0][axis] if side == "min" else box[1][axis]
            print(f"{'':>28}workspace {box}: the free paths leave it by {1e3 * abs(far - cut):.1f} mm on the "
                  f"{side} {'xy'[axis]} side", flush=True)
            limits["workspace"] = box
        task["limits"] = limits
        print(f"{'':>28}free peak speed {peak:.4f} m/s; limits {json.dumps(limits)}", flush=True)
    fixed = []
    for d in [float(x) for x in args.sweep.split(",") if x]:
        fixed.append(bench.measure(f"fixed {d:g} s", write(with_grasps(task, duration=d), f"fixed{d:g}"),
                                   f"{name}_fixed{d:g}"))
    lo, hi, levels = args.range.split(",")
    ranged = bench.measure(f"range {lo}-{hi} s, {levels} levels",
                           write(with_grasps(task, duration={"min": float(lo), "max": float(hi),
                                                             "levels": int(levels)}), "range"),
                           f"{name}_range")
    print()
    if fixed:
        reach = [r for r in fixed if r["success"] >= 0.9 * r["n"]]
        if reach:
            best = min(reach, key=lambda r: r["executed"])
            print(f"shortest fixed duration with >= 90 % within 1 cm: {best['label']} (executed {best['executed']:.2f} s);"
                  f" the range's executed time is {ranged['executed'] / best['executed']:.2f}x it (target <= 1.25)")
        else:
            print("no fixed duration of the sweep reaches 90 % within 1 cm")
        longest = max(fixed, key=lambda r: r["durations"][0])
        print(f"plan time: range {ranged['plan_seconds']:.1f} s, fixed at the range's longest ({longest['label']}) "
              f"{longest['plan_seconds']:.1f} s: {ranged['plan_seconds'] / longest['plan_seconds']:.2f}x (target <= 2)")
    if free is not None:
        print(f"against the free plan: held-out {ranged['success']}/{ranged['n']} vs {free['success']}/{free['n']}; "
              f"nominal goal cost {ranged['nominal']:.4f} vs {free['nominal']:.4f}: {ranged['nominal'] / free['nominal']:.2f}x "
              f"the free plan's (target <= 1.3)")


if __name__ == "__main__":
    main()
