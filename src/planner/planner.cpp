#include "dloplan/planner/planner.hpp"

#include <limits>

#include "dloplan/common/error.hpp"
#include "dloplan/common/stopwatch.hpp"

namespace dloplan {

RobustProblem PlanningTask::problem(const GraspSequence& sequence) const {
  return {makeEnsemble(material, nominal, ensemble, EnsemblePurpose::kOptimization), schedule(sequence),
          Objective(weights, target, dt), SymplecticEuler(dt)};
}

namespace {

// Gauss–Newton on one sequence from `outcome.theta`, reporting its iterations.
void refineSequence(const PlanningTask& task, const PlannerOptions& options, int index, int count,
                    double best, const Stopwatch& total, const PlannerCallback& callback,
                    SequenceOutcome& outcome, PlannerSummary& summary) {
  const RobustProblem problem = task.problem(outcome.sequence);
  GaussNewtonOptions refine = options.refine;
  refine.threads = options.threads;
  refine.interrupt = options.interrupt;
  const Stopwatch refine_time;
  outcome.refine = solveGaussNewton(problem, outcome.theta, refine, [&](const GaussNewtonIteration& it) {
    if (!callback) return;
    PlannerEvent event;
    event.sequence = index;
    event.num_sequences = count;
    event.iteration = it;
    event.best_cost = std::min(best, it.cost);
    event.elapsed_seconds = total.seconds();
    callback(event);
  });
  summary.refine_seconds += refine_time.seconds();
  outcome.refined = true;
  outcome.cost = outcome.refine.final_cost;
}

}  // namespace

PlannerSummary plan(const PlanningTask& task, const PlannerOptions& options,
                    const PlannerCallback& callback) {
  DLOPLAN_ASSERT(!task.sequences.empty(), "planning needs at least one grasp sequence");
  const Stopwatch total;
  PlannerSummary summary;
  double best = std::numeric_limits<double>::infinity();
  const int count = static_cast<int>(task.sequences.size());
  const auto interrupted = [&] {
    return options.interrupt != nullptr && options.interrupt->load();
  };
  const auto notify = [&](PlannerEvent::Kind kind, int s, double cost) {
    if (!callback) return;
    PlannerEvent event;
    event.kind = kind;
    event.sequence = s;
    event.num_sequences = count;
    event.sequence_cost = cost;
    event.best_cost = best;
    event.elapsed_seconds = total.seconds();
    callback(event);
  };

  if (options.mppi.iterations > 0) {
    // Coarse search over every sequence, then refine the best.
    const Stopwatch coarse_time;
    for (int s = 0; s < count && !interrupted(); ++s) {
      SequenceOutcome outcome;
      outcome.sequence = task.sequences[static_cast<std::size_t>(s)];
      const RobustProblem problem = task.problem(outcome.sequence);
      const BatchRollout rollout(problem);
      outcome.theta = Eigen::VectorXd::Zero(problem.parameterCount());
      outcome.mppi = runMppi(rollout, outcome.theta, options.mppi, task.ensemble.seed,
                             static_cast<std::uint32_t>(s), options.threads);
      outcome.coarse = true;
      outcome.initial_cost = outcome.mppi.initial_cost;
      outcome.cost = outcome.mppi.final_cost;
      summary.rollout_mass_steps += outcome.mppi.mass_steps;
      if (outcome.cost <= best || summary.chosen < 0) {  // Algorithm 1: c <= c_min
        best = std::min(best, outcome.cost);
        summary.chosen = s;
      }
      summary.sequences.push_back(std::move(outcome));
      notify(PlannerEvent::Kind::kCoarseDone, s, summary.sequences.back().cost);
    }
    summary.coarse_seconds = coarse_time.seconds();
    if (!interrupted()) {
      SequenceOutcome& chosen = summary.sequences[static_cast<std::size_t>(summary.chosen)];
      refineSequence(task, options, summary.chosen, count, best, total, callback, chosen, summary);
      notify(PlannerEvent::Kind::kSequenceDone, summary.chosen, chosen.cost);
    }
  } else {
    for (int s = 0; s < count; ++s) {
      SequenceOutcome outcome;
      outcome.sequence = task.sequences[static_cast<std::size_t>(s)];
      outcome.theta = Eigen::VectorXd::Zero(task.schedule(outcome.sequence).parameterCount());
      refineSequence(task, options, s, count, best, total, callback, outcome, summary);
      outcome.initial_cost = outcome.refine.initial_cost;
      if (outcome.cost < best || summary.chosen < 0) {
        best = std::min(best, outcome.cost);
        summary.chosen = s;
      }
      summary.sequences.push_back(std::move(outcome));
      notify(PlannerEvent::Kind::kSequenceDone, s, summary.sequences.back().cost);
      if (interrupted()) break;
    }
  }
  if (interrupted()) {
    summary.complete = false;
    summary.message = "interrupted";
  }
  summary.total_seconds = total.seconds();
  return summary;
}

}  // namespace dloplan
