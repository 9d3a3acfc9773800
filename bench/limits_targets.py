#!/usr/bin/env python3
"""Issue 15's targets for one task: plan it without limits, then with a workspace that cuts
through that plan's gripper paths and max_speed at 60 % of its peak speed; check both plans at
1 kHz and compare their nominal costs, held-out success and plan times (same run, same machine).

  bench/limits_targets.py --task examples/s_shape.json [--dloplan build/dloplan] [--out DIR]

Needs the Python module (build/python) for the nominal cost.
"""
import argparse
import json
import os
import platform
import resource
import subprocess
import sys
import time


def cpu_seconds():
    """User + system CPU seconds of the finished child processes so far."""
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def run(cmd):
    """Runs cmd; returns (wall seconds, CPU seconds, stderr). The CPU time is steadier than the
    wall time on a machine that other work shares."""
    start, cpu = time.monotonic(), cpu_seconds()
    done = subprocess.run(cmd, capture_output=True, text=True)
    if done.returncode != 0:
        sys.exit(f"{' '.join(cmd)} failed ({done.returncode}): {done.stderr.strip()}")
    return time.monotonic() - start, cpu_seconds() - cpu, done.stderr


def samples_of(export_path):
    data = json.load(open(export_path))
    paths = []
    for g in data["grippers"]:
        paths.append([(s["time"], s["x"], s["y"]) for s in g["samples"]])
    return data["dt"], paths


def peak_speed(dt, paths):
    peak = 0.0
    for path in paths:
        for (t0, x0, y0), (t1, x1, y1) in zip(path, path[1:]):
            if t1 > t0:
                peak = max(peak, ((x1 - x0) ** 2 + (y1 - y0) ** 2) ** 0.5 / (t1 - t0))
    return peak


def outside(box, paths):
    (x0, y0), (x1, y1) = box
    worst = 0.0
    for path in paths:
        for _, x, y in path:
            dx = max(x0 - x, 0.0, x - x1)
            dy = max(y0 - y, 0.0, y - y1)
            worst = max(worst, (dx * dx + dy * dy) ** 0.5)
    return worst


