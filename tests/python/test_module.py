"""The Python module (docs/python.md) against the files and the CLI it mirrors.

Run by ctest (python_module) with PYTHONPATH at build/python and DLOPLAN_CLI, DLOPLAN_SOURCE set.
"""

import json
import os
import signal
import subprocess
import threading
import warnings
from pathlib import Path

import numpy as np
import pytest

import dloplan

SOURCE = Path(os.environ.get("DLOPLAN_SOURCE", Path(__file__).resolve().parents[2]))
CLI = os.environ.get("DLOPLAN_CLI", str(SOURCE / "build" / "dloplan"))
S_TASK = SOURCE / "examples" / "s_shape.json"
S_PLAN = SOURCE / "examples" / "plans" / "s_shape_hand.json"


def small_task_dict(**extra):
    """The line task with a small search: 4 one-step sequences, a few iterations (seconds)."""
    d = json.loads((SOURCE / "examples" / "line.json").read_text())
    d["grasps"] = {"sequence_length": 1}
    d["mppi"] = {"iterations": 4}
    d["refine"] = {"max_iterations": 3}
    d.update(extra)
    return d


@pytest.fixture(scope="module")
def small_task():
    return dloplan.Task.from_dict(small_task_dict())


def test_task_load_and_arrays():
    task = dloplan.Task.load(S_TASK)
    assert task.num_masses == 20
    for array in (task.initial, task.target):
        assert array.shape == (20, 2)
        assert array.dtype == np.float64
    assert task.rest is None
    assert len(task.sequences) == 64
    assert task.to_dict() == json.loads(S_TASK.read_text())
    # A task with its own rest shape.
    d = json.loads(S_TASK.read_text())
    d["rest"] = d["initial"]
    d["initial"] = [[x, 0.01 * x * x] for x, _ in d["initial"]]
    bent = dloplan.Task.from_dict(d)
    assert bent.rest.shape == (20, 2)
    assert not np.allclose(bent.rest, bent.initial)


def test_input_errors_name_the_field(tmp_path):
    with pytest.raises(dloplan.InputError) as error:
        dloplan.Task.from_dict({"initial": [[0, 0], [1, 0]]})
    assert isinstance(error.value, ValueError)
    assert error.value.field == "target"
    assert str(error.value).startswith("target: ")
    d = json.loads(S_TASK.read_text())
    d["rod"]["friction"] = -1
    with pytest.raises(dloplan.InputError, match=r"^rod\.friction: "):
        dloplan.Task.from_dict(d)
    missing = tmp_path / "missing.json"
    with pytest.raises(dloplan.InputError, match=str(missing)):
        dloplan.Task.load(missing)
    task = dloplan.Task.load(S_TASK)
    plan = dloplan.Plan.load(S_PLAN)
    with pytest.raises(dloplan.InputError, match="^every: "):
        dloplan.simulate(task, plan, every=0)
    with pytest.raises(dloplan.InputError, match="^threads: "):
        dloplan.plan(task, threads=-1)
    with pytest.raises(dloplan.InputError, match="^layers: "):
        dloplan.render(task, plan, tmp_path / "a.png", layers="nonsense")
    assert not (tmp_path / "a.png").exists()


def test_plan_file_round_trip(tmp_path):
    plan = dloplan.Plan.load(S_PLAN)
    assert plan.sequence == [[0], [18], [6]]
    assert plan.controls.shape == (36,)
    assert plan.complete
    assert isinstance(plan.stats, dict)
    plan.save(tmp_path / "copy.json")
    copy = dloplan.Plan.load(tmp_path / "copy.json")
    assert copy.to_dict() == plan.to_dict()
    assert np.array_equal(copy.controls, plan.controls)
    assert dloplan.Plan.from_dict(plan.to_dict()).to_dict() == plan.to_dict()


