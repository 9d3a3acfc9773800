#!/usr/bin/env bash
# Builds build-sanitize/ (scripts/build_sanitized.sh: clang, ASan + UBSan, -O2 -g, asserts on)
# and runs the whole test suite there, LeakSanitizer on: the GoogleTest suite as 16 sharded
# processes (a process takes 0.4 s to start under ASan), its own sources at -O0 (the library keeps
# -O2). Not the Python module (an instrumented extension does not load into an uninstrumented
# python), MPI, or install_and_consume (label install: it installs and builds a consumer of this
# very build; stage 1 runs it on the plain build). The two tests that bound the planner's
# wall-clock time skip themselves under ASan, saying why. Fails on any failing test and on any
# sanitizer report, also one from a CLI run whose exit code a test expected to be non-zero:
# reports go to files under build-sanitize/sanitizer-reports/. --fuzz-seconds N also runs the
# libFuzzer targets, N seconds each, as ctest tests beside the suite (label fuzz, fuzz/CMakeLists.txt;
# what scripts/run_fuzz.sh does, sharing the cores with the suite's shards: CI). Other arguments
# go to cmake's configure step.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="$root/build-sanitize"
fuzz_seconds=0
configure=()
while [ $# -gt 0 ]; do
  case "$1" in
    --fuzz-seconds) fuzz_seconds="$2"; shift 2 ;;
    *) configure+=("$1"); shift ;;
  esac
done
start=$SECONDS
"$root/scripts/build_sanitized.sh" "${configure[@]}"
built=$SECONDS

reports="$build/sanitizer-reports"
rm -rf "$reports"
mkdir -p "$reports"
export ASAN_OPTIONS="detect_leaks=1:abort_on_error=0:log_path=$reports/asan"
export LSAN_OPTIONS="suppressions=$root/tests/lsan.supp:print_suppressions=0"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1:log_path=$reports/ubsan"
status=0
exclude='install|fuzz'
if [ "$fuzz_seconds" -gt 0 ]; then
  exclude=install
  export DLOPLAN_FUZZ_SECONDS="$fuzz_seconds"
  rm -rf "$build/logs"
fi
ctest --test-dir "$build" --output-on-failure --no-tests=error -j "$(nproc)" -LE "$exclude" || status=$?
if [ "$fuzz_seconds" -gt 0 ]; then  # the executions per target (ctest shows a log only on failure)
  for log in "$build"/logs/*.log; do
    echo "run_sanitizers: fuzz $(basename "$log" .log): $(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -1) executions in $fuzz_seconds s" >&2
  done
fi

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
