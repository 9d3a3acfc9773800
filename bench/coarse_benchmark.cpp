// The coarse search at the paper's settings (64 sequences × 30 iterations × 128 samples × 8
// systems × 3000 steps × 20 masses): mass-steps per second of the float32 rollout kernel on
// 1 and 2 threads, the fraction of this machine's float32 FMA peak (measured in the same run),
// the speed-up over the double-precision reference step; then the whole coarse search
// (exhaustive on every system, with the task's settings, and with successive halving), and the
// whole plan with the task's settings against the exhaustive workload's time at that peak.
// Usage: dloplan_bench_coarse [TASK.json] [--quick] [--threads N]

#include <fmt/format.h>
#include <omp.h>

#include <chrono>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

#include "bench_support.hpp"
#include "common/threads.hpp"
#include "dloplan/control/rollout.hpp"
#include "dloplan/io/task.hpp"
#include "dloplan/mppi/batch_rollout.hpp"
#include "dloplan/planner/planner.hpp"

namespace {

using Clock = std::chrono::steady_clock;
double since(Clock::time_point t) {
  return std::chrono::duration<double>(Clock::now() - t).count();
}

// Flops of one mass-step of the kernel, counted by hand from src/mppi/rollout_kernel.inc (an
// FMA counts 2; sqrt and divide 1 each): stretch 22 (the edge is the initial edge plus the
// change of the displacements), fold 8, bending 31, free-mass update 28. The internal damping
// adds, when the material has it: bending damping 8 (the edge's relative velocity 2, the rate
// of its direction 3, φ̇ as the difference of two such rates 1, into de/dφ 2), stretch damping
// 6 (its rate of extension into the tension), plus the relative velocity's 2 when alone.
constexpr double kFlopsPerMassStep = 89.0;
double flopsPerMassStep(const dloplan::RodMaterial& m) {
  const bool bend = m.bending_damping != 0.0;
  const bool stretch = m.stretch_damping != 0.0;
  return kFlopsPerMassStep + (bend ? 8.0 : 0.0) + (stretch ? (bend ? 6.0 : 8.0) : 0.0);
}

// Peak float32 FMA throughput of one core: 12 independent chains of 16-lane FMAs (enough to
// cover the FMA latency on two pipes), as many threads as asked, in GFLOP/s.
typedef float v16 __attribute__((vector_size(64)));
__attribute__((target("avx512f"), noinline)) double fmaLoop512(long iterations) {
  v16 acc[12];
  for (int k = 0; k < 12; ++k) acc[k] = v16{} + 1.0F + 0.001F * k;
  const v16 a = v16{} + 0.999999F;
  const v16 b = v16{} + 1e-7F;
  for (long i = 0; i < iterations; ++i) {
    for (int k = 0; k < 12; ++k) acc[k] = acc[k] * a + b;
  }
  float sum = 0.0F;
  for (int k = 0; k < 12; ++k) sum += acc[k][0];
  return sum;
}
typedef float v8 __attribute__((vector_size(32)));
__attribute__((noinline)) double fmaLoop256(long iterations) {
  v8 acc[12];
  for (int k = 0; k < 12; ++k) acc[k] = v8{} + 1.0F + 0.001F * k;
  const v8 a = v8{} + 0.999999F;
  const v8 b = v8{} + 1e-7F;
  for (long i = 0; i < iterations; ++i) {
    for (int k = 0; k < 12; ++k) acc[k] = acc[k] * a + b;
  }
  float sum = 0.0F;
  for (int k = 0; k < 12; ++k) sum += acc[k][0];
  return sum;
}

double peakGflops(int threads, bool avx512) {
  const long iterations = 20'000'000;
  const Clock::time_point t = Clock::now();
  double sink = 0.0;
#pragma omp parallel num_threads(threads) reduction(+ : sink)
  sink += avx512 ? fmaLoop512(iterations) : fmaLoop256(iterations);
  const double seconds = since(t);
  if (sink == 42.0) fmt::print(" ");  // keep the loops
  return threads * iterations * 12.0 * (avx512 ? 16 : 8) * 2.0 / seconds / 1e9;
}

}  // namespace

