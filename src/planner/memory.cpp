#include "dloplan/planner/memory.hpp"

#include <fmt/format.h>

#include <Eigen/Core>
#include <algorithm>

#include "common/threads.hpp"
#include "dloplan/common/error.hpp"
#include "dloplan/mppi/batch_rollout.hpp"
#include "dloplan/planner/planner.hpp"
#include "mppi/batch_buffers.hpp"
#include "mppi/rollout_kernel.hpp"
#include "planner/beam_search.hpp"
#include "planner/coarse_search.hpp"
#include "refine/derivative_rows.hpp"

namespace dloplan {

namespace {

// The executable, its libraries, the OpenMP runtime and the small per-sequence structures:
// the measured peak of a tiny plan (docs/results.md).
constexpr double kProgramBytes = 16.0 * 1024 * 1024;
// A number in the plan's JSON: nlohmann's DOM node plus its text.
constexpr double kJsonNumberBytes = 64.0;
// Doubles of the derivative pass's rows and of the per-system Hessians.
constexpr double kDouble = sizeof(double);
// Gauss–Newton's own P × P matrices (its Hessian, the damped system, its factorization and the
// sum over systems); the screening keeps one more (a second solver beside the best).
constexpr double kSolverMatrices = 4.0;
// Numbers in a plan's record (PlanStats, io/plan.hpp): per sequence searched, per MPPI
// iteration (best_cost, mean_cost, effective_samples) and per Gauss–Newton iteration (a
// GaussNewtonIteration's fields).
constexpr double kRecordNumbersPerSequence = 20.0;
constexpr double kRecordNumbersPerMppiIteration = 3.0;
constexpr double kRecordNumbersPerRefineIteration = 7.0;
// A small heap block (a grasp step's points): glibc's smallest chunk.
constexpr double kSmallBlockBytes = 32.0;

}  // namespace

const MemoryEstimate::Part& MemoryEstimate::largest() const {
  DLOPLAN_ASSERT(!parts.empty(), "an estimate has parts");
  return *std::max_element(parts.begin(), parts.end(),
                           [](const Part& a, const Part& b) { return a.bytes < b.bytes; });
}

std::string MemoryEstimate::describe() const {
  std::vector<Part> sorted = parts;
  std::sort(sorted.begin(), sorted.end(), [](const Part& a, const Part& b) { return a.bytes > b.bytes; });
  std::string text;
  for (std::size_t i = 0; i < std::min<std::size_t>(sorted.size(), 2); ++i) {
    if (i > 0) text += ", ";
    text += fmt::format("{}: {}", sorted[i].what, formatBytes(sorted[i].bytes));
  }
  return text;
}

std::string formatBytes(double bytes) {
  constexpr const char* kUnits[] = {"B", "KiB", "MiB", "GiB", "TiB", "PiB"};
  int unit = 0;
  while (bytes >= 1024.0 && unit < 5) {
    bytes /= 1024.0;
    ++unit;
  }
  return fmt::format("{:.3g} {}", bytes, kUnits[unit]);
}

MemoryEstimate estimatePlanMemory(const PlanningTask& task, const PlannerOptions& options) {
  double params = 0.0;
  double expanded_params = 0.0;  // θ's size where MPPI keeps B ε beside ε (not the identity)
  double free_params = 0.0;      // φ's size
  int grasp_steps = 0;
  for (const GraspSequence& sequence : task.sequences) {
    const ControlSchedule schedule = task.schedule(sequence);
    const ControlParametrization& parametrization = schedule.parametrization();
    params = std::max(params, static_cast<double>(schedule.parameterCount()));
    free_params = std::max(free_params, static_cast<double>(parametrization.freeParameterCount()));
    if (!parametrization.isIdentity())
      expanded_params = std::max(expanded_params, static_cast<double>(schedule.parameterCount()));
    grasp_steps = std::max(grasp_steps, schedule.numSteps());
  }
  const int masses = static_cast<int>(task.nominal.cols());
  const double systems = task.ensemble.systems;
  const double refine_systems = std::max(systems, static_cast<double>(task.refine_systems));
  const double sequences = static_cast<double>(task.sequences.size());
  // Sequences MPPI runs on and records: every one, or those the beam search's final stage can
  // reach (its prefixes' states are fewer and freed stage by stage).
  const double searched =
      options.search.kind == SequenceSearch::Kind::kBeam && options.mppi.iterations > 0
          ? static_cast<double>(
                detail::PrefixBeam(task.sequences, options.search.beam_width).largestFinalStage())
          : sequences;
  const double threads = resolveThreads(options.execution.threads);
  const bool coarse = options.mppi.iterations > 0;
  const double samples = coarse ? options.mppi.samples : 0.0;
  // Sequences Gauss-Newton runs on (their records); the screening keeps a second solver
  // (its Hessian) alive beside the best so far.
  const double screened =
      coarse ? std::min(searched, static_cast<double>(std::max(1, options.screening.candidates))) : 0.0;
  const double refined = coarse ? 1.0 : sequences;
  const double gn_iterations = options.refine.max_iterations;

  MemoryEstimate e;
  if (coarse) {
    // The noise over φ (double), B ε beside it when B is not the identity (double) and the
    // candidates (float) of one iteration; the batched rollout's systems and, per thread, its
    // block of lanes (batch_buffers.hpp).
    e.parts.push_back(
        {"MPPI samples", "mppi.samples",
         samples * ((free_params + expanded_params) * kDouble + params * sizeof(Eigen::MatrixXf::Scalar))});
    const detail::BlockLayout block(masses, static_cast<int>(params), task.limits.any() ? grasp_steps : 0);
    e.parts.push_back(
        {"batched rollouts", "robust.systems",
         systems * detail::batchSystemBytes(masses) + threads * kernel::kLanes * block.bytesPerLane()});
  }
  // Per system a Hessian (kept until they are summed in a fixed order); per thread the
  // sensitivities and the rank-update rows (derivative_rows.hpp) and the accumulating Hessian;
  // Gauss-Newton's own matrices.
  // With a kept time steps' part (refine.step_hessian_interval > 1) each system's part comes
  // in two matrices, and the solver keeps the sum of one.
  const bool split = options.refine.step_hessian_interval > 1;
  const double rows = detail::sensitivityRows(masses) + detail::rankUpdateRows(masses) +
                      (split ? detail::terminalRows(masses) : 0.0);
  e.parts.push_back({"Gauss-Newton Hessians (one per system)",
                     task.refine_systems > task.ensemble.systems ? "robust.refine_systems" : "robust.systems",
                     (split ? 2.0 * refine_systems + 1.0 : refine_systems) * params * params * kDouble});
  if (task.validation_systems > 0 && task.growth_rounds > 0) {
    // Ensemble growth may refine over every validation draw too: their Hessians beside the
    // refinement's (an upper bound: most plans grow nothing).
    e.parts.push_back(
        {"ensemble growth (Hessians of the added systems)", "robust.growth_rounds",
         static_cast<double>(task.growth_rounds) * task.validation_systems * params * params * kDouble});
  }
  e.parts.push_back(
      {"sensitivities", "rod.num_masses",
       threads * (params * params + rows * params) * kDouble +
           (screened > 1.0 ? kSolverMatrices + 1.0 : kSolverMatrices) * params * params * kDouble});
  // Every sequence's record: its control, MPPI's per-iteration costs and, where refined, the
  // refiner's iterations, in memory and as JSON.
  const double record_numbers =
      searched * (kRecordNumbersPerMppiIteration * options.mppi.iterations + kRecordNumbersPerSequence) +
      refined * gn_iterations * kRecordNumbersPerRefineIteration +
      std::max(0.0, screened - 1.0) * options.screening.iterations * kRecordNumbersPerRefineIteration;
  e.parts.push_back({"record of every sequence searched", "grasps.sequence_length",
                     searched * params * kDouble + record_numbers * kJsonNumberBytes * 2.0});
  // Every sequence of the task, searched or not (the beam search lists all and searches few):
  // twice as a list of grasp steps (the task's and the planning task's) and once as an outcome
  // in the summary. 2.4 MB for 2401 sequences of 4 steps, which the estimate missed.
  const double sequence_bytes = sizeof(GraspSequence) + grasp_steps * (sizeof(GraspStep) + kSmallBlockBytes);
  e.parts.push_back({"grasp sequences", "grasps.sequence_length",
                     sequences * (2.0 * sequence_bytes + sizeof(SequenceOutcome))});
  if (coarse && task.decidesDurations()) {
    // The duration trial keeps every level's state (mean, best) and record until each
    // sequence keeps one (coarse_search.cpp).
    const double levels = static_cast<double>(task.durationLevels().size());
    const double trial = detail::durationTrialIterations(options.mppi);
    e.parts.push_back(
        {"duration trial", "grasps.duration.levels",
         searched * levels * (2.0 * params + trial * kRecordNumbersPerMppiIteration) * kDouble});
  }
  e.bytes = kProgramBytes;
  for (const auto& part : e.parts) e.bytes += part.bytes;
  return e;
}

}  // namespace dloplan
