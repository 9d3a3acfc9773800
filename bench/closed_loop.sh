#!/usr/bin/env bash
# The closed-loop study (docs/closed_loop.md): the S and pretzel plans run open loop and with a
# replan after every grasp step (and also before the first: "first") on 16 "real" ropes the
# planner does not know (shape, α and μ off, twice the masses), observed with 1 mm of noise;
# also with α and μ first calibrated from three exploratory drags. Writes build/closed_loop_s_shape.html: the S plan on real rope 3,
# replanned after every step and open loop, with the camera's observations. About 25 minutes on
# two cores. With the perception library (-DDLOPLAN_PERCEPTION=ON, the default) every mode that
# observes also runs from rendered camera frames: "--tasks s_shape --modes first,first_images" compares
# the loop from 1 mm-noise polylines with the loop from images on the same real ropes.
# Usage: bench/closed_loop.sh [options of dloplan_bench_closed_loop, e.g. --ropes 8 --modes open,replan]
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
"$root/scripts/build.sh" >/dev/null
"$root/build/bench/dloplan_bench_closed_loop" --tasks s_shape,pretzel --modes open,replan,first,velocity,calibrated \
  --animate "$root/build/closed_loop_s_shape.html" --animate-rope 3 "$@"