def test_simulate_matches_the_cli(tmp_path):
    task = dloplan.Task.load(S_TASK)
    plan = dloplan.Plan.load(S_PLAN)
    trajectory = dloplan.simulate(task, plan, every=10)
    assert trajectory.positions.shape == (301, 20, 2)
    assert trajectory.times.shape == (301,)
    assert np.all(np.diff(trajectory.times) > 0)
    assert not trajectory.diverged
    out = tmp_path / "trajectory.json"
    subprocess.run([CLI, "simulate", S_TASK, "--plan", S_PLAN, "--every", "10", "-o", out, "-q"], check=True)
    cli = json.loads(out.read_text())
    assert np.array_equal(np.array(cli["positions"]), trajectory.positions)
    assert np.array_equal(np.array(cli["times"]), trajectory.times)


def test_plan_equals_the_cli_reproducible_file(tmp_path, small_task):
    task_file = tmp_path / "task.json"
    task_file.write_text(json.dumps(small_task_dict()))
    out = tmp_path / "plan.json"
    subprocess.run([CLI, "plan", task_file, "-o", out, "--reproducible", "--seed", "3", "-q"], check=True)
    cli = json.loads(out.read_text())
    plan = dloplan.plan(small_task, seed=3, reproducible=True)
    assert plan.complete
    ours = plan.to_dict()
    assert ours == cli
    # Without `reproducible` only the stats differ (timings and memory).
    timed = dloplan.plan(small_task, seed=3).to_dict()
    assert {k: v for k, v in timed.items() if k != "stats"} == {k: v for k, v in cli.items() if k != "stats"}
    # Another seed, another plan.
    assert dloplan.plan(small_task, seed=4, reproducible=True).to_dict() != cli


def test_a_duration_range_plans_as_the_cli_and_simulates_each_steps_duration(tmp_path):
    d = small_task_dict()
    d["grasps"] = {"sequence_length": 2, "points": [0, 18], "duration": {"min": 0.5, "max": 1.0, "levels": 2}}
    task_file = tmp_path / "range.json"
    task_file.write_text(json.dumps(d))
    out = tmp_path / "plan.json"
    subprocess.run([CLI, "plan", task_file, "-o", out, "--reproducible", "-q"], check=True)
    cli = json.loads(out.read_text())
    plan = dloplan.plan(dloplan.Task.from_dict(d), reproducible=True)
    assert plan.to_dict() == cli
    assert len(plan.durations) == 2 and all(x in (0.5, 1.0) for x in plan.durations)
    assert plan.duration == plan.durations[0]  # the planner gives a sequence's steps one duration
    chosen = cli["stats"]["sequences"][[e["index"] for e in cli["stats"]["sequences"]].index(cli["stats"]["chosen"])]
    assert chosen["durations"] == plan.durations
    assert chosen["time_cost"] == pytest.approx(0.05 * sum(plan.durations), rel=1e-12)
    # A plan of steps with durations of their own: simulate runs each for its own time.
    retimed = {k: v for k, v in cli.items() if k not in ("duration", "durations")}
    retimed["durations"] = [0.5, 1.0]
    hand = dloplan.Plan.from_dict(retimed)
    assert hand.duration is None and hand.durations == [0.5, 1.0]
    trajectory = dloplan.simulate(dloplan.Task.from_dict(d), hand)
    assert trajectory.times[-1] == pytest.approx(1.5 + d.get("grasps", {}).get("settle", 0.0))


def test_progress_events_and_a_callback_that_raises(small_task):
    events = []
    dloplan.plan(small_task, progress=events.append)
    kinds = {e["kind"] for e in events}
    assert {"coarse_done", "refine_iteration", "sequence_done"} <= kinds
    coarse = [e for e in events if e["kind"] == "coarse_done"]
    assert len(coarse) == 4 and all(e["num_sequences"] == 4 for e in coarse)
    assert all(len(e["points"]) == 1 for e in coarse)

    class Stop(Exception):
        pass

    def stop(event):
        raise Stop(event["kind"])

    with pytest.raises(Stop):
        dloplan.plan(small_task, progress=stop)