int main(int argc, char** argv) {
  std::string path = std::string(DLOPLAN_SOURCE_DIR) + "/examples/s_shape.json";
  bool quick = false;
  int threads = 0;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    if (arg == "--quick") {
      quick = true;
    } else if (arg == "--threads" && i + 1 < argc) {
      threads = std::atoi(argv[++i]);
    } else {
      path = arg;
    }
  }
  const int max_threads = dloplan::resolveThreads(threads);
  const dloplan::Task task = dloplan::loadTask(path);
  const dloplan::PlanningTask planning = task.planningTask();
  const dloplan::RobustProblem problem = planning.problem(planning.sequences.front());
  const bool avx512 = dloplan::BatchRollout::cpuHasAvx512();

  fmt::print("machine: {}, {} hardware threads; kernel build: {}\n", dloplan::bench::cpuModel(),
             std::thread::hardware_concurrency(),
             avx512 ? "avx512 (16 lanes per register)" : "portable (8 lanes per register)");
  fmt::print("task: {}: {} sequences, {} masses, {} steps, {} systems, {} samples, {} iterations\n", path,
             planning.sequences.size(), planning.nominal.cols(), problem.schedule().numTimeSteps(),
             problem.numSystems(), task.mppi.samples, task.mppi.iterations);

  // Peak, measured now (the machine's two virtual cores sometimes share one physical core).
  const double peak1 = peakGflops(1, avx512);
  const double peak2 = peakGflops(max_threads, avx512);
  fmt::print("float32 FMA peak ({}-bit): {:.0f} GFLOP/s on 1 thread, {:.0f} on {}\n", avx512 ? 512 : 256,
             peak1, peak2, max_threads);

  // The double-precision reference step, one thread: one rollout after another.
  const dloplan::RodSystem& system = problem.systems().front();
  const Eigen::VectorXd theta = Eigen::VectorXd::Constant(problem.parameterCount(), 0.01);
  Clock::time_point t = Clock::now();
  int rollouts = 0;
  while (since(t) < 1.0) {
    (void)dloplan::simulateRollout(problem.integrator(), system.rod, system.initial, problem.schedule(),
                                   theta);
    ++rollouts;
  }
  const double reference = rollouts * static_cast<double>(problem.schedule().numTimeSteps()) *
                           static_cast<double>(planning.nominal.cols()) / since(t);
  fmt::print("double reference rollout: {:.3g} mass-steps/s (1 thread)\n", reference);

  const dloplan::BatchRollout batch(problem);
  const double flops = flopsPerMassStep(task.material);
  const Eigen::MatrixXf thetas =
      Eigen::MatrixXf::Constant(problem.parameterCount(), task.mppi.samples, 0.01F);
  Eigen::VectorXd costs;
  for (const int n : {1, max_threads}) {
    batch.evaluate(thetas, costs, n);  // warm-up
    t = Clock::now();
    int batches = 0;
    while (since(t) < 2.0) {
      batch.evaluate(thetas, costs, n);
      ++batches;
    }
    const double rate = batches * task.mppi.samples * batch.massStepsPerSample() / since(t);
    const double peak = n == 1 ? peak1 : peak2;
    fmt::print(
        "float32 batch kernel, {} thread(s): {:.3g} mass-steps/s = {:.0f} GFLOP/s at {:.0f} flops per "
        "mass-step, {:.0f} % of peak, {:.1f}x the double reference on as many threads\n",
        n, rate, rate * flops / 1e9, flops, 100.0 * rate * flops / 1e9 / peak,
        rate / (reference * (n == 1 ? 1 : n)));
  }
  if (quick) return 0;

  // The coarse search alone: exhaustive on the whole ensemble every iteration (the paper's),
  // the task's own settings (by default with fewer systems in the early iterations), and
  // successive halving.
  struct Variant {
    std::string name;
    double early_fraction;
    double keep;
  };
  const std::vector<Variant> variants{
      {"exhaustive, every iteration on all systems", 0.0, 1.0},
      {fmt::format("the task's (early_fraction {:g} on {} systems, keep {:g})", task.mppi.early_fraction,
                   task.mppi.early_systems, task.mppi.prune_keep),
       task.mppi.early_fraction, task.mppi.prune_keep},
      {"successive halving (keep 0.25 per round)", 0.0, 0.25}};
  double exhaustive_mass_steps = 0.0;
  for (const Variant& v : variants) {
    dloplan::PlannerOptions options;
    options.mppi = task.mppi;
    options.mppi.early_fraction = v.early_fraction;
    options.mppi.prune_keep = v.keep;
    options.refine = task.refine;
    options.refine.max_iterations = 0;  // the coarse search alone
    options.execution.threads = threads;
    const dloplan::PlannerSummary summary = dloplan::plan(planning, options);
    if (exhaustive_mass_steps == 0.0) exhaustive_mass_steps = summary.rollout_mass_steps;
    const auto& best = summary.best();
    std::string seq;
    for (const auto& step : best.sequence) seq += fmt::format("[{}]", fmt::join(step.points, ", "));
    fmt::print("coarse search, {}: {:.1f} s, {:.3g} mass-steps ({:.3g}/s); chose {} with MPPI cost {:.5g}\n",
               v.name, summary.coarse_seconds, summary.rollout_mass_steps,
               summary.rollout_mass_steps / summary.coarse_seconds, seq, best.mppi.final_cost);
  }

  // The whole plan with the task's settings (coarse search, screening, refinement), against
  // the time the exhaustive search's rollouts would take at the peak measured above.
  const dloplan::PlannerSummary summary = dloplan::plan(planning, task.plannerOptions(threads));
  const double at_peak = exhaustive_mass_steps * flops / (peak2 * 1e9);
  std::string seq;
  for (const auto& step : summary.best().sequence) seq += fmt::format("[{}]", fmt::join(step.points, ", "));
  fmt::print(
      "whole plan, the task's settings: {:.1f} s (coarse {:.1f} s, refine {:.1f} s), cost {:.4g}, chose {}; "
      "the exhaustive workload ({:.3g} mass-steps x {:.0f} flops) at the {:.0f} GFLOP/s peak takes {:.1f} s: "
      "{:.2f}x that\n",
      summary.total_seconds, summary.coarse_seconds, summary.refine_seconds, summary.best().cost, seq,
      exhaustive_mass_steps, flops, peak2, at_peak, summary.total_seconds / at_peak);
  return 0;
}
