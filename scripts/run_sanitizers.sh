#!/usr/bin/env bash
# Builds the library, the CLI and the tests with AddressSanitizer + UndefinedBehaviorSanitizer
# (gcc, -O1) into build-asan/ and runs the whole test suite there (not the Python module: an
# instrumented extension does not load into an uninstrumented python), LeakSanitizer on. Fails on
# any failing test and on any sanitizer report, also one from a CLI run whose exit code a test
# expected to be non-zero: reports go to files under build-asan/sanitizer-reports/.
# Extra arguments go to cmake's configure step.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="$root/build-asan"
"$root/scripts/setup.sh"

start=$SECONDS
flags="-fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer"
# -O1: -O0 makes the planner tests crawl under ASan; NDEBUG stays off so Eigen checks indices too.
# No -Werror here: gcc's warnings change under the sanitizers' instrumentation; the normal build
# has -Werror. Without MPI: OpenMPI keeps its allocations from MPI_Init to exit, which LSan
# reports as leaks of the library, not ours; the code that splits the work is the same in the
# normal build, where the mpirun test compares its plans with one process's bit for bit.
cmake -S "$root" -B "$build" -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g" -DCMAKE_CXX_FLAGS="$flags" \
  -DCMAKE_EXE_LINKER_FLAGS="-fsanitize=address,undefined" \
  -DDLOPLAN_BUILD_BENCHMARKS=OFF -DDLOPLAN_PYTHON=OFF -DDLOPLAN_WERROR=OFF -DDLOPLAN_MPI=OFF "$@" >/dev/null
cmake --build "$build" -j "$(nproc)"
built=$SECONDS

reports="$build/sanitizer-reports"
rm -rf "$reports"
mkdir -p "$reports"
export ASAN_OPTIONS="detect_leaks=1:abort_on_error=0:log_path=$reports/asan"
export LSAN_OPTIONS="suppressions=$root/tests/lsan.supp:print_suppressions=0"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1:log_path=$reports/ubsan"
# Left out: the two tests that bound the planner's wall-clock time (--time-limit, SIGINT). They
# need optimized code: under the sanitizers one refinement iteration of their task takes longer
# than the bound. The normal suite runs them.
timed='^Cli\.(TimeLimitStopsThePlanAndReturnsTheBestSoFar|InterruptWritesTheBestPlanSoFarMarkedIncompleteAndExits130)$'
status=0
ctest --test-dir "$build" --output-on-failure --no-tests=error -j "$(nproc)" -E "$timed" || status=$?

if compgen -G "$reports/*" >/dev/null; then
  echo "run_sanitizers: sanitizer reports:" >&2
  for f in "$reports"/*; do
    echo "==== $f" >&2
    cat "$f" >&2
  done
  status=1
fi
echo "run_sanitizers: build $((built - start)) s, tests $((SECONDS - built)) s" >&2
exit $status