def test_ctrl_c_returns_the_best_plan_so_far_marked_incomplete():
    # SIGINT while the planner computes (the GIL released), as a user's Ctrl-C. Each sequence
    # gets 40 MPPI iterations (about 0.2 s or more), so that the signal, 50 ms after the first
    # sequence, lands inside the search on any machine.
    task = dloplan.Task.from_dict(small_task_dict(mppi={"iterations": 40}))
    seen = []

    def interrupt_after_the_first_sequence(event):
        seen.append(event["kind"])
        if event["kind"] == "coarse_done" and event["sequence"] == 0:
            threading.Timer(0.05, os.kill, (os.getpid(), signal.SIGINT)).start()

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        plan = dloplan.plan(task, progress=interrupt_after_the_first_sequence)
    assert not plan.complete
    assert any("interrupted" in str(w.message) for w in caught)
    assert seen.count("coarse_done") < 4, "the search stopped early"


def test_the_gil_is_released_and_two_threads_plan_at_once(small_task):
    alone = dloplan.plan(small_task, seed=5, threads=1, reproducible=True).to_dict()
    results = [None, None]
    ticks = []

    def work(i):
        results[i] = dloplan.plan(small_task, seed=5, threads=1, reproducible=True).to_dict()

    threads = [threading.Thread(target=work, args=(i,)) for i in range(2)]
    for t in threads:
        t.start()
    while any(t.is_alive() for t in threads):
        ticks.append(1)  # Python runs while both plan
        threading.Event().wait(0.01)
    for t in threads:
        t.join()
    assert results[0] == alone and results[1] == alone
    assert len(ticks) > 10


def test_evaluate_render_export(tmp_path, small_task):
    task = dloplan.Task.load(S_TASK)
    plan = dloplan.Plan.load(S_PLAN)
    report = dloplan.evaluate(task, plan, systems=4, seed=2)
    assert report["systems"] == 4 and len(report["rms"]) == 4
    # The share of the new ropes that end within the tolerance (1 cm RMS), from their own RMS.
    assert report["success_rate"] == sum(r < 0.01 for r in report["rms"]) / 4
    # The rest shape's std follows the shape's unless given.
    assert report["rest_perturbation_std"] == report["perturbation_std"]
    rest = dloplan.evaluate(task, plan, systems=4, seed=2, rest_perturbation_std=0.01)
    assert rest["rest_perturbation_std"] == 0.01 and rest["rms"] != report["rms"]
    out = tmp_path / "evaluation.json"
    subprocess.run([CLI, "evaluate", S_TASK, "--plan", S_PLAN, "--systems", "4", "--seed", "2", "-o", out, "-q"],
                   check=True)
    assert json.loads(out.read_text()) == report

    dloplan.render(task, plan, tmp_path / "plan.png", width=320, height=240)
    assert (tmp_path / "plan.png").read_bytes()[1:4] == b"PNG"
    dloplan.render(task, plan, tmp_path / "plan.html", fps=10)
    assert (tmp_path / "plan.html").read_text().startswith("<!DOCTYPE html>")
    assert plan._repr_png_() is None  # a loaded plan does not know its task
    made = dloplan.plan(small_task)
    assert made._repr_png_()[1:4] == b"PNG"

    warnings_list = dloplan.export(task, plan, tmp_path / "grippers.csv", rate=100)
    assert isinstance(warnings_list, list)
    assert (tmp_path / "grippers.csv").read_text().count("\n") > 100
    # The same file as the CLI's, byte for byte, and the same warnings (the S task has no
    # limits: none) as a task with a speed limit the hand plan breaks.
    subprocess.run([CLI, "export", S_TASK, "--plan", S_PLAN, "--rate", "100", "-o", tmp_path / "cli.csv", "-q"],
                   check=True)
    assert (tmp_path / "cli.csv").read_bytes() == (tmp_path / "grippers.csv").read_bytes()
    assert warnings_list == []
    limited = json.loads(S_TASK.read_text())
    limited["limits"] = {"max_speed": 0.01}
    limited_file = tmp_path / "limited.json"
    limited_file.write_text(json.dumps(limited))
    broken = dloplan.export(dloplan.Task.from_dict(limited), plan, tmp_path / "limited.json.csv", rate=100)
    cli = subprocess.run([CLI, "export", limited_file, "--plan", S_PLAN, "--rate", "100", "-o",
                          tmp_path / "limited_cli.csv"], capture_output=True, text=True, check=True)
    assert broken and all("limits.max_speed" in w for w in broken if "speed" in w)
    assert all(w in cli.stderr for w in broken)
    assert (tmp_path / "limited_cli.csv").read_bytes() == (tmp_path / "limited.json.csv").read_bytes()


