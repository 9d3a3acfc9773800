#include "planner/refinement.hpp"

#include <algorithm>
#include <limits>
#include <memory>
#include <optional>
#include <utility>

#include "dloplan/refine/gauss_newton.hpp"

namespace dloplan::detail {

namespace {

// Gauss–Newton on one sequence from `outcome.theta`, as a solver that can pause. Its time
// counts into PlannerSummary::refine_seconds as the solver's own (constructor and runs). With
// validation systems it also knows each iterate's held-out cost; with early stopping it keeps
// the iterate (the starting one included) whose held-out cost is lowest.
//
// Growth round g > 0 (ensemble growth): over the refinement's systems and validation draws
// 0 … g − 1, judged on validation draw g.
class Refinement {
 public:
  Refinement(const PlanningTask& task, const PlannerOptions& options, int index, SequenceOutcome& outcome,
             PlannerSummary& summary, int growth_round = 0)
      : index_(index),
        outcome_(outcome),
        problem_(growth_round == 0 ? task.refineProblem(outcome.sequence, outcome.durations)
                                   : task.grownProblem(outcome.sequence, outcome.durations, growth_round)),
        solver_(problem_, outcome.theta, options.refine, options.execution),
        early_stopping_(task.early_stopping && task.validation_systems > 0) {
    summary.refine_seconds += solver_.summary().total_seconds;  // the derivatives at the start
    if (task.validation_systems > 0) {
      const Stopwatch watch;
      validation_.emplace(task.validationProblem(outcome.sequence, outcome.durations, growth_round));
      best_theta_ = solver_.theta();
      best_cost_ = solver_.summary().initial_cost + outcome_.time_cost;
      best_validation_ = validation_->cost(best_theta_, options.execution) + outcome_.time_cost;
      outcome_.validation_costs.assign(1, best_validation_);
      summary.refine_seconds += watch.seconds();
    }
  }
  Refinement(const Refinement&) = delete;
  Refinement& operator=(const Refinement&) = delete;
  Refinement(Refinement&&) = delete;
  Refinement& operator=(Refinement&&) = delete;
  ~Refinement() = default;

  // Up to `iterations` iterations in all, until the plan's termination condition stops it.
  void run(int iterations, const PlanRun& plan) {
    const PlannerOptions& options = plan.options;
    PlannerSummary& summary = plan.summary;
    const double before = solver_.summary().total_seconds;
    solver_.run(iterations, [&](const GaussNewtonIteration& it) {
      if (early_stopping_) {
        // Inside the solver's run, so its time counts as the refinement's.
        const double held_out = validation_->cost(solver_.theta(), options.execution) + outcome_.time_cost;
        outcome_.validation_costs.push_back(held_out);
        if (held_out < best_validation_) {
          best_validation_ = held_out;
          best_theta_ = solver_.theta();
          best_cost_ = it.cost + outcome_.time_cost;
          best_iteration_ = it.iteration;
        }
      }
      if (!plan.callback) return;
      PlannerEvent event;
      event.sequence = index_;
      event.num_sequences = plan.count;
      event.iteration = it;
      event.best_cost = std::min(plan.best, it.cost);
      event.elapsed_seconds = plan.total.seconds();
      plan.callback(event);
    });
    summary.refine_seconds += solver_.summary().total_seconds - before;
    outcome_.refined = true;
    outcome_.refine = solver_.summary();
    if (early_stopping_) {
      outcome_.theta = best_theta_;
      outcome_.cost = best_cost_;
      outcome_.validation_cost = best_validation_;
      outcome_.kept_iteration = best_iteration_;
      return;
    }
    outcome_.theta = solver_.theta();
    outcome_.cost = outcome_.refine.final_cost + outcome_.time_cost;
    outcome_.kept_iteration = static_cast<int>(outcome_.refine.iterations.size());
    if (validation_) {
      outcome_.validation_cost = validation_->cost(outcome_.theta, options.execution) + outcome_.time_cost;
    }
  }
  [[nodiscard]] int index() const { return index_; }
  [[nodiscard]] const SequenceOutcome& outcome() const { return outcome_; }
  [[nodiscard]] int numSystems() const { return problem_.numSystems(); }
  // The held-out cost of the starting control (NaN without validation systems).
  [[nodiscard]] double startingValidationCost() const {
    return outcome_.validation_costs.empty() ? std::numeric_limits<double>::quiet_NaN()
                                             : outcome_.validation_costs.front();
  }

