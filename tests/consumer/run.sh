#!/usr/bin/env bash
# Installs the build into a fresh prefix, builds tests/consumer against it with the build's own
# compiler and flags (so a sanitizer build links), runs it on the bundled S task and its
# hand-written plan, and checks its answer against `dloplan simulate` of the installed CLI.
# Usage: run.sh BUILD_DIR SOURCE_DIR WORK_DIR CXX CXX_FLAGS LINKER_FLAGS BUILD_TYPE
set -euo pipefail
build="$1" source="$2" work="$3" cxx="$4" cxx_flags="$5" linker_flags="$6" build_type="$7"
rm -rf "$work"
mkdir -p "$work"
cmake --install "$build" --prefix "$work/prefix" >/dev/null
cmake -S "$source/tests/consumer" -B "$work/build" -DCMAKE_PREFIX_PATH="$work/prefix" \
  -DCMAKE_CXX_COMPILER="$cxx" -DCMAKE_CXX_FLAGS="$cxx_flags" -DCMAKE_EXE_LINKER_FLAGS="$linker_flags" \
  -DCMAKE_BUILD_TYPE="$build_type" >/dev/null
cmake --build "$work/build" >/dev/null
task="$source/examples/s_shape.json"
plan="$source/examples/plans/s_shape_hand.json"
out="$("$work/build/consumer" "$task" "$plan" "$work/s_shape_hand.html")"
echo "$out"
test -s "$work/s_shape_hand.html"
# The installed CLI rolls out the same plan: the same final shape.
"$work/prefix/bin/dloplan" simulate "$task" --plan "$plan" -o "$work/trajectory.json" -q
python3 - "$work/trajectory.json" "$out" <<'PY'
import json, sys
final = json.load(open(sys.argv[1]))["positions"][-1][0]
line = [l for l in sys.argv[2].splitlines() if l.startswith("final mass 0:")][0]
x, y = map(float, line.split(":")[1].split())
assert abs(x - final[0]) < 1e-12 and abs(y - final[1]) < 1e-12, (x, y, final)
print(f"installed CLI agrees: mass 0 ends at {final}")
PY