def test_replan_and_calibrate(tmp_path):
    task = dloplan.Task.load(S_TASK)
    plan = dloplan.Plan.load(S_PLAN)
    observed = json.loads((SOURCE / "examples" / "closed_loop" / "s_shape_after_step_1.json").read_text())
    new_plan, observed_task, flipped = dloplan.replan(task, plan, np.array(observed["positions"]), 1,
                                                      time_limit=60)
    assert new_plan.sequence == [[18], [6]]
    assert observed_task.num_masses == 20
    # The example frame runs from the rope's other end (as the CLI reports for it); listed the
    # other way round it is not flipped, and it is the same rope.
    assert flipped is True
    again_plan, again_task, again_flipped = dloplan.replan(task, plan, np.array(observed["positions"])[::-1].copy(),
                                                           1, time_limit=60)
    assert again_flipped is False
    assert again_plan.sequence == new_plan.sequence
    np.testing.assert_allclose(again_task.initial, observed_task.initial, atol=1e-12)
    assert dloplan.simulate(observed_task, new_plan).positions.shape[1] == 20
    # A replan's budget (a larger step, 12 / 2 iterations for the 2 steps left) unless thorough.
    assert new_plan.stats["replan"]["dt"] == pytest.approx(0.002)
    assert len(new_plan.stats["sequences"][0]["refine"]["iterations"]) <= 6
    thorough_plan, _, _ = dloplan.replan(task, plan, np.array(observed["positions"]), 1, thorough=True,
                                         time_limit=60)
    assert thorough_plan.stats["replan"]["dt"] == pytest.approx(task.dt)
    with pytest.raises(dloplan.InputError, match="^after: "):
        dloplan.replan(task, plan, np.array(observed["positions"]), 3)
    with pytest.raises(dloplan.InputError, match="^observed: "):
        dloplan.replan(task, plan, np.zeros((5, 3)), 1)
    with pytest.raises(dloplan.InputError, match="^observed: has 3 points"):
        dloplan.replan(task, plan, np.array(observed["positions"][:3]), 1)
    with pytest.raises(dloplan.InputError, match="^observed: .* not this rope"):
        dloplan.replan(task, plan, 2.0 * np.array(observed["positions"]), 1)

    fit = dloplan.calibrate(task, [SOURCE / "examples" / "closed_loop" / "s_shape_trial.json"])
    # Both parameters are told apart by the trial, and the fit is the CLI's, number for number.
    assert fit["identifiable"] == {"bending_stiffness": True, "friction": True}
    out = tmp_path / "fit.json"
    subprocess.run([CLI, "calibrate", str(S_TASK), str(SOURCE / "examples" / "closed_loop" / "s_shape_trial.json"),
                    "-o", str(out), "-q"], check=True)
    cli_fit = json.loads(out.read_text())
    assert fit["rod"] == cli_fit["rod"]
    assert fit["identifiable"] == cli_fit["identifiable"]
    with pytest.raises(dloplan.InputError, match='^fit: unknown rod parameter "stiffness"'):
        dloplan.calibrate(task, [SOURCE / "examples" / "closed_loop" / "s_shape_trial.json"], fit=["stiffness"])


# The CLI and the module run the same requests (include/dloplan/app/requests.hpp): a bad value is
# refused by both with the same message, the CLI naming its option where the module names the
# keyword, and the CLI writes nothing.
OBSERVED = SOURCE / "examples" / "closed_loop" / "s_shape_after_step_1.json"
TRIAL = SOURCE / "examples" / "closed_loop" / "s_shape_trial.json"
TOO_BIG_SEED = 2**53 + 1


def observed_points():
    return np.array(json.loads(OBSERVED.read_text())["positions"])


