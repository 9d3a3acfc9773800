"""dloplan: robust grasp-sequence planning for deformable linear objects.

Plans how a robot grasps and drags a rope, cable or band lying on a table into a goal shape,
so that the plan still holds when the real rope starts a little differently from the model.
See docs/python.md; the CLI (`dloplan --help`) does the same from files.

    import dloplan
    task = dloplan.Task.load("examples/s_shape.json")
    plan = dloplan.plan(task, seed=1)
    trajectory = dloplan.simulate(task, plan)
    trajectory.positions  # (frames, masses, 2) numpy array
"""

from ._core import (  # noqa: F401
    InputError,
    Plan,
    Task,
    Trajectory,
    __version__,
    calibrate,
    evaluate,
    export,
    observe,
    plan,
    render,
    replan,
    simulate,
)

__all__ = [
    "InputError",
    "Plan",
    "Task",
    "Trajectory",
    "calibrate",
    "evaluate",
    "export",
    "observe",
    "plan",
    "render",
    "replan",
    "simulate",
]
