#!/usr/bin/env bash
# The plan under mpirun equals the plan of one process (docs/scaling.md): the same task planned
# with --reproducible by one process on 2 threads, by 2 processes on 1 thread each and by 3
# (more processes than some stages have systems) must be byte-identical; without the flag the
# plan says how many processes made it; and --time-limit stops every process together.
# Usage: run.sh DLOPLAN MPIEXEC TASK WORK_DIR
set -euo pipefail
cli="$1"; mpiexec="$2"; task="$3"; work="$4"
rm -rf "$work"; mkdir -p "$work"; cd "$work"
# CI runs as root, which OpenMPI refuses unless told (it asks even for --version).
if [ "$(id -u)" -eq 0 ]; then export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1; fi
launch=("$mpiexec")
# The test machine has 2 cores, fewer than 3 processes: OpenMPI needs to be told.
if "$mpiexec" --version 2>&1 | grep -q "Open MPI\|OpenRTE"; then launch+=(--oversubscribe); fi
fail() { echo "mpi test: $*" >&2; exit 1; }

"$cli" plan "$task" -o one.json --reproducible --threads 2 -q
"${launch[@]}" -n 2 "$cli" plan "$task" -o two.json --reproducible --threads 1 -q
cmp one.json two.json || fail "2 processes planned another plan than 1"
"${launch[@]}" -n 3 "$cli" plan "$task" -o three.json --reproducible --threads 1 -q
cmp one.json three.json || fail "3 processes planned another plan than 1"

"${launch[@]}" -n 2 "$cli" plan "$task" -o stats.json --threads 1 -q
field() { python3 -c "import json, sys; print(json.dumps(json.load(open(sys.argv[1]))$2))" "$1"; }
[ "$(field stats.json '["stats"]["processes"]')" = 2 ] || fail "stats.processes is not 2 under mpirun -n 2"
"$cli" plan "$task" -o stats1.json --threads 1 -q
[ "$(field stats1.json '["stats"]["processes"]')" = 1 ] || fail "stats.processes is not 1 without mpirun"

# A long search stopped by the time limit: every process stops, the first writes an
# incomplete plan, and the exit code is 0 as for one process.
python3 - "$task" long.json <<'PY'
import json, sys
task = json.load(open(sys.argv[1]))
task["mppi"] = {"iterations": 1000, "samples": 64}
json.dump(task, open(sys.argv[2], "w"))
PY
start=$SECONDS
"${launch[@]}" -n 2 "$cli" plan long.json -o limited.json --threads 1 -q --time-limit 2
elapsed=$((SECONDS - start))
[ "$(field limited.json '["complete"]')" = false ] || fail "the time-limited plan is not marked incomplete"
[ "$elapsed" -lt 20 ] || fail "the time-limited plan took $elapsed s"

# The beam search (issue 16): its prefix stages split over the processes like the sequences.
python3 - "$task" beam.json <<'PY'
import json, sys
task = json.load(open(sys.argv[1]))
task["grasps"].update({"search": "beam", "beam_width": 2, "beam_iterations": 2})
json.dump(task, open(sys.argv[2], "w"))
PY
"$cli" plan beam.json -o beam_one.json --reproducible --threads 2 -q
"${launch[@]}" -n 2 "$cli" plan beam.json -o beam_two.json --reproducible --threads 1 -q
cmp beam_one.json beam_two.json || fail "2 processes planned another beam-search plan than 1"
"${launch[@]}" -n 3 "$cli" plan beam.json -o beam_three.json --reproducible --threads 1 -q
cmp beam_one.json beam_three.json || fail "3 processes planned another beam-search plan than 1"
# Durations as a decision (issue 28): the trial of each duration level splits over the
# processes as the sequences do, exhaustive and beam.
python3 - "$task" range.json range_beam.json <<'PY'
import json, sys
task = json.load(open(sys.argv[1]))
d = task.get("grasps", {}).get("duration", 1.0)
task["grasps"]["duration"] = {"min": d, "max": 2 * d, "levels": 2}
json.dump(task, open(sys.argv[2], "w"))
task["grasps"].update({"search": "beam", "beam_width": 2, "beam_iterations": 2})
json.dump(task, open(sys.argv[3], "w"))
PY
for t in range range_beam; do
  "$cli" plan $t.json -o ${t}_one.json --reproducible --threads 2 -q
  "${launch[@]}" -n 2 "$cli" plan $t.json -o ${t}_two.json --reproducible --threads 1 -q
  cmp ${t}_one.json ${t}_two.json || fail "2 processes planned another plan than 1 ($t.json)"
  "${launch[@]}" -n 3 "$cli" plan $t.json -o ${t}_three.json --reproducible --threads 1 -q
  cmp ${t}_one.json ${t}_three.json || fail "3 processes planned another plan than 1 ($t.json)"
done
python3 -c "import json, sys; s = json.load(open(sys.argv[1]))['stats']['sequences']; sys.exit(0 if all('durations' in e for e in s) else 1)" range_one.json \
  || fail "a plan of a duration range does not record each sequence's durations"
echo "mpi test: 1, 2 and 3 processes agree (exhaustive, beam, and both with a duration range); time limit stopped both processes after $elapsed s"