REFUSALS = [
    # command, the CLI's options, the module's call (task, plan), the option, the keyword
    ("plan", ["--threads", "2000"], lambda t, p: dloplan.plan(t, threads=2000), "--threads", "threads"),
    ("plan", ["--time-limit", "0"], lambda t, p: dloplan.plan(t, time_limit=0), "--time-limit", "time_limit"),
    ("plan", ["--seed", str(TOO_BIG_SEED)], lambda t, p: dloplan.plan(t, seed=TOO_BIG_SEED), "--seed", "seed"),
    ("replan", ["--after", "3"], lambda t, p: dloplan.replan(t, p, observed_points(), 3), "--after", "after"),
    ("replan", ["--after", "-1"], lambda t, p: dloplan.replan(t, p, observed_points(), -1), "--after", "after"),
    ("replan", ["--after", "1", "--perturbation-std", "4"],
     lambda t, p: dloplan.replan(t, p, observed_points(), 1, perturbation_std=4), "--perturbation-std",
     "perturbation_std"),
    ("replan", ["--after", "1", "--time-limit", "-1"],
     lambda t, p: dloplan.replan(t, p, observed_points(), 1, time_limit=-1), "--time-limit", "time_limit"),
    ("replan", ["--after", "1", "--threads", "-2"],
     lambda t, p: dloplan.replan(t, p, observed_points(), 1, threads=-2), "--threads", "threads"),
    ("simulate", ["--every", "0"], lambda t, p: dloplan.simulate(t, p, every=0), "--every", "every"),
    ("evaluate", ["--systems", "0"], lambda t, p: dloplan.evaluate(t, p, systems=0), "--systems", "systems"),
    ("evaluate", ["--perturbation-std", "-1"], lambda t, p: dloplan.evaluate(t, p, perturbation_std=-1),
     "--perturbation-std", "perturbation_std"),
    ("evaluate", ["--rest-perturbation-std", "4"],
     lambda t, p: dloplan.evaluate(t, p, rest_perturbation_std=4), "--rest-perturbation-std",
     "rest_perturbation_std"),
    ("evaluate", ["--material-std", "3"], lambda t, p: dloplan.evaluate(t, p, material_std=3), "--material-std",
     "material_std"),
    ("evaluate", ["--placement", "nearest"], lambda t, p: dloplan.evaluate(t, p, placement="nearest"),
     "--placement", "placement"),
    ("evaluate", ["--tolerance", "0"], lambda t, p: dloplan.evaluate(t, p, tolerance=0), "--tolerance",
     "tolerance"),
    ("evaluate", ["--threads", "-1"], lambda t, p: dloplan.evaluate(t, p, threads=-1), "--threads", "threads"),
    ("evaluate", ["--seed", str(TOO_BIG_SEED)], lambda t, p: dloplan.evaluate(t, p, seed=TOO_BIG_SEED), "--seed",
     "seed"),
    ("export", ["--rate", "0"], lambda t, p: dloplan.export(t, p, "unused.csv", rate=0), "--rate", "rate"),
    ("calibrate", ["--fit", "stiffness"], lambda t, p: dloplan.calibrate(t, [TRIAL], fit=["stiffness"]), "--fit",
     "fit"),
    ("calibrate", ["--fit", "friction,friction"],
     lambda t, p: dloplan.calibrate(t, [TRIAL], fit=["friction", "friction"]), "--fit", "fit"),
    ("calibrate", ["--fit", "stretch_damping"], lambda t, p: dloplan.calibrate(t, [TRIAL], fit=["stretch_damping"]),
     "--fit", "fit"),
    ("calibrate", ["--noise", "0"], lambda t, p: dloplan.calibrate(t, [TRIAL], noise=0), "--noise", "noise"),
    ("calibrate", ["--noise", "2"], lambda t, p: dloplan.calibrate(t, [TRIAL], noise=2), "--noise", "noise"),
    ("calibrate", ["--time-limit", "0"], lambda t, p: dloplan.calibrate(t, [TRIAL], time_limit=0), "--time-limit",
     "time_limit"),
]


