#!/usr/bin/env bash
# Static throughput analysis of the float rollout kernel's inner loop (issue 31, target 5;
# docs/scaling.md, "What bounds the kernel"), for machines whose perf has no hardware counters.
# Compiles src/mppi/kernel_portable.cpp (-march=x86-64-v3, AVX2) and kernel_avx512.cpp
# (x86-64-v4, 512-bit vectors) to assembly as the build does, takes the loop over the masses
# (the shortest loop that holds a square root: from a label to the jmp that goes back to it), and runs llvm-mca on it for a few CPU models.
# LLVM 14 has no Zen 4 or Zen 5 model: znver3 for AVX2, icelake-server for AVX-512.
# Usage: bench/kernel_mca.sh [OUT_DIR]   (default build/kernel_mca)
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
out="${1:-$root/build/kernel_mca}"
mkdir -p "$out"
mca="$(command -v llvm-mca-14 || command -v llvm-mca)"
cxx="${CXX:-c++}"
flags=(-DDLOPLAN_VERSION=\"mca\" -I"$root/include" -I"$root/src" -isystem /usr/include/eigen3 -O3 -DNDEBUG
  -fno-math-errno -fno-semantic-interposition -fopenmp -std=c++20 -fschedule-insns -fsched-pressure)
echo "machine: $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs), family $(grep -m1 'cpu family' /proc/cpuinfo | cut -d: -f2 | xargs); $("$cxx" --version | head -1); $("$mca" --version | grep -m1 -i version | xargs)"
for variant in portable avx512; do
  if [ "$variant" = portable ]; then arch=(-march=x86-64-v3); cpus="znver2 znver3 skylake"; else
    arch=(-march=x86-64-v4 -mprefer-vector-width=512); cpus="icelake-server"; fi
  asm="$out/kernel_$variant.s"
  "$cxx" "${flags[@]}" "${arch[@]}" -S -o "$asm" "$root/src/mppi/kernel_$variant.cpp"
  # The loops: for every vsqrtps the shortest loop around it (from a label to the jmp that goes
  # back to it), each once: one per instantiation of the kernel (damping terms on or off).
  rm -f "$out/loop_${variant}_"*.s
  awk -v prefix="$out/loop_${variant}_" '
    { line[NR] = $0 }
    /^\.L[0-9]+:/ { label[NR] = substr($1, 1, length($1) - 1) }
    /vsqrtps/ { sqrt_at[++sqrts] = NR }
    END {
      for (k = 1; k <= sqrts; ++k) {
        best = 0
        for (start = sqrt_at[k]; start > 0; --start) {
          if (!(start in label)) continue
          for (end = sqrt_at[k]; end <= NR; ++end)
            if (line[end] ~ ("\tjmp\t" label[start] "$")) break
          if (end <= NR) { best = start; break }
        }
        # The loop over the masses; a square root before it (the time step'"'"'s first edge) lies
        # in the loop over time, hundreds of instructions long.
        if (best == 0 || (best in done) || end - best > 250) continue
        done[best] = 1
        file = sprintf("%s%d.s", prefix, ++loops)
        for (i = best + 1; i < end; ++i)
          if (line[i] !~ /^\.L|^\t\.(p2align|cfi)/) print line[i] > file
        close(file)
      }
      if (loops == 0) { print "no loop found" > "/dev/stderr"; exit 1 }
    }' "$asm"
  for loop in "$out/loop_${variant}_"*.s; do
    echo "$variant, $(basename "$loop" .s): $(grep -c . "$loop") instructions; vdivps $(grep -c vdivps "$loop"), vsqrtps $(grep -c vsqrtps "$loop"), FMA $(grep -cE 'vf(n)?m(add|sub)' "$loop"), other mul/add/sub $(grep -cE 'v(mul|add|sub)ps' "$loop")"
    for cpu in $cpus; do
      report="$("$mca" -mcpu="$cpu" -iterations=200 -resource-pressure -bottleneck-analysis "$loop" 2>&1)"
      cycles=$(awk '/^Total Cycles:/ {print $3}' <<<"$report")
      echo "  $cpu: $(awk '/Block RThroughput/ {print "block reciprocal throughput " $3 " cycles;"}' <<<"$report") $((cycles / 200)) cycles per iteration simulated; $(grep -E 'Resource Pressure  |Data Dependencies' <<<"$report" | xargs)"
      # The busiest resource per iteration.
      awk '/^Resources:/ {r = 1; next} r && /^\[/ {name[n++] = $3} r && /^$/ {r = 0}
           /Resource pressure per iteration:/ {getline; getline; for (i = 1; i <= NF; ++i) if ($i + 0 > best) {best = $i + 0; at = i - 1}}
           END {printf "    busiest resource: %s, %.1f cycles per iteration\n", name[at], best}' <<<"$report"
    done
  done
done
