// Throughput of the double-precision reference model, in mass-steps per second (mass points ×
// time steps), the unit of docs/results.md's speed tables: the batched float32 rollouts are
// measured against this baseline.

#include <benchmark/benchmark.h>
#include <fmt/format.h>

#include <Eigen/Core>
#include <array>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>

#include "bench_support.hpp"
#include "dloplan/control/rollout.hpp"
#include "dloplan/control/schedule.hpp"
#include "dloplan/io/task.hpp"
#include "dloplan/model/polyline.hpp"
#include "dloplan/model/rod.hpp"
#include "dloplan/model/step.hpp"
#include "dloplan/problem/ensemble.hpp"

namespace {

using namespace dloplan;

const Task& sTask() {
  static const Task task = loadTask(std::filesystem::path(DLOPLAN_SOURCE_DIR) / "examples" / "s_shape.json");
  return task;
}

// The S task's rope with `n` masses: the same rope length, so the rest length scales by
// (N_task − 1) / (n − 1).
RodSystem sSystem(int n) {
  const Task& task = sTask();
  if (n == task.num_masses) return restingSystem(task.material, task.nominal);
  const double rest_length = task.rest_length * (task.num_masses - 1) / (n - 1);
  const Eigen::Matrix2Xd shape = nominalShape(resampleByArcLength(task.nominal, n), rest_length);
  return restingSystem(task.material, shape);
}

// Grasp point p of the 20-mass rod moved to the same place along an n-mass rod.
int scaledPoint(int p, int n) {
  const int task_n = sTask().num_masses;
  return static_cast<int>(std::lround(static_cast<double>(p) * (n - 1) / (task_n - 1)));
}

void setMassStepRate(benchmark::State& state, double mass_steps) {
  state.counters["mass_steps_per_second"] = benchmark::Counter(mass_steps, benchmark::Counter::kIsRate);
}

// One step from a moving state: a rod at rest would skip the sliding-friction regime that
// dominates a real rollout.
void BM_Step(benchmark::State& state) {
  const bool with_jacobians = state.range(0) != 0;
  const RodSystem system = sSystem(sTask().num_masses);
  const int n = system.rod.numMasses();
  const SymplecticEuler integrator(sTask().schedule_settings.dt);
  const std::array<GripperCommand, 1> grippers{GripperCommand{0, Eigen::Vector3d(0.05, 0.02, 0.3)}};

  StepData data(n);
  RodState in = system.initial;
  RodState out(n);
  for (int t = 0; t < 100; ++t) {
    integrator.step(system.rod, in, grippers, out, data);
    std::swap(in, out);
  }

  StepJacobians jacobians(n);
  StepJacobians* const jacobians_out = with_jacobians ? &jacobians : nullptr;
  for (auto _ : state) {
    integrator.step(system.rod, in, grippers, out, data, jacobians_out);
    benchmark::DoNotOptimize(out.x.data());
    benchmark::DoNotOptimize(out.v.data());
    benchmark::ClobberMemory();
  }
  setMassStepRate(state, static_cast<double>(n) * static_cast<double>(state.iterations()));
}
BENCHMARK(BM_Step)->ArgName("jacobians")->Arg(0)->Arg(1);

// The nominal rollout of the S task's sequence [[0], [18], [6]] (grasp points scaled to N),
// 1 s per grasp at dt = 1e-3: 3000 steps.
void BM_NominalRollout(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  const RodSystem system = sSystem(n);
  const double dt = 1e-3;
  const SymplecticEuler integrator(dt);
  const GraspSequence sequence{{{scaledPoint(0, n)}}, {{scaledPoint(18, n)}}, {{scaledPoint(6, n)}}};
  const ControlSchedule schedule(sequence, 1.0, sTask().schedule_settings.pieces, dt);
  // Small, so the rope slides but stays well inside the stable regime.
  const Eigen::VectorXd theta = Eigen::VectorXd::Constant(schedule.parameterCount(), 0.01);

  double mass_steps = 0.0;
  for (auto _ : state) {
    const RolloutResult result = simulateRollout(integrator, system.rod, system.initial, schedule, theta);
    if (result.diverged) {
      state.SkipWithError("rollout diverged");
      break;
    }
    benchmark::DoNotOptimize(result.final_state.x.data());
    mass_steps += static_cast<double>(n) * result.steps_taken;
  }
  setMassStepRate(state, mass_steps);
}
BENCHMARK(BM_NominalRollout)->ArgName("masses")->Arg(20)->Arg(40)->Arg(80)->Unit(benchmark::kMillisecond);

#if defined(__clang__)
constexpr const char* kCompiler = "clang " __VERSION__;
#elif defined(__GNUC__)
constexpr const char* kCompiler = "g++ " __VERSION__;
#else
constexpr const char* kCompiler = __VERSION__;
#endif

}  // namespace

int main(int argc, char** argv) {
  // Google Benchmark prints CPU count, MHz and caches; this adds what it cannot know. (Its
  // "Library was built as DEBUG" warning is about Debian's libbenchmark, not this code.)
  benchmark::AddCustomContext("cpu_model", dloplan::bench::cpuModel());
  benchmark::AddCustomContext("hardware_threads", fmt::format("{}", std::thread::hardware_concurrency()));
  benchmark::AddCustomContext("compiler", kCompiler);
  benchmark::AddCustomContext("build_type", DLOPLAN_BUILD_TYPE);
  benchmark::AddCustomContext("cxx_flags", DLOPLAN_CXX_FLAGS);
  benchmark::AddCustomContext("dloplan_flags", DLOPLAN_LIBRARY_FLAGS);

  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