def cli_refusal(tmp_path, command, options):
    """Runs the CLI command on the S task and its hand plan; returns its one error line."""
    out = tmp_path / ("grippers.csv" if command == "export" else "out.json")
    inputs = {
        "plan": [str(S_TASK)],
        "calibrate": [str(S_TASK), str(TRIAL)],
        "replan": [str(S_TASK), "--plan", str(S_PLAN), "--observed", str(OBSERVED)],
    }.get(command, [str(S_TASK), "--plan", str(S_PLAN)])
    r = subprocess.run([CLI, command, *inputs, "-o", str(out), *options], capture_output=True, text=True)
    assert r.returncode == 2, r.stderr
    assert not out.exists()
    lines = r.stderr.splitlines()
    assert len(lines) == 1, r.stderr
    assert lines[0].startswith("dloplan: error: ")
    return lines[0][len("dloplan: error: "):]


@pytest.mark.parametrize("command, options, call, option, keyword", REFUSALS,
                         ids=[f"{c}{''.join(o)}" for c, o, *_ in REFUSALS])
def test_the_cli_and_the_module_refuse_the_same_values_with_the_same_message(
        tmp_path, command, options, call, option, keyword):
    task = dloplan.Task.load(S_TASK)
    plan = dloplan.Plan.load(S_PLAN)
    cli_line = cli_refusal(tmp_path, command, options)
    with pytest.raises(dloplan.InputError) as error:
        call(task, plan)
    assert error.value.field == keyword
    problem = str(error.value)[len(keyword) + 2:]
    assert str(error.value) == f"{keyword}: {problem}"
    assert cli_line == f"{option}: {problem}"


def test_an_earlier_frame_that_implies_impossible_speeds_is_refused_naming_previous(tmp_path):
    # 1 cm in 0.1 ms is 100 m/s: no rope on a table moves so fast. It used to run and end as
    # "every rollout diverged" (exit 3); now both name "previous" before planning.
    points = observed_points()
    earlier = points + np.array([0.01, 0.0])
    observation = {"positions": points.tolist(), "previous": {"positions": earlier.tolist(), "seconds_before": 1e-4}}
    path = tmp_path / "fast.json"
    path.write_text(json.dumps(observation))
    out = tmp_path / "out.json"
    r = subprocess.run([CLI, "replan", str(S_TASK), "--plan", str(S_PLAN), "--observed", str(path), "--after", "1",
                        "-o", str(out)], capture_output=True, text=True)
    assert r.returncode == 2, r.stderr
    assert not out.exists()
    line = r.stderr.splitlines()[-1]
    prefix = f"dloplan: error: {path}: previous: "
    assert line.startswith(prefix), line
    assert "m/s" in line and "seconds_before" in line
    task = dloplan.Task.load(S_TASK)
    plan = dloplan.Plan.load(S_PLAN)
    with pytest.raises(dloplan.InputError) as error:
        dloplan.replan(task, plan, points, 1, previous=earlier, seconds_before=1e-4)
    assert error.value.field == "previous"
    assert str(error.value) == "previous: " + line[len(prefix):]
    # The same frames a second apart (1 cm/s) are a rope in motion, and the replan runs.
    new_plan, _, _ = dloplan.replan(task, plan, points, 1, previous=earlier, seconds_before=1.0, time_limit=60)
    assert new_plan.stats["replan"]["velocity"] == "from the earlier frame"


# The camera (dloplan.observe): a synthetic top-down frame at 1 mm/px, 480 × 320 px, the table's
# origin at the image's centre and y up; a red rope (0.38 m, the line task's) as a sine on beige.
FRAME_SIZE = (480, 320)
BEIGE = (225, 205, 170)
RED = (200, 30, 30)


def frame_to_table(u, v):
    return 0.001 * u - 0.24, 0.16 - 0.001 * v


