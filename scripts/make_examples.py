#!/usr/bin/env python3
"""Generate the bundled example task files in examples/ and their SVG previews.

Usage:  python3 scripts/make_examples.py [--out DIR]

Deterministic, standard library only.  Every rope has 20 masses 0.02 m apart
(arc length 0.38 m).  Each shape is built from its tangent angle theta(s): edge i
(between masses i and i+1) has exactly the rest length 0.02 m and the direction
theta((i + 0.5) * 0.02), so initial and target polylines are evenly spaced by arc
length and have the rope's length by construction.  Coordinates are rounded to
6 decimals.  The examples reproduce the tasks of the paper "Robust Manipulation of
Deformable Linear Objects" (Figs. 3, 4, 6); the figures are not available to us as
data, so the shapes are our own renditions of them (see examples/README.md).
"""

import argparse
import json
import math
import os
import sys

N = 20              # masses
SEG = 0.02          # rest length, m
L = SEG * (N - 1)   # arc length, 0.38 m
DEG = math.pi / 180.0


# ----------------------------------------------------------------------------------------
# Geometry helpers
# ----------------------------------------------------------------------------------------

def from_angles(angles, start=(0.0, 0.0)):
    """Polyline of len(angles) + 1 points with edges of length SEG in the given directions."""
    x, y = start
    pts = [(x, y)]
    for a in angles:
        x += SEG * math.cos(a)
        y += SEG * math.sin(a)
        pts.append((x, y))
    return pts


def from_theta(theta):
    """Polyline whose edge i points along theta(s) at the edge's midpoint s = (i + 1/2) SEG."""
    return from_angles([theta((i + 0.5) * SEG) for i in range(N - 1)])


def from_curvature(kappa, theta0, total_turn=None, samples=4000):
    """Integrate a curvature profile kappa(s) (any scale) into a polyline.

    If total_turn is given, kappa is rescaled so that its integral over [0, L] is total_turn.
    theta0 is the tangent angle at s = 0.
    """
    h = L / samples
    ks = [kappa(j * h) for j in range(samples + 1)]
    cum = [0.0]
    for j in range(samples):
        cum.append(cum[-1] + 0.5 * h * (ks[j] + ks[j + 1]))
    scale = 1.0 if total_turn is None else total_turn / cum[-1]

    def theta(s):
        u = s / h
        j = min(int(u), samples - 1)
        f = u - j
        return theta0 + scale * ((1.0 - f) * cum[j] + f * cum[j + 1])

    return from_theta(theta)


def transform(pts, rotate=0.0, center=(0.0, 0.0), about="centroid"):
    """Rotate the polyline about its reference point, then move that point to `center`.

    about: "centroid" (mean of the points), "bbox" (centre of the bounding box) or
    "middle" (midpoint of the middle edge, i.e. arc-length midpoint for even N).
    """
    if about == "centroid":
        cx = sum(p[0] for p in pts) / len(pts)
        cy = sum(p[1] for p in pts) / len(pts)
    elif about == "bbox":
        cx = 0.5 * (min(p[0] for p in pts) + max(p[0] for p in pts))
        cy = 0.5 * (min(p[1] for p in pts) + max(p[1] for p in pts))
    elif about == "middle":
        m = len(pts) // 2
        cx = 0.5 * (pts[m - 1][0] + pts[m][0])
        cy = 0.5 * (pts[m - 1][1] + pts[m][1])
    else:
        raise ValueError(about)
    c, s = math.cos(rotate), math.sin(rotate)
    out = []
    for x, y in pts:
        dx, dy = x - cx, y - cy
        out.append((center[0] + c * dx - s * dy, center[1] + s * dx + c * dy))
    return out


def straight(center=(0.0, 0.0), angle=0.0):
    return transform(from_angles([angle] * (N - 1)), center=center, about="middle")


def arc_length(pts):
    return sum(math.dist(pts[i], pts[i + 1]) for i in range(len(pts) - 1))


