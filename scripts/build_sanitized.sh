#!/usr/bin/env bash
# Configures and builds build-sanitize/: the library, the CLIs, the tests and the libFuzzer
# targets with clang, AddressSanitizer + UndefinedBehaviorSanitizer and libFuzzer's coverage
# instrumentation (-DDLOPLAN_FUZZ=ON, cmake/fuzz.cmake), -O2 with line tables, asserts on (no NDEBUG: Eigen
# checks indices too). One build serves scripts/run_sanitizers.sh (the suite) and
# scripts/run_fuzz.sh (the fuzzers): they were two builds of the same library before.
#   scripts/build_sanitized.sh [--target T]... [cmake configure options]
# Without MPI: OpenMPI keeps its allocations from MPI_Init to exit, which LeakSanitizer reports as
# leaks of the library, not ours; the code that splits the work is the same in the normal build,
# where the mpirun test compares its plans with one process's bit for bit. Without the Python
# module: an instrumented extension does not load into an uninstrumented python. No -Werror: the
# warnings change under the instrumentation; the normal build has -Werror.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="$root/build-sanitize"
configure=()
targets=()
while [ $# -gt 0 ]; do
  case "$1" in
    --target) targets+=(--target "$2"); shift 2 ;;
    *) configure+=("$1"); shift ;;
  esac
done
"$root/scripts/setup.sh"
# clang puts UBSan's checks in before inlining, so Eigen's one-line accessors grow past the
# inliner's default threshold and stay calls: the planner tests ran 10x slower than under gcc.
# A higher threshold inlines them again (forces.cpp: 36 out-of-line Eigen accessors, then 0).
# Line tables only, not full debug info: a sanitizer's or a fuzzer's stack trace names the same
# functions, files and lines, and the build takes a fifth less (forces.cpp: 26 s, then 21 s).
generator=()  # Ninja for a new build folder, as scripts/build.sh
[ -f "$build/CMakeCache.txt" ] || ! command -v ninja >/dev/null || generator=(-G Ninja)
CC=clang CXX=clang++ cmake -S "$root" -B "$build" "${generator[@]}" -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O2 -gline-tables-only" -DCMAKE_CXX_FLAGS="-mllvm -inline-threshold=1000" \
  -DDLOPLAN_FUZZ=ON -DDLOPLAN_BUILD_BENCHMARKS=OFF -DDLOPLAN_PYTHON=OFF -DDLOPLAN_WERROR=OFF \
  -DDLOPLAN_MPI=OFF -DDLOPLAN_TESTS_UNOPTIMIZED=ON -DDLOPLAN_TEST_SHARDS=16 "${configure[@]}" >/dev/null
cmake --build "$build" -j "$(nproc)" "${targets[@]}"