def camera_dict():
    w, h = FRAME_SIZE
    corners = [(0, 0), (w - 1, 0), (w - 1, h - 1), (0, h - 1), (w // 2, h // 3)]
    return {"image_size": [w, h],
            "table_points": [{"pixel": [u, v], "table": list(frame_to_table(u, v))} for u, v in corners]}


def sine_rope_pixels(length=0.38, amplitude=0.04, wavelength=0.25, step_px=0.25):
    """Pixel points every `step_px` along y = A sin(2πx/λ) (table, m), `length` long, centred."""
    def curve(span, n):
        x = np.linspace(-span / 2, span / 2, n)
        return x, amplitude * np.sin(2 * np.pi * x / wavelength)

    def arc(span):
        x, y = curve(span, 20001)
        return np.hypot(np.diff(x), np.diff(y)).sum()

    low, high = 0.0, length
    for _ in range(60):  # the span whose arc is `length`
        mid = 0.5 * (low + high)
        low, high = (mid, high) if arc(mid) < length else (low, mid)
    x, y = curve(low, int(length * 1000 / step_px) + 1)
    return np.stack([(x + 0.24) * 1000, (0.16 - y) * 1000], axis=1)


def draw_rope(pixels, width_px=8):
    """An (H, W, 3) uint8 RGB frame: every pixel centre within width/2 of the polyline is RED."""
    w, h = FRAME_SIZE
    image = np.empty((h, w, 3), np.uint8)
    image[:] = BEIGE
    r = width_px / 2
    d = np.arange(-int(r) - 1, int(r) + 2)
    offsets = np.stack(np.meshgrid(d, d), axis=-1).reshape(-1, 2)
    centres = np.rint(pixels).astype(int)[:, None, :] + offsets[None, :, :]
    inside = np.linalg.norm(centres - pixels[:, None, :], axis=2) <= r
    u, v = centres[inside].T
    keep = (u >= 0) & (u < w) & (v >= 0) & (v < h)
    image[v[keep], u[keep]] = RED
    return image


def write_png(path, rgb):
    """8-bit RGB PNG without PIL: rows with filter 0, one zlib stream."""
    import struct
    import zlib

    def chunk(kind, data):
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))

    h, w, _ = rgb.shape
    raw = b"".join(b"\x00" + rgb[row].tobytes() for row in range(h))
    path.write_bytes(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0))
                     + chunk(b"IDAT", zlib.compress(raw)) + chunk(b"IEND", b""))


@pytest.fixture(scope="module")
def rope_frame():
    return draw_rope(sine_rope_pixels())


def cli_observe(tmp_path, image, camera, *extra):
    frame, camera_file, out = tmp_path / "frame.png", tmp_path / "camera.json", tmp_path / "observation.json"
    write_png(frame, image)
    camera_file.write_text(json.dumps(camera))
    subprocess.run([CLI, "observe", frame, "--camera", camera_file, "-o", out, "-q", *extra], check=True)
    return camera_file, json.loads(out.read_text())


def test_observe_matches_the_cli(tmp_path, rope_frame):
    line = SOURCE / "examples" / "line.json"  # a rope of 0.38 m, as drawn
    camera_file, expected = cli_observe(tmp_path, rope_frame, camera_dict(), "--task", line)
    task = dloplan.Task.load(line)
    for camera in (camera_file, str(camera_file), camera_dict()):
        seen = dloplan.observe(rope_frame, camera, task=task)
        assert set(seen) == set(expected)
        for key in ("positions", "pixels"):
            assert seen[key].dtype == np.float64
            assert seen[key].shape == (len(expected[key]), 2)
            np.testing.assert_allclose(seen[key], expected[key], rtol=0, atol=1e-9)
        for key in ("length", "crossings", "end", "occluded", "end_margin", "width_px"):
            assert seen[key] == expected[key], key
    assert expected["end"] == "image" and expected["crossings"] == 0
    assert abs(expected["length"] - 0.38) < 0.02
    # The points lie on the drawn sine (table m; the rope is 8 mm wide).
    drawn = np.array([frame_to_table(u, v) for u, v in sine_rope_pixels(step_px=1)])
    gaps = np.linalg.norm(seen["positions"][:, None, :] - drawn[None, :, :], axis=2).min(axis=1)
    assert gaps.max() < 0.002
    # A view into a larger array (not C-contiguous) is copied and reads the same.
    h, w, _ = rope_frame.shape
    padded = np.zeros((h, w + 7, 3), np.uint8)
    padded[:, 3:w + 3] = rope_frame
    view = padded[:, 3:w + 3]
    assert not view.flags["C_CONTIGUOUS"]
    np.testing.assert_array_equal(dloplan.observe(view, camera_file)["positions"], seen["positions"])