 private:
  int index_;
  SequenceOutcome& outcome_;
  RobustProblem problem_;
  GaussNewtonSolver solver_;  // refers to problem_ (declared before it), so Refinement never moves
  std::optional<RobustProblem> validation_;
  bool early_stopping_ = false;
  Eigen::VectorXd best_theta_;  // with early stopping: the iterate of the lowest held-out cost
  double best_cost_ = 0.0;
  double best_validation_ = std::numeric_limits<double>::infinity();
  int best_iteration_ = 0;
};

// Durations as a decision, after the refinement (docs/limits.md): the coarse search picks a
// sequence's duration after a third of MPPI's iterations, when a longer duration often looks
// better than it ends up. So the refined plan is tried at the next shorter level, its control
// retimed to keep its path (θ·T/T': the coefficients are velocities over normalized time), for
// the screening's iterations; when that ranks lower (cost plus time term, held-out where the
// task ranks on held-out systems) it is refined to the end and kept, and the next shorter is
// tried. One level at a time, so that each start is near a plan that works.
void shortenDurations(PlanRun& run, int index) {
  const PlanningTask& task = run.task;
  const auto rankingCost = [&](const SequenceOutcome& o) {
    return task.validation_systems > 0 ? o.validation_cost : o.cost;
  };
  const PlannerOptions& options = run.options;
  SequenceOutcome& kept = run.summary.sequences[static_cast<std::size_t>(index)];
  if (!task.decidesDurations() || !task.fixedDurations(index).empty() || kept.durations.empty()) return;
  const std::vector<double> levels = task.durationLevels();
  const auto level = std::find(levels.begin(), levels.end(), kept.durations.front());
  if (level == levels.end() || kept.durations != std::vector<double>(kept.durations.size(), *level)) return;
  for (auto shorter = level; shorter != levels.begin() && !run.interrupted();) {
    --shorter;
    SequenceOutcome candidate = kept;
    candidate.durations.assign(kept.durations.size(), *shorter);
    candidate.time_cost = task.timeCost(candidate.durations);
    candidate.theta = retimedControls(kept.theta, kept.durations.front(), *shorter);
    candidate.validation_costs.clear();
    Refinement trial(task, options, index, candidate, run.summary);
    trial.run(options.screening.iterations, run);
    if (!(rankingCost(candidate) < rankingCost(kept))) break;
    trial.run(options.refine.max_iterations, run);
    if (!(rankingCost(candidate) < rankingCost(kept))) break;
    kept = candidate;
    run.best = std::min(run.best, kept.cost);
  }
}

}  // namespace

void screenAndRefine(PlanRun& run, const std::vector<int>& ranked) {
  const PlanningTask& task = run.task;
  const PlannerOptions& options = run.options;
  PlannerSummary& summary = run.summary;
  // Screening (CandidateScreening): the best few by MPPI cost get a few Gauss–Newton
  // iterations each; the lowest cost then (ties: the better MPPI rank) is refined to the end.
  // A candidate that loses is dropped at once (its outcome keeps its screened result), so at
  // most two solvers are alive. An interruption keeps the best screened so far. Without
  // Gauss–Newton iterations there is nothing to screen with.
  const std::size_t candidates =
      options.refine.max_iterations == 0
          ? std::min<std::size_t>(ranked.size(), 1)
          : std::min(ranked.size(), static_cast<std::size_t>(std::max(1, options.screening.candidates)));
  std::unique_ptr<Refinement> winner;
  // The screened candidates are compared on held-out systems when the task has them: the
  // optimized systems flatter the candidate that fits them best (docs/robustness.md).
  const auto rankingCost = [&](const Refinement& r) {
    const SequenceOutcome& o = r.outcome();
    return task.validation_systems > 0 ? o.validation_cost : o.cost;
  };
  for (std::size_t c = 0; c < candidates && !run.interrupted(); ++c) {
    const int s = ranked[c];
    auto r = std::make_unique<Refinement>(task, options, s, summary.sequences[static_cast<std::size_t>(s)],
                                          summary);
    if (candidates == 1) {
      winner = std::move(r);
      break;
    }
    r->run(options.screening.iterations, run);
    run.best = std::min(run.best, r->outcome().cost);
    if (run.callback) {
      PlannerEvent screened = run.event(PlannerEvent::Kind::kScreened, s, r->outcome().cost);
      screened.candidate = static_cast<int>(c);
      screened.num_candidates = static_cast<int>(candidates);
      screened.iteration.iteration = static_cast<int>(r->outcome().refine.iterations.size());
      screened.validation_cost = r->outcome().validation_cost;
      run.callback(screened);
    }
    if (!winner || rankingCost(*r) < rankingCost(*winner)) winner = std::move(r);
  }
  if (winner) {
    summary.chosen = winner->index();
    if (!run.interrupted()) {
      winner->run(options.refine.max_iterations, run);
      run.best = std::min(run.best, winner->outcome().cost);
      const int index = winner->index();
      winner.reset();
      shortenDurations(run, index);
      run.notify(PlannerEvent::Kind::kSequenceDone, index,
                 summary.sequences[static_cast<std::size_t>(index)].cost);
    }
  }
}

void growEnsemble(PlanRun& run) {
  const PlanningTask& task = run.task;
  PlannerSummary& summary = run.summary;
  if (task.validation_systems <= 0 || task.growth_rounds <= 0 || summary.chosen < 0) return;
  SequenceOutcome& kept = summary.sequences[static_cast<std::size_t>(summary.chosen)];
  if (!kept.refined) return;
  for (int round = 1; round <= task.growth_rounds && !run.interrupted(); ++round) {
    if (!(kept.validation_cost > task.growth_ratio * kept.cost)) return;
    SequenceOutcome candidate = kept;
    candidate.validation_costs.clear();
    Refinement grown(task, run.options, summary.chosen, candidate, summary, round);
    EnsembleGrowth growth;
    growth.systems = grown.numSystems();
    growth.validation_before = grown.startingValidationCost();
    grown.run(run.options.refine.max_iterations, run);
    growth.validation_after = candidate.validation_cost;
    // Judged on a draw that neither plan was optimized on.
    growth.kept = growth.validation_after < growth.validation_before;
    if (growth.kept) {
      candidate.growth = kept.growth;
      candidate.growth.push_back(growth);
      kept = std::move(candidate);
      run.best = std::min(run.best, kept.cost);
    } else {
      kept.growth.push_back(growth);
      return;
    }
  }
}

void refineEverySequence(PlanRun& run) {
  const PlanningTask& task = run.task;
  const PlannerOptions& options = run.options;
  PlannerSummary& summary = run.summary;
  const int count = run.count;
  for (int s = 0; s < count; ++s) {
    SequenceOutcome outcome;
    outcome.sequence = task.sequences[static_cast<std::size_t>(s)];
    // Without MPPI durations are not searched: fixed ones, or the range's longest.
    outcome.durations = task.fixedDurations(s);
    if (outcome.durations.empty())
      outcome.durations.assign(outcome.sequence.size(),
                               task.decidesDurations() ? task.max_duration : task.duration);
    outcome.time_cost = task.timeCost(outcome.durations);
    outcome.theta = task.startingControl(s);
    Refinement(task, options, s, outcome, summary).run(options.refine.max_iterations, run);
    outcome.initial_cost = outcome.refine.initial_cost + outcome.time_cost;
    if (outcome.cost < run.best || summary.chosen < 0) {
      run.best = std::min(run.best, outcome.cost);
      summary.chosen = s;
    }
    summary.sequences.push_back(std::move(outcome));
    run.notify(PlannerEvent::Kind::kSequenceDone, s, summary.sequences.back().cost);
    if (run.interrupted()) break;
  }
}

}  // namespace dloplan::detail
