#!/usr/bin/env bash
# Builds the libFuzzer targets (fuzz/, clang, ASan + UBSan) in build-sanitize/ and runs each for
# N seconds (default 60) from the committed seed corpus, printing the executions per target.
# Fails on any finding: a crash, a sanitizer report, a leak, an unexpected exception, a timeout
# or running out of memory. Findings are saved as build-sanitize/artifacts/<target>/crash-*; rerun
# one with: build-sanitize/fuzz/dloplan_fuzz_<target> FILE.
#   scripts/run_fuzz.sh [--seconds N] [--jobs J] [--no-build] [TARGET...]
# targets: task plan simulate observation observe (the camera pipeline, which needs OpenCV).
# --jobs runs that many targets at the same time (default 1). --no-build uses the targets as they
# are (the fuzz_* ctest tests of build-sanitize/ run them so). N defaults to $DLOPLAN_FUZZ_SECONDS,
# else 60.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="$root/build-sanitize"
seconds="${DLOPLAN_FUZZ_SECONDS:-60}"
jobs=1
build_first=1
targets=()
while [ $# -gt 0 ]; do
  case "$1" in
    --seconds) seconds="$2"; shift 2 ;;
    --jobs) jobs="$2"; shift 2 ;;
    --no-build) build_first=0; shift ;;
    -h|--help) sed -n '2,11p' "$0"; exit 0 ;;
    task|plan|simulate|observation|observe) targets+=("$1"); shift ;;
    *) echo "run_fuzz: unknown argument $1 (see --help)" >&2; exit 2 ;;
  esac
done
[ ${#targets[@]} -gt 0 ] || targets=(task plan simulate observation observe)

start=$SECONDS
# The sanitizer stage's build (scripts/build_sanitized.sh): -O2, asserts (Eigen's included) on, a
# failed assert is a finding too; after scripts/run_sanitizers.sh only the targets are left to link.
if [ "$build_first" = 1 ]; then
  build_targets=()
  for t in "${targets[@]}"; do build_targets+=(--target "dloplan_fuzz_$t"); done
  "$root/scripts/build_sanitized.sh" "${build_targets[@]}"
  echo "run_fuzz: build $((SECONDS - start)) s" >&2
fi

export ASAN_OPTIONS="detect_leaks=1"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1"
run_one() {
  local t="$1"
  # New inputs go to a scratch corpus; the committed seeds stay as they are.
  local corpus="$build/corpus/$t" artifacts="$build/artifacts/$t" log="$build/logs/$t.log"
  rm -rf "$artifacts"
  mkdir -p "$corpus" "$artifacts" "$(dirname "$log")"
  local rc=0
  "$build/fuzz/dloplan_fuzz_$t" -max_total_time="$seconds" -timeout=30 -rss_limit_mb=2048 \
    -dict="$root/fuzz/json.dict" -artifact_prefix="$artifacts/" -print_final_stats=1 \
    "$corpus" "$root/fuzz/corpus/$t" >"$log" 2>&1 || rc=$?
  local execs
  execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -1)
  if [ "$rc" -ne 0 ] || compgen -G "$artifacts/*" >/dev/null; then
    echo "run_fuzz: $t: FINDING (exit $rc, ${execs:-?} executions); log $log, inputs:" >&2
    ls "$artifacts" >&2 || true
    tail -n 60 "$log" >&2
    return 1
  fi
  echo "run_fuzz: $t: ${execs:-?} executions in $seconds s, no findings ($(ls "$corpus" | wc -l) inputs in $corpus)"
}

status=0
pids=()
for t in "${targets[@]}"; do
  run_one "$t" &
  pids+=($!)
  if [ ${#pids[@]} -ge "$jobs" ]; then
    wait "${pids[0]}" || status=1
    pids=("${pids[@]:1}")
  fi
done
for p in "${pids[@]}"; do wait "$p" || status=1; done
exit $status