def test_observe_previous_orders_the_ends(rope_frame):
    first = dloplan.observe(rope_frame, camera_dict())
    assert first["end"] == "image"
    previous = first["positions"][::-1]  # a reversed (negative-stride) view
    flipped = dloplan.observe(rope_frame, camera_dict(), previous=previous)
    assert flipped["end"] == "previous" and flipped["end_margin"] > 0.1
    assert np.linalg.norm(flipped["positions"][0] - previous[0]) < 0.005
    np.testing.assert_allclose(flipped["positions"], first["positions"][::-1], atol=2e-6)
    # An observation dict reads as its "positions", as the CLI's --previous file does.
    as_dict = dloplan.observe(rope_frame, camera_dict(), previous={**flipped, "positions": previous.tolist(),
                                                                    "pixels": flipped["pixels"].tolist()})
    np.testing.assert_array_equal(as_dict["positions"], flipped["positions"])


def test_observe_input_errors(tmp_path, rope_frame):
    with pytest.raises(dloplan.InputError,
                       match=r"^image: is 100×80 pixels, the camera file's image_size 480×320$"):
        dloplan.observe(np.zeros((80, 100, 3), np.uint8), camera_dict())
    blank = np.empty_like(rope_frame)
    blank[:] = BEIGE
    with pytest.raises(dloplan.InputError, match="no rope found") as error:
        dloplan.observe(blank, camera_dict())
    assert error.value.field == "image"
    assert "\n" not in str(error.value)
    # The same one-line message as the CLI's (which names the image file instead of "image").
    frame, camera_file = tmp_path / "blank.png", tmp_path / "camera.json"
    write_png(frame, blank)
    camera_file.write_text(json.dumps(camera_dict()))
    cli = subprocess.run([CLI, "observe", frame, "--camera", camera_file, "-o", tmp_path / "o.json"],
                         capture_output=True, text=True)
    assert cli.returncode != 0 and str(error.value).removeprefix("image: ") in cli.stderr
    with pytest.raises(dloplan.InputError, match=r"^image: must be an \(H, W, 3\) uint8 RGB array"):
        dloplan.observe(rope_frame.astype(np.float32), camera_dict())
    with pytest.raises(dloplan.InputError, match=r"^image: must be "):
        dloplan.observe(rope_frame[:, :, :2], camera_dict())
    with pytest.raises(dloplan.InputError, match=r"^depth: must be an \(H, W\) uint16 array"):
        dloplan.observe(rope_frame, camera_dict(), depth=np.zeros((320, 480), np.int32))
    with pytest.raises(dloplan.InputError, match=r"^depth: is 10×10 pixels"):
        dloplan.observe(rope_frame, camera_dict(), depth=np.zeros((10, 10), np.uint16))
    with pytest.raises(dloplan.InputError, match="^table_points: has 2 points"):
        dloplan.observe(rope_frame, {**camera_dict(), "table_points": camera_dict()["table_points"][:2]})
    missing = tmp_path / "missing.json"
    with pytest.raises(dloplan.InputError, match=str(missing)):
        dloplan.observe(rope_frame, missing)
    with pytest.raises(dloplan.InputError, match="^camera: "):
        dloplan.observe(rope_frame, 3)
    with pytest.raises(dloplan.InputError, match="^previous: "):
        dloplan.observe(rope_frame, camera_dict(), previous=np.zeros((4, 3)))
    with pytest.raises(dloplan.InputError, match="^previous: has zero length"):
        dloplan.observe(rope_frame, camera_dict(), previous=np.zeros((4, 2)))
    with pytest.raises(dloplan.InputError, match="^previous: "):
        dloplan.observe(rope_frame, camera_dict(), previous={"points": []})
    with pytest.raises(dloplan.InputError, match="^spacing: "):
        dloplan.observe(rope_frame, camera_dict(), spacing=0)
    # The task of another rope (0.14 m): the length seen is more than 10 % off.
    short = dloplan.Task.from_dict({"rod": {"num_masses": 8}, "initial": [[0, 0], [0.14, 0]],
                                    "target": [[0, 0.01], [0.14, 0.01]], "grasps": {"points": [0, 6]}})
    with pytest.raises(dloplan.InputError, match=r"^image: the rope seen is .* more than 10 % off"):
        dloplan.observe(rope_frame, camera_dict(), task=short)
