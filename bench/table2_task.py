#!/usr/bin/env python3
"""A task of the paper's robustness study (Table II), made from an example task.

Usage: table2_task.py TASK.json OUT.json SYSTEMS SEQUENCES MAX_ITERATIONS ENSEMBLE

Refined from a zero control (no MPPI) with SYSTEMS perturbed systems, the paper's stop (|g| <
1e-4 only) and at most MAX_ITERATIONS iterations, on the grasp SEQUENCES (a JSON list of
sequences). ENSEMBLE "paper": copies rebuilt from mass 0 with one material; "ours": the task's
defaults (rigid fit, alpha and mu perturbed). Used by bench/table2.sh and bench/line_sequences.sh.
"""
import json
import sys

source, out, systems, sequences, max_iterations, ensemble = sys.argv[1:7]
task = json.load(open(source))
task["robust"] = {"systems": int(systems), "perturbation_std": 0.2, "seed": 1}
if ensemble == "paper":
    task["robust"].update({"placement": "from_start", "material_std": 0})
task["mppi"] = {"iterations": 0}
task["grasps"] = {"sequences": json.loads(sequences)}
task["refine"] = {"gradient_tolerance": 1e-4, "function_tolerance": 0, "max_iterations": int(max_iterations)}
json.dump(task, open(out, "w"), indent=2)