def cut_workspace(rope, points):
    """A workspace box around the rope (initial and target, rows [x, y]) and the gripper paths'
    points: the side where the paths go farthest beyond the rope's own extent is cut halfway
    between the two; the other sides leave 5 cm around everything. Returns (box, side, axis)."""
    lo = [min(p[i] for p in rope) for i in (0, 1)]
    hi = [max(p[i] for p in rope) for i in (0, 1)]
    plo = [min(p[i] for p in points) for i in (0, 1)]
    phi = [max(p[i] for p in points) for i in (0, 1)]
    beyond = {("min", 0): lo[0] - plo[0], ("min", 1): lo[1] - plo[1], ("max", 0): phi[0] - hi[0],
              ("max", 1): phi[1] - hi[1]}
    side, axis = max(beyond, key=beyond.get)
    box = [[min(lo[i], plo[i]) - 0.05 for i in (0, 1)], [max(hi[i], phi[i]) + 0.05 for i in (0, 1)]]
    if side == "min":
        box[0][axis] = 0.5 * (lo[axis] + plo[axis])
    else:
        box[1][axis] = 0.5 * (hi[axis] + phi[axis])
    return [[float(v) for v in c] for c in box], side, axis


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--task", required=True)
    ap.add_argument("--dloplan", default="build/dloplan")
    ap.add_argument("--out", default="out/limits")
    ap.add_argument("--speed-fraction", type=float, default=0.6)
    args = ap.parse_args()
    os.makedirs(args.out, exist_ok=True)
    sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(args.dloplan)), "python"))
    import dloplan  # noqa: E402
    import numpy as np  # noqa: E402

    name = os.path.splitext(os.path.basename(args.task))[0]
    load = os.getloadavg()
    print(f"machine: {platform.node()} {platform.processor() or platform.machine()}, {os.cpu_count()} cores;"
          f" task {args.task}; dloplan {args.dloplan}")
    free_plan = os.path.join(args.out, f"{name}_free.json")
    t_free, cpu_free, _ = run([args.dloplan, "plan", args.task, "-o", free_plan, "--quiet"])
    free_export = os.path.join(args.out, f"{name}_free_grippers.json")
    run([args.dloplan, "export", args.task, "--plan", free_plan, "--rate", "1000", "-o", free_export, "--quiet"])
    dt, paths = samples_of(free_export)
    peak = peak_speed(dt, paths)

    task = json.load(open(args.task))
    t = dloplan.Task.load(args.task)
    box, side, axis = cut_workspace(np.vstack([t.initial, t.target]), [p[1:] for path in paths for p in path])
    task["limits"] = {"workspace": box, "max_speed": args.speed_fraction * peak}
    limited_task = os.path.join(args.out, f"{name}_limited_task.json")
    json.dump(task, open(limited_task, "w"), indent=1)
    print(f"unconstrained plan: peak speed {peak:.4f} m/s, paths {outside(box, paths) * 1000:.1f} mm outside the "
          f"workspace {box} (cut on the {side} {'xy'[axis]} side)")

    limited_plan = os.path.join(args.out, f"{name}_limited.json")
    t_lim, cpu_lim, _ = run([args.dloplan, "plan", limited_task, "-o", limited_plan, "--quiet"])
    lim_export = os.path.join(args.out, f"{name}_limited_grippers.json")
    _, _, warnings = run([args.dloplan, "export", limited_task, "--plan", limited_plan, "--rate", "1000", "-o",
                       lim_export])
    _, lpaths = samples_of(lim_export)
    lpeak = peak_speed(dt, lpaths)
    excess = json.load(open(limited_plan))["stats"].get("limit_excess")

    def nominal_cost(plan_path):
        traj = dloplan.simulate(t, dloplan.Plan.load(plan_path))
        final = traj.positions[-1]
        return float(t.to_dict().get("weights", {}).get("goal", 100.0) * ((final - t.target) ** 2).sum())

    def held_out(plan_path):
        ev = dloplan.evaluate(t, dloplan.Plan.load(plan_path), systems=32, seed=7)
        return ev["success_rate"], ev["mean_terminal_cost"]

    c_free, c_lim = nominal_cost(free_plan), nominal_cost(limited_plan)
    s_free, s_lim = held_out(free_plan), held_out(limited_plan)
    limit_lines = [l for l in warnings.splitlines() if "limits." in l]
    print(f"constrained plan at 1 kHz: peak speed {lpeak:.4f} m/s (limit {args.speed_fraction * peak:.4f}), "
          f"{outside(box, lpaths) * 1000:.2f} mm outside the workspace; export warnings: {len(limit_lines)}; "
          f"stats.limit_excess {excess}")
    print(f"nominal cost: unconstrained {c_free:.4f}, constrained {c_lim:.4f}, ratio {c_lim / c_free:.2f} "
          f"(target <= 1.3)")
    print(f"held-out (32 ropes, seed 7): unconstrained {s_free[0] * 100:.0f} % within 1 cm, mean cost "
          f"{s_free[1]:.4f}; constrained {s_lim[0] * 100:.0f} %, {s_lim[1]:.4f}")
    print(f"plan time: unconstrained {t_free:.1f} s, constrained {t_lim:.1f} s, ratio {t_lim / t_free:.2f} "
          f"(target <= 1.15); CPU time {cpu_free:.1f} s, {cpu_lim:.1f} s, ratio {cpu_lim / cpu_free:.2f}; "
          f"load average before {load[0]:.2f}")
    for label, path in (("unconstrained", free_plan), ("constrained", limited_plan)):
        st = json.load(open(path))["stats"]
        print(f"{label}: sequence {json.load(open(path))['sequence']}, robust cost {st['cost']:.4f}, coarse "
              f"{st['coarse_seconds']:.1f} s, refine {st['refine_seconds']:.1f} s, Gauss-Newton iterations "
              f"{len(st['sequences'][st['chosen']]['refine']['iterations'])} (chosen sequence)")


if __name__ == "__main__":
    main()