def seg_lengths(pts):
    return [math.dist(pts[i], pts[i + 1]) for i in range(len(pts) - 1)]


def rnd(v):
    r = round(v, 6)
    return 0.0 if r == 0.0 else r  # no "-0.0" in the files


def segments_cross(p1, p2, p3, p4):
    def orient(a, b, c):
        return (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
    d1, d2 = orient(p3, p4, p1), orient(p3, p4, p2)
    d3, d4 = orient(p1, p2, p3), orient(p1, p2, p4)
    return d1 * d2 < 0 and d3 * d4 < 0


def self_crossings(pts):
    out = []
    for i in range(len(pts) - 1):
        for j in range(i + 2, len(pts) - 1):
            if segments_cross(pts[i], pts[i + 1], pts[j], pts[j + 1]):
                out.append((i, j))
    return out


def smooth_bump(u, c, w):
    """Smooth compact bump of half-width w centred at c (cos^2 window), 1 at c."""
    t = (u - c) / w
    return math.cos(0.5 * math.pi * t) ** 2 if abs(t) < 1.0 else 0.0


# ----------------------------------------------------------------------------------------
# The examples
# ----------------------------------------------------------------------------------------

def ex_line():
    # Initial: circular arc turning 120 deg (a shallow U, sagitta ~9 cm), opening upwards,
    # symmetric about the y axis.  Target: straight line on the x axis, x in [-0.19, 0.19].
    # Mass i mirrors mass 19 - i in both, so the task is symmetric about the line's
    # perpendicular bisector (the y axis), like the paper's "perfectly symmetric" line.
    turn = 120 * DEG
    initial = from_theta(lambda s: turn * (s / L - 0.5))
    # centroid at the origin; the shape is mirror symmetric, so its axis is x = 0
    initial = transform(initial, center=(0.0, 0.0), about="centroid")
    target = [(-L / 2 + SEG * i, 0.0) for i in range(N)]
    return {
        "description": "Paper Fig. 3 / Table II 'line' robustness task: drag a rope lying "
                       "in a shallow U-shaped arc into a straight line. The task is perfectly "
                       "symmetric about the line's perpendicular bisector (mass i mirrors "
                       "mass 19 - i); the perturbed systems of the robust ensemble break "
                       "it.",
        "rod": {"bending_stiffness": 1.4e-4, "friction": 0.5},
        "initial": initial,
        "target": target,
    }


def ex_curve():
    # Initial: nearly straight rope (20 deg total turn, sagging slightly), tilted by -8 deg.
    # Target: circular arc turning 135 deg (radius ~16 cm), bulging upwards, shifted right.
    initial = from_theta(lambda s: 20 * DEG * (s / L - 0.5))
    initial = transform(initial, rotate=-8 * DEG, center=(0.0, -0.04))
    target = from_theta(lambda s: -135 * DEG * (s / L - 0.5))
    target = transform(target, center=(0.02, 0.03))
    return {
        "description": "Paper Fig. 3 / Table II 'curve' robustness task: bend a nearly "
                       "straight rope into a smooth 135-degree circular arc.",
        "rod": {"bending_stiffness": 2e-4, "friction": 0.2},
        "initial": initial,
        "target": target,
    }


def ex_s_shape():
    # Target: letter S, two lobes of opposite curvature (each turning 200 deg) joined by a
    # smooth inflection at mid-length; point-symmetric (kappa(L - s) = -kappa(s)).
    # Traversed from the bottom-left end (mass 0) to the top-right end (mass 19).
    # Curvature kappa(s) = c * tanh((L/2 - s) / w): + (counter-clockwise) in the first
    # half, - in the second, with a smooth inflection of half-width ~w at mid-length.
    w = 0.025                          # m
    lobe = 200 * DEG                   # turning of each lobe
    mid_dir = 150 * DEG                # the middle stroke runs from lower right to upper left
    c = lobe / (w * math.log(math.cosh(L / 2 / w)))   # so that each half turns by `lobe`
    theta0 = mid_dir - lobe

    def theta(s):   # theta0 + integral of kappa from 0 to s, in closed form
        return theta0 + c * w * (math.log(math.cosh(L / 2 / w))
                                 - math.log(math.cosh((L / 2 - s) / w)))

    target = transform(from_theta(theta), center=(0.0, 0.0), about="bbox")
    initial = straight()
    return {
        "description": "Paper Fig. 4 (top) grasp-sequence search: drag a straight pearl band "
                       "into a letter S of the same length with 3 grasps chosen among 4 "
                       "grasp points.",
        "rod": {"bending_stiffness": 1e-5, "friction": 0.3},
        "initial": initial,
        "target": target,
    }


def ex_pretzel():
    # Target: a pretzel outline, mirror symmetric about the vertical axis
    # (kappa(L - s) = kappa(s)), turning clockwise throughout.  Mass 0 lies at the lower
    # left inside the loop; the rope heads up-right through the centre (where it crosses
    # itself), round the right lobe, along the belly at the bottom (the rope's middle), up
    # round the left lobe and down-right through the centre again to end at the lower
    # right: the ends rest on the belly as on a baked pretzel.  Total turning: 360 deg plus
    # twice the legs' inclination.
    # Curvature: two lobe bumps plus a flatter belly bump, scaled to the total turning.  The
    # numbers were picked (by a small sweep) so that the legs cross once, near the centre
    # (edges 2 and 16), the ends stop ~7 mm short of the belly and no joint bends > 46 deg.
    theta0 = 55 * DEG                     # direction of the first leg, up-right
    total = -(2 * math.pi + 2 * theta0)  # clockwise; the last leg leaves down-right

    def kappa(s):
        u = s / L
        return (smooth_bump(u, 0.24, 0.2) + smooth_bump(u, 0.76, 0.2)
                + 0.6 * smooth_bump(u, 0.5, 0.2))

    target = from_curvature(kappa, theta0, total_turn=total)
    target = transform(target, center=(0.0, 0.0), about="bbox")
    initial = straight()
    return {
        "description": "Paper Fig. 4 (bottom) grasp-sequence search: drag a straight cotton "
                       "rope into a pretzel (a two-lobed loop whose ends cross). The model "
                       "has no self-collision, so the target polyline crosses itself.",
        "rod": {"bending_stiffness": 1e-6, "friction": 0.5},
        "initial": initial,
        "target": target,
    }


def ex_rubber_rope():
    # Target: symmetric bow (buckling-mode-1 like), theta(s) = A cos(pi s / L), A = 50 deg.
    # The ends come ~3.5 cm closer each (chord 0.38 -> ~0.31 m), apex ~8 cm up: the grippers
    # must compress the rope and rotate its ends outwards.
    amp = 50 * DEG
    target = from_theta(lambda s: amp * math.cos(math.pi * s / L))
    # place the chord (ends) symmetric about x = 0 on y = 0
    x0 = -0.5 * (target[-1][0] - target[0][0])
    target = [(x - target[0][0] + x0, y - target[0][1]) for x, y in target]
    initial = straight()
    return {
        "description": "Paper Fig. 6 stiff materials, thick rubber rope: both ends grasped "
                       "in one bimanual step push the straight rope into a symmetric arch, "
                       "which needs compression (the ends move closer together). 16 optimized systems: "
                       "compressed in both hands a stiff rope buckles up or down, and 8 copies may "
                       "all go one way (docs/robustness.md, \"Shape and rest shape\").",
        "rod": {"bending_stiffness": 1e-2, "friction": 0.5},
        "grasps": {"points": [0, 18], "sequences": [[[0, 18]]], "duration": 2.0},
        "robust": {"systems": 16},
        "initial": initial,
        "target": target,
    }


def ex_steel_wire():
    # Target: asymmetric bend, theta(s) = A cos(pi s / L) + B cos(2 pi s / L) (buckling
    # modes 1 and 2 mixed): the hump leans towards the right end.  Ends come ~6 cm closer
    # together overall and the right end turns by ~80 deg.
    a, b = 45 * DEG, -35 * DEG
    target = from_theta(lambda s: a * math.cos(math.pi * s / L) + b * math.cos(2 * math.pi * s / L))
    x0 = -0.5 * (target[-1][0] - target[0][0])
    target = [(x - target[0][0] + x0, y - target[0][1]) for x, y in target]
    initial = straight()
    return {
        "description": "Paper Fig. 6 stiff materials, steel wire: both ends grasped in one "
                       "bimanual step compress the straight wire into an asymmetric bend, "
                       "which needs compression (the ends move closer together). 16 optimized systems: "
                       "compressed in both hands a stiff rope buckles up or down, and 8 copies may "
                       "all go one way (docs/robustness.md, \"Shape and rest shape\").",
        "rod": {"bending_stiffness": 1.2e-2, "friction": 0.5},
        "grasps": {"points": [0, 18], "sequences": [[[0, 18]]], "duration": 2.0},
        "robust": {"systems": 16},
        "initial": initial,
        "target": target,
    }


def ex_c_shape():
    # Not from the paper: a held-out target of our own for the robustness study.  Target:
    # the letter C, a circular arc turning 270 deg (radius ~8 cm) opening to the right.
    # Initial: the straight band, tilted 20 deg.
    turn = 270 * DEG
    target = from_theta(lambda s: -90 * DEG - turn * (s / L - 0.5) + 180 * DEG)
    target = transform(target, center=(0.0, 0.0), about="bbox")
    initial = straight(angle=20 * DEG)
    return {
        "description": "Held-out shape of our own (not in the paper): drag a straight pearl band "
                       "into a letter C, an arc turning 270 degrees.",
        "rod": {"bending_stiffness": 1e-5, "friction": 0.3},
        "initial": initial,
        "target": target,
    }


def ex_u_shape():
    # Not from the paper: a held-out target of our own for the robustness study.  Target: a
    # U (hairpin) whose two legs, 9 cm long and 8 cm apart, are joined by a semicircle at
    # the bottom.  Initial: a gently curved rope (40 deg total turn) lying across the table.
    r = 0.04
    leg = (L - math.pi * r) / 2

    def theta(s):
        if s < leg:
            return -90 * DEG
        if s < leg + math.pi * r:
            return -90 * DEG + (s - leg) / r
        return 90 * DEG

    target = transform(from_theta(theta), center=(0.0, 0.0), about="bbox")
    initial = from_theta(lambda s: 40 * DEG * (s / L - 0.5))
    initial = transform(initial, rotate=10 * DEG, center=(0.0, 0.02))
    return {
        "description": "Held-out shape of our own (not in the paper): bend a gently curved "
                       "rope into a U, two parallel legs joined by a semicircle.",
        "rod": {"bending_stiffness": 1.4e-4, "friction": 0.5},
        "initial": initial,
        "target": target,
    }


def ex_yumi_s_shape():
    # The S task as a dual-arm robot like the paper's ABB YuMi (IRB 14000) would run it.
    # Public numbers (ABB's product specification): 0.559 m reach per arm, 1.5 m/s TCP speed,
    # 11 m/s^2 TCP acceleration (so every grasp step runs from rest to rest, docs/limits.md),
    # 400 deg/s on the wrist's last axis; shoulders 0.145 m apart, 0.415 m above the table. At the table's height, with a gripper 0.14 m long pointing down,
    # that leaves sqrt(0.559^2 - 0.275^2) = 0.48 m of horizontal reach. Next to a person the
    # cell runs at ISO 10218-1's reduced speed, 0.25 m/s, which is the speed that binds. The
    # robot stands 0.17 m left of the rope's middle, 0.30 m behind it, facing it (-y): the
    # rope's right end (mass 19) lies beyond the right arm's reach, so the left arm must take it.
    task = ex_s_shape()
    cx, cy = -0.17, 0.30
    half, forward = 0.0725, 0.054
    deg = math.pi / 180.0
    task["description"] = ("The S task on a dual-arm robot like the paper's ABB YuMi (public "
                           "specifications): each arm's reach on the table, the table as the "
                           "workspace, ISO 10218-1's reduced speed of 0.25 m/s, the TCP's "
                           "11 m/s^2 (every grasp step from rest to rest); the rope's right "
                           "end lies out of the right arm's reach (docs/limits.md).")
    task["limits"] = {
        "workspace": [[-0.45, -0.25], [0.35, 0.30]],
        "max_speed": 0.25,
        "max_angular_speed": round(400 * deg, 4),
        "max_acceleration": 11.0,
        "arms": [
            {"name": "left", "base": [rnd(cx + half), rnd(cy - forward)], "min_reach": 0.15,
             "max_reach": 0.48, "sector": [round(-140 * deg, 4), round(10 * deg, 4)]},
            {"name": "right", "base": [rnd(cx - half), rnd(cy - forward)], "min_reach": 0.15,
             "max_reach": 0.48, "sector": [round(170 * deg, 4), round(320 * deg, 4)]},
        ],
    }
    # The reduced speed leaves 1 s steps 15 mm short; the planner chooses the durations
    # (docs/limits.md, "Durations as a decision").
    task.setdefault("grasps", {})["duration"] = {"min": 1.0, "max": 3.0}
    return task


EXAMPLES = [
    ("line", ex_line),
    ("curve", ex_curve),
    ("s_shape", ex_s_shape),
    ("pretzel", ex_pretzel),
    ("rubber_rope", ex_rubber_rope),
    ("steel_wire", ex_steel_wire),
    ("c_shape", ex_c_shape),
    ("u_shape", ex_u_shape),
    ("yumi_s_shape", ex_yumi_s_shape),
]


# ----------------------------------------------------------------------------------------
# Output
# ----------------------------------------------------------------------------------------

def to_json(obj, indent=0):
    """Pretty JSON, 2-space indent; short lists of scalars/lists stay on one line."""
    pad = "  " * indent
    inner = "  " * (indent + 1)
    if isinstance(obj, dict):
        if not obj:
            return "{}"
        items = [f"{inner}{json.dumps(k)}: {to_json(v, indent + 1)}" for k, v in obj.items()]
        return "{\n" + ",\n".join(items) + "\n" + pad + "}"
    if isinstance(obj, (list, tuple)):
        flat = json.dumps(obj, separators=(", ", ": "))
        if "{" not in flat and len(flat) <= 60:
            return flat
        items = [inner + to_json(v, indent + 1) for v in obj]
        return "[\n" + ",\n".join(items) + "\n" + pad + "]"
    return json.dumps(obj)


def svg_preview(name, initial, target):
    """1 px = 1 mm, y up; initial solid grey, target dashed blue, 10 cm scale bar."""
    mm = 1000.0
    xs = [p[0] * mm for p in initial + target]
    ys = [-p[1] * mm for p in initial + target]
    margin = 30.0
    x0, x1 = min(xs) - margin, max(xs) + margin
    y0, y1 = min(ys) - margin - 10.0, max(ys) + margin + 30.0   # room for title / scale bar
    w, h = x1 - x0, y1 - y0

    def path(pts):
        return " ".join(f"{p[0] * mm:.2f},{-p[1] * mm:.2f}" for p in pts)

    def dots(pts, color):
        return "".join(f'<circle cx="{p[0] * mm:.2f}" cy="{-p[1] * mm:.2f}" r="2" fill="{color}"/>'
                       for p in pts)

    sb_x, sb_y = x0 + 15.0, y1 - 15.0
    parts = [
        f'<svg xmlns="http://www.w3.org/2000/svg" width="{w:.0f}" height="{h:.0f}" '
        f'viewBox="{x0:.2f} {y0:.2f} {w:.2f} {h:.2f}">',
        f'<rect x="{x0:.2f}" y="{y0:.2f}" width="{w:.2f}" height="{h:.2f}" fill="white"/>',
        f'<text x="{x0 + 10:.2f}" y="{y0 + 18:.2f}" font-family="sans-serif" font-size="13">'
        f'{name}: initial (grey), target (dashed blue); o = mass 0</text>',
        f'<polyline points="{path(initial)}" fill="none" stroke="#888" stroke-width="3" '
        f'stroke-linejoin="round"/>',
        dots(initial, "#555"),
        f'<polyline points="{path(target)}" fill="none" stroke="#1f5fd0" stroke-width="2" '
        f'stroke-dasharray="6,4" stroke-linejoin="round"/>',
        dots(target, "#1f5fd0"),
        # mark mass 0 of both shapes with an open ring
        f'<circle cx="{initial[0][0] * mm:.2f}" cy="{-initial[0][1] * mm:.2f}" r="6" '
        f'fill="none" stroke="#555" stroke-width="1.5"/>',
        f'<circle cx="{target[0][0] * mm:.2f}" cy="{-target[0][1] * mm:.2f}" r="6" '
        f'fill="none" stroke="#1f5fd0" stroke-width="1.5"/>',
        f'<line x1="{sb_x:.2f}" y1="{sb_y:.2f}" x2="{sb_x + 100:.2f}" y2="{sb_y:.2f}" '
        f'stroke="black" stroke-width="3"/>',
        f'<text x="{sb_x + 108:.2f}" y="{sb_y + 5:.2f}" font-family="sans-serif" '
        f'font-size="13">10 cm</text>',
        "</svg>",
    ]
    return "\n".join(parts) + "\n"


def write_atomic(path, text):
    tmp = path + ".tmp"
    with open(tmp, "w", encoding="utf-8") as f:
        f.write(text)
    os.replace(tmp, path)


def main():
    here = os.path.dirname(os.path.abspath(__file__))
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=os.path.join(here, "..", "examples"),
                    help="output folder (default: examples/ of the repository)")
    args = ap.parse_args()
    out = os.path.normpath(args.out)
    os.makedirs(os.path.join(out, "previews"), exist_ok=True)

    ok = True
    print(f"{'example':12s} {'L_init':>9s} {'L_target':>9s} {'err %':>7s} "
          f"{'seg min..max (m)':>19s} {'max disp':>9s} {'chord i/t':>13s} crossings")
    for name, make in EXAMPLES:
        task = make()
        for key in ("initial", "target"):
            task[key] = [[rnd(x), rnd(y)] for x, y in task[key]]
        ini = [tuple(p) for p in task["initial"]]
        tgt = [tuple(p) for p in task["target"]]
        assert len(ini) == N and len(tgt) == N, name
        li, lt = arc_length(ini), arc_length(tgt)
        err = 100.0 * abs(lt - L) / L
        segs = seg_lengths(ini) + seg_lengths(tgt)
        disp = max(math.dist(a, b) for a, b in zip(ini, tgt))
        chord_i, chord_t = math.dist(ini[0], ini[-1]), math.dist(tgt[0], tgt[-1])
        allx = [p[0] for p in ini + tgt]
        ally = [p[1] for p in ini + tgt]
        inside = max(map(abs, allx)) <= 0.25 and max(map(abs, ally)) <= 0.25
        if err > 0.5 or abs(li - L) / L > 0.005 or not inside:
            ok = False
        print(f"{name:12s} {li:9.6f} {lt:9.6f} {err:7.4f} {min(segs):9.6f}..{max(segs):.6f} "
              f"{disp:9.4f} {chord_i:6.3f}/{chord_t:6.3f} {self_crossings(tgt)}"
              + ("" if inside else "  OUTSIDE 0.5 m workspace"))
        write_atomic(os.path.join(out, name + ".json"), to_json(task) + "\n")
        write_atomic(os.path.join(out, "previews", name + ".svg"), svg_preview(name, ini, tgt))
    if not ok:
        print("error: an example violates the length or workspace checks", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
