#!/usr/bin/env python3
"""Strong-scaling model of `mpirun -n K dloplan plan` (docs/scaling.md), from one plan file
written by one process on one thread (not --reproducible: it needs the times).

The coarse search is split round robin over the processes, sequence by sequence and round by
round (successive halving), so a round lasts as long as the busiest process's sequences; the
refinement splits its systems (derivatives and trial costs) over the processes in contiguous
blocks, so it scales with ceil(R / K) / R; the rest of the refinement (linear solves, ensembles,
validation) is counted as serial. Messages: per sequence and round the MPPI state and records,
per derivative evaluation every system's gradient and lower triangle of H, all-gathered.

Usage: scaling_model.py PLAN.json [--latency S] [--bandwidth BYTES_PER_S] [--max K]
"""
import argparse
import json
import math


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("plan")
    parser.add_argument("--latency", type=float, default=20e-6, help="per collective step, s (default: 10 GbE, 20 µs)")
    parser.add_argument("--bandwidth", type=float, default=1.25e9, help="bytes/s into one process (default 10 Gb/s)")
    parser.add_argument("--max", type=int, default=64)
    parser.add_argument("--measured", nargs="*", default=[], help="K=SECONDS pairs measured, for the table")
    args = parser.parse_args()
    stats = json.load(open(args.plan))["stats"]
    seqs = stats["sequences"]
    coarse = [s for s in seqs if "mppi" in s]
    refined = [s for s in seqs if "refine" in s]
    systems = stats["refine_systems"]
    # The sequence search: per-sequence MPPI times (all rounds together; with halving, the
    # rounds' split is proportional to the iterations each ran, which the records give).
    per_iteration = {s["index"]: s["mppi"]["seconds"] / max(1, len(s["mppi"]["best_cost"])) for s in coarse}
    iterations = {s["index"]: len(s["mppi"]["best_cost"]) for s in coarse}
    # Round r ran the sequences with more than its cumulative iterations before it.
    levels = sorted(set(iterations.values()))
    rounds = []  # (sequences alive, iterations in the round)
    done = 0
    for level in levels:
        alive = sorted(i for i, n in iterations.items() if n >= level)
        rounds.append((alive, level - done))
        done = level
    # Size of θ from the chosen plan's controls.
    plan = json.load(open(args.plan))
    params = sum(len(piece) for step in plan["controls"] for g in step for ch in g for piece in ch)
    total_mppi_iterations = max(iterations.values())
    mppi_bytes = 8 * (2 * params + 3 * total_mppi_iterations + 12)
    derivative_bytes = 8 * (params * (params + 1) // 2 + params + 8)
    gn_iterations = sum(len(s["refine"]["iterations"]) for s in refined)
    derivative_evaluations = gn_iterations + len(refined)  # one per accepted step, one at the start
    trials = sum(s["refine"]["trials"] for s in refined)
    parallel_refine = sum(s["refine"]["derivative_seconds"] + s["refine"]["trial_seconds"] for s in refined)
    serial_refine = max(0.0, stats["refine_seconds"] - parallel_refine)
    other = max(0.0, stats["total_seconds"] - stats["coarse_seconds"] - stats["refine_seconds"])
    measured = dict((int(k), float(v)) for k, v in (m.split("=") for m in args.measured))

    print(f"input: {args.plan}: {len(coarse)} sequences searched in {len(rounds)} round(s), "
          f"θ of {params} coefficients, {systems} refinement systems, {len(refined)} sequences refined "
          f"({gn_iterations} Gauss-Newton iterations, {trials} trial costs)")
    print(f"one process, one thread: coarse {stats['coarse_seconds']:.1f} s, refine {stats['refine_seconds']:.1f} s "
          f"(derivatives and trial costs {parallel_refine:.1f} s, the rest {serial_refine:.1f} s), "
          f"other {other:.1f} s, total {stats['total_seconds']:.1f} s")
    print(f"messages: {mppi_bytes / 1e3:.1f} kB per sequence and round (MPPI state and records), "
          f"{derivative_bytes / 1e3:.1f} kB per system and derivative evaluation (g and the lower triangle of H)")
    print(f"network: {args.latency * 1e6:.0f} µs per collective step, {args.bandwidth / 1e9:.2f} GB/s into a process")
    print()
    print("| K | coarse s | refine s | messages s | total s | speedup | efficiency | measured s |")
    print("|---:|---:|---:|---:|---:|---:|---:|---:|")
    base = None
    k = 1
    while k <= args.max:
        coarse_time = 0.0
        comm = 0.0
        for alive, its in rounds:
            busiest = max(sum(per_iteration[s] * its for s in alive[r::k]) for r in range(k))
            coarse_time += busiest
            if k > 1:
                comm += args.latency * math.ceil(math.log2(k)) * 2 + len(alive) * mppi_bytes / args.bandwidth
        share = math.ceil(systems / k) / systems
        refine_time = serial_refine + parallel_refine * share
        if k > 1:
            received = derivative_evaluations * systems * derivative_bytes * (1 - 1 / k)
            collectives = derivative_evaluations * 2 + trials * 2 + 3 * (gn_iterations + derivative_evaluations)
            comm += received / args.bandwidth + collectives * args.latency * math.ceil(math.log2(k))
        total = coarse_time + refine_time + comm + other
        base = base or total
        m = f"{measured[k]:.1f}" if k in measured else ""
        print(f"| {k} | {coarse_time:.1f} | {refine_time:.1f} | {comm:.2f} | {total:.1f} | {base / total:.2f} | "
              f"{base / total / k:.0%} | {m} |")
        k *= 2


if __name__ == "__main__":
    main()
