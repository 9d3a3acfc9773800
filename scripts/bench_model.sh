#!/usr/bin/env bash
# Builds dloplan (Release) and runs the reference-model benchmarks. Extra arguments go to the
# benchmark, e.g. scripts/bench_model.sh --benchmark_filter=Rollout --benchmark_format=json.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
"$root/scripts/build.sh"
exec "$root/build/bench/dloplan_bench_model" --benchmark_min_time=0.5 "$@"
