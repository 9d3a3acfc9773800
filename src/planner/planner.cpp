#include "dloplan/planner/planner.hpp"

#include <limits>

#include "dloplan/common/error.hpp"
#include "dloplan/common/stopwatch.hpp"

namespace dloplan {

RobustProblem PlanningTask::problem(const GraspSequence& sequence) const {
  return {makeEnsemble(material, nominal, ensemble, EnsemblePurpose::kOptimization), schedule(sequence),
          Objective(weights, target, dt), SymplecticEuler(dt)};
}

PlannerSummary plan(const PlanningTask& task, const PlannerOptions& options,
                    const PlannerCallback& callback) {
  DLOPLAN_ASSERT(!task.sequences.empty(), "planning needs at least one grasp sequence");
  if (options.mppi.iterations > 0) {
    throw InputError("mppi.iterations",
                     "the MPPI coarse search is not available in this version; set mppi.iterations to 0 to "
                     "refine every sequence from a zero control");
  }
  const Stopwatch total;
  PlannerSummary summary;
  double best = std::numeric_limits<double>::infinity();
  const int count = static_cast<int>(task.sequences.size());
  GaussNewtonOptions refine = options.refine;
  refine.threads = options.threads;
  refine.interrupt = options.interrupt;
  for (int s = 0; s < count; ++s) {
    const GraspSequence& sequence = task.sequences[static_cast<std::size_t>(s)];
    const RobustProblem problem = task.problem(sequence);
    SequenceOutcome outcome;
    outcome.sequence = sequence;
    outcome.theta = Eigen::VectorXd::Zero(problem.parameterCount());
    const Stopwatch refine_time;
    outcome.refine = solveGaussNewton(problem, outcome.theta, refine, [&](const GaussNewtonIteration& it) {
      if (!callback) return;
      PlannerEvent event;
      event.sequence = s;
      event.num_sequences = count;
      event.iteration = it;
      event.best_cost = std::min(best, it.cost);
      event.elapsed_seconds = total.seconds();
      callback(event);
    });
    summary.refine_seconds += refine_time.seconds();
    outcome.initial_cost = outcome.refine.initial_cost;
    outcome.cost = outcome.refine.final_cost;
    if (outcome.cost < best || summary.chosen < 0) {
      best = std::min(best, outcome.cost);
      summary.chosen = s;
    }
    summary.sequences.push_back(std::move(outcome));
    if (callback) {
      PlannerEvent event;
      event.kind = PlannerEvent::Kind::kSequenceDone;
      event.sequence = s;
      event.num_sequences = count;
      event.sequence_cost = summary.sequences.back().cost;
      event.best_cost = best;
      event.elapsed_seconds = total.seconds();
      callback(event);
    }
    if (options.interrupt != nullptr && options.interrupt->load()) {
      summary.complete = false;
      summary.message = "interrupted";
      break;
    }
  }
  summary.total_seconds = total.seconds();
  return summary;
}

}  // namespace dloplan
