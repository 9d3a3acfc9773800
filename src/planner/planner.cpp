#include "dloplan/planner/planner.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <optional>

#include "common/distributed.hpp"
#include "dloplan/common/error.hpp"
#include "dloplan/common/stopwatch.hpp"
#include "dloplan/control/rollout.hpp"
#include "planner/beam_search.hpp"
#include "planner/distributed_search.hpp"

namespace dloplan {

const char* toString(PlannerStatus status) {
  return status == PlannerStatus::kComplete ? "complete" : toString(static_cast<StopReason>(status));
}

namespace {

// PlannerSummary::message of a plan that did not run to the end.
std::string message(PlannerStatus status) {
  switch (status) {
    case PlannerStatus::kIterationLimit:
      return "iteration limit reached";
    case PlannerStatus::kTimeLimit:
      return "time limit reached";
    case PlannerStatus::kInterrupted:
      return "interrupted";
    case PlannerStatus::kComplete:
      break;
  }
  return "complete";
}

// What the optimizers stepped around (diverged samples and trials) and whether the chosen
// control itself leaves the model's range on the nominal rope.
void collectWarnings(const PlanningTask& task, PlannerSummary& summary) {
  long long samples = 0;
  long long diverged = 0;
  int trials = 0;
  int diverged_trials = 0;
  for (const SequenceOutcome& o : summary.sequences) {
    samples += o.mppi.samples;
    diverged += o.mppi.diverged;
    trials += o.refine.trials;
    diverged_trials += o.refine.diverged_trials;
  }
  if (diverged > 0) {
    summary.warnings.push_back(
        fmt::format("{} of {} coarse-search rollouts diverged (non-finite states); they "
                    "weighed nothing in the MPPI update",
                    diverged, samples));
  }
  if (diverged_trials > 0) {
    summary.warnings.push_back(
        fmt::format("{} of {} Gauss-Newton trial steps diverged and were rejected "
                    "(the solver stepped back with more damping)",
                    diverged_trials, trials));
  }
  if (!summary.hasResult() || !std::isfinite(summary.best().cost)) return;
  const SequenceOutcome& best = summary.best();
  const RodSystem nominal = nominalSystem(task.material, task.rope());
  RolloutHealth health;
  (void)simulateRollout(task.dynamics(), nominal.rod, nominal.initial, task.schedule(best.sequence),
                        best.theta, {}, &health);
  for (const std::string& line : health.describe(task.dt)) {
    summary.warnings.push_back(fmt::format("the chosen plan on the nominal rope: {}", line));
  }
  if (task.limits.any()) {
    summary.arms = task.limitTerms(best.sequence).assignment();
    summary.limit_violations =
        checkLimits(task.dynamics(), nominal.rod, nominal.initial, task.schedule(best.sequence), best.theta,
                    task.limits, summary.arms);
    summary.limit_excess = largestExcess(summary.limit_violations, task.limits);
    for (const std::string& line : limitWarnings(summary.limit_violations, task.limits))
      summary.warnings.push_back(fmt::format("the chosen plan breaks a limit: {}", line));
  }
}

}  // namespace

Eigen::VectorXd PlanningTask::startingControl(int index) const {
  const int size = schedule(sequences.at(static_cast<std::size_t>(index))).parameterCount();
  if (static_cast<std::size_t>(index) < warm_starts.size() &&
      warm_starts[static_cast<std::size_t>(index)].size() != 0) {
    const Eigen::VectorXd& warm = warm_starts[static_cast<std::size_t>(index)];
    DLOPLAN_ASSERT(warm.size() == size, "a warm start must fit its sequence's schedule");
    return warm;
  }
  return Eigen::VectorXd::Zero(size);
}

LimitTerms PlanningTask::limitTerms(const GraspSequence& sequence) const {
  if (!limits.any()) return {};
  std::string why;
  std::optional<ArmAssignment> arms = assignArms(limits, sequence, nominal, &why);
  // The task reader drops such sequences; a replan's rope may have moved a point out of reach.
  if (!arms) throw InputError("limits.arms", "no arm can execute the grasp sequence on this rope: " + why);
  return {limits, schedule(sequence), std::move(*arms)};
}

RobustProblem PlanningTask::problem(const GraspSequence& sequence) const {
  return {makeEnsemble(material, rope(), ensemble, EnsemblePurpose::kOptimization), schedule(sequence),
          Objective(weights, target, dt), dynamics(), limitTerms(sequence)};
}

RobustProblem PlanningTask::refineProblem(const GraspSequence& sequence) const {
  EnsembleOptions refine = ensemble;
  if (refine_systems > 0) refine.systems = refine_systems;
  return {makeEnsemble(material, rope(), refine, EnsemblePurpose::kOptimization), schedule(sequence),
          Objective(weights, target, dt), dynamics(), limitTerms(sequence)};
}

RobustProblem PlanningTask::validationProblem(const GraspSequence& sequence) const {
  DLOPLAN_ASSERT(validation_systems > 0, "no validation systems");
  EnsembleOptions held_out = ensemble;
  held_out.systems = validation_systems;
  return {makeEnsemble(material, rope(), held_out, EnsemblePurpose::kValidation), schedule(sequence),
          Objective(weights, target, dt), dynamics(), limitTerms(sequence)};
}

namespace {

// Gauss–Newton on one sequence from `outcome.theta`, as a solver that can pause. Its time
// counts into PlannerSummary::refine_seconds as the solver's own (constructor and runs). With
// validation systems it also knows each iterate's held-out cost; with early stopping it keeps
// the iterate (the starting one included) whose held-out cost is lowest.
class Refinement {
 public:
  Refinement(const PlanningTask& task, const PlannerOptions& options, int index, SequenceOutcome& outcome,
             PlannerSummary& summary)
      : index_(index),
        outcome_(outcome),
        problem_(task.refineProblem(outcome.sequence)),
        solver_(problem_, outcome.theta, options.refine, options.execution),
        early_stopping_(task.early_stopping && task.validation_systems > 0) {
    summary.refine_seconds += solver_.summary().total_seconds;  // the derivatives at the start
    if (task.validation_systems > 0) {
      const Stopwatch watch;
      validation_.emplace(task.validationProblem(outcome.sequence));
      best_theta_ = solver_.theta();
      best_cost_ = solver_.summary().initial_cost;
      best_validation_ = validation_->cost(best_theta_, nullptr, options.execution.threads);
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
  void run(int iterations, const PlannerOptions& options, int count, double best, const Stopwatch& total,
           const PlannerCallback& callback, PlannerSummary& summary) {
    const double before = solver_.summary().total_seconds;
    solver_.run(iterations, [&](const GaussNewtonIteration& it) {
      if (early_stopping_) {
        // Inside the solver's run, so its time counts as the refinement's.
        const double held_out = validation_->cost(solver_.theta(), nullptr, options.execution.threads);
        outcome_.validation_costs.push_back(held_out);
        if (held_out < best_validation_) {
          best_validation_ = held_out;
          best_theta_ = solver_.theta();
          best_cost_ = it.cost;
          best_iteration_ = it.iteration;
        }
      }
      if (!callback) return;
      PlannerEvent event;
      event.sequence = index_;
      event.num_sequences = count;
      event.iteration = it;
      event.best_cost = std::min(best, it.cost);
      event.elapsed_seconds = total.seconds();
      callback(event);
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
    outcome_.cost = outcome_.refine.final_cost;
    outcome_.kept_iteration = static_cast<int>(outcome_.refine.iterations.size());
    if (validation_)
      outcome_.validation_cost = validation_->cost(outcome_.theta, nullptr, options.execution.threads);
  }
  [[nodiscard]] int index() const { return index_; }
  [[nodiscard]] const SequenceOutcome& outcome() const { return outcome_; }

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

}  // namespace

PlannerSummary plan(const PlanningTask& task, const PlannerOptions& options,
                    const PlannerCallback& callback) {
  DLOPLAN_ASSERT(!task.sequences.empty(), "planning needs at least one grasp sequence");
  if (task.model.kind != ModelKind::kFull && options.mppi.iterations > 0) {
    throw InputError("mppi.iterations", "the abstracted model has no coarse search; set it to 0");
  }
  // Under several processes (docs/scaling.md) the refinement's derivatives and costs split
  // their systems over them (detail::CollectiveScope), the coarse search its sequences (below).
  const detail::CollectiveScope collective(options.processes);
  const ProcessGroup* group = detail::collectiveGroup();
  const Stopwatch total;
  PlannerSummary summary;
  double best = std::numeric_limits<double>::infinity();
  const int count = static_cast<int>(task.sequences.size());
  // Why any process has to stop (the largest reason), and whether: every process takes the
  // same branch.
  const auto stopReason = [&] {
    return static_cast<StopReason>(detail::agree(static_cast<int>(options.execution.stop.check())));
  };
  const auto interrupted = [&] {
    return stopReason() != StopReason::kNone;
  };
  const auto event = [&](PlannerEvent::Kind kind, int s, double cost) {
    PlannerEvent e;
    e.kind = kind;
    e.sequence = s;
    e.num_sequences = count;
    e.sequence_cost = cost;
    e.best_cost = best;
    e.elapsed_seconds = total.seconds();
    return e;
  };
  const auto notify = [&](PlannerEvent::Kind kind, int s, double cost) {
    if (callback) callback(event(kind, s, cost));
  };

  if (options.mppi.iterations > 0) {
    // Coarse search over every sequence (successive halving when prune_keep < 1), then refine
    // the best.
    const Stopwatch coarse_time;
    const MppiOptions& mppi = options.mppi;
    const bool prune = mppi.prune_keep < 1.0 && mppi.prune_rounds > 1 && count > 1;
    const int rounds = prune ? std::min(mppi.prune_rounds, mppi.iterations) : 1;
    // Round r gets a share 2^r of the iterations: cheap early rounds, long final ones.
    std::vector<int> round_iterations(static_cast<std::size_t>(rounds));
    int assigned = 0;
    for (int r = 0; r < rounds; ++r) {
      const double share = std::ldexp(1.0, r) / (std::ldexp(1.0, rounds) - 1.0);
      const int its = r + 1 == rounds ? mppi.iterations - assigned
                                      : std::max(1, static_cast<int>(std::lround(share * mppi.iterations)));
      round_iterations[static_cast<std::size_t>(r)] = its;
      assigned += its;
    }
    summary.sequences.resize(static_cast<std::size_t>(count));
    std::vector<MppiState> states(static_cast<std::size_t>(count));
    std::vector<int> alive(static_cast<std::size_t>(count));
    for (int s = 0; s < count; ++s) {
      alive[static_cast<std::size_t>(s)] = s;
      SequenceOutcome& outcome = summary.sequences[static_cast<std::size_t>(s)];
      outcome.sequence = task.sequences[static_cast<std::size_t>(s)];
      states[static_cast<std::size_t>(s)].mean = task.startingControl(s);
    }
    // MPPI runs of one round: job j continues job_states[j] by `iterations` on the problem of
    // steps(j) with noise stream stream(j), appending to summaryOf(j).
    struct Jobs {
      std::vector<MppiState>& states;
      std::function<MppiSummary&(int)> summaryOf;
      std::function<GraspSequence(int)> steps;
      std::function<std::uint32_t(int)> stream;
      // Job j done on this process (in a group: announced at once, booked after the exchange).
      std::function<void(int)> finished;
      // Job j's result booked, on every process in job order; `announce`: notify it now.
      std::function<void(int, double, bool)> book;
    };
    int round_done = 0;
    int round_size = 0;
    double round_start = 0.0;
    const auto runJob = [&](const Jobs& on, int j, int iterations, const TerminationCondition& stop) {
      const BatchRollout rollout(task.problem(on.steps(j)));
      MppiState& state = on.states[static_cast<std::size_t>(j)];
      MppiSummary& record = on.summaryOf(j);
      MppiSolver solver(rollout, std::move(state), std::move(record), mppi, task.ensemble.seed, on.stream(j),
                        {options.execution.threads, stop});
      solver.run(solver.iterationsDone() + iterations);
      state = solver.state();
      record = solver.summary();
    };
    const TerminationCondition stop_alone([&] { return stopReason(); });
    const auto searchRound = [&](const std::vector<int>& jobs, int iterations, const Jobs& on) {
      round_done = 0;
      round_size = static_cast<int>(jobs.size());
      round_start = total.seconds();
      if (group == nullptr) {
        for (const int j : jobs) {
          if (interrupted()) break;
          const double mass_steps_before = on.summaryOf(j).mass_steps;
          runJob(on, j, iterations, stop_alone);
          on.book(j, mass_steps_before, true);
        }
        return;
      }
      // Each process runs its own jobs and tells the others when it has to stop; then every
      // process gets every result and books them in job order, as one process would. Its own
      // are announced as they finish (progress), the others' after.
      std::vector<double> before(on.states.size());
      for (const int j : jobs) before[static_cast<std::size_t>(j)] = on.summaryOf(j).mass_steps;
      detail::StopNotices notices(*group);
      // Another process's reason is not sent: it stops this one as an interrupt would.
      const TerminationCondition stop([&] {
        if (notices.peerStopped()) return StopReason::kInterrupted;
        const StopReason here = options.execution.stop.check();
        if (here != StopReason::kNone) notices.announce();
        return here;
      });
      std::vector<detail::CoarseResult> mine;
      for (const int j : detail::sequencesOf(jobs, group->rank(), group->size())) {
        if (stop()) break;
        runJob(on, j, iterations, stop);
        on.finished(j);
        mine.push_back({j, on.states[static_cast<std::size_t>(j)], on.summaryOf(j)});
      }
      (void)notices.finish();  // a stop is seen again by interrupted() below, on every process
      std::vector<char> ran(on.states.size(), 0);
      for (detail::CoarseResult& result : detail::exchangeCoarseResults(*group, mine)) {
        const auto j = static_cast<std::size_t>(result.sequence);
        ran[j] = 1;
        on.states[j] = std::move(result.state);
        on.summaryOf(result.sequence) = std::move(result.summary);
      }
      std::vector<char> local(on.states.size(), 0);
      for (const detail::CoarseResult& result : mine) local[static_cast<std::size_t>(result.sequence)] = 1;
      for (const int j : jobs) {
        if (ran[static_cast<std::size_t>(j)] != 0)
          on.book(j, before[static_cast<std::size_t>(j)], local[static_cast<std::size_t>(j)] == 0);
      }
    };
    const auto announce = [&](PlannerEvent::Kind kind, int s, double cost, int prefix_length) {
      if (!callback) return;
      PlannerEvent e = event(kind, s, cost);
      e.searched = ++round_done;
      e.to_search = round_size;
      e.round_seconds = e.elapsed_seconds - round_start;
      e.prefix_length = prefix_length;
      e.num_stages = prefix_length > 0 ? static_cast<int>(task.sequences.front().size()) : 0;
      callback(e);
    };
    const auto record = [&](int s, double mass_steps_before, bool notify_now) {
      SequenceOutcome& outcome = summary.sequences[static_cast<std::size_t>(s)];
      outcome.coarse = true;
      outcome.theta = states[static_cast<std::size_t>(s)].best;
      outcome.initial_cost = outcome.mppi.initial_cost;
      outcome.cost = outcome.mppi.final_cost;
      summary.rollout_mass_steps += outcome.mppi.mass_steps - mass_steps_before;
      best = std::min(best, outcome.cost);
      if (notify_now) announce(PlannerEvent::Kind::kCoarseDone, s, outcome.cost, 0);
    };
    const Jobs sequence_jobs{
        states,
        [&](int s) -> MppiSummary& { return summary.sequences[static_cast<std::size_t>(s)].mppi; },
        [&](int s) { return task.sequences[static_cast<std::size_t>(s)]; },
        [](int s) { return static_cast<std::uint32_t>(s); },
        [&](int s) {
          const double cost = summary.sequences[static_cast<std::size_t>(s)].mppi.final_cost;
          best = std::min(best, cost);
          announce(PlannerEvent::Kind::kCoarseDone, s, cost, 0);
        },
        record};
    if (options.search.kind == SequenceSearch::Kind::kBeam) {
      // The beam search's prefix stages (SequenceSearch); then the rounds below run on the full
      // sequences extending the survivors, each warm-started from its prefix's best control.
      detail::PrefixBeam beam(task.sequences, options.search.beam_width);
      if (beam.prunes()) {
        const auto widen = [&](const Eigen::VectorXd& head, const GraspSequence& steps) {
          Eigen::VectorXd theta = Eigen::VectorXd::Zero(task.schedule(steps).parameterCount());
          theta.head(head.size()) = head;
          return theta;
        };
        std::vector<MppiState> previous;
        while (!beam.done() && !interrupted()) {
          const Stopwatch stage_time;
          const int stage = beam.stage();
          const auto n = beam.prefixes().size();
          BeamStage record_stage;
          record_stage.length = stage;
          record_stage.iterations = options.search.prefix_iterations;
          std::vector<MppiState> prefix_states(n);
          std::vector<MppiSummary> prefix_summaries(n);
          std::vector<int> jobs(n);
          for (std::size_t i = 0; i < n; ++i) {
            jobs[i] = static_cast<int>(i);
            const detail::PrefixBeam::Prefix& p = beam.prefixes()[i];
            record_stage.prefixes.push_back(beam.steps(static_cast<int>(i)));
            const GraspSequence& steps = record_stage.prefixes.back();
            prefix_states[i].mean = p.parent >= 0
                                        ? widen(previous[static_cast<std::size_t>(p.parent)].best, steps)
                                        : Eigen::VectorXd(task.startingControl(p.first).head(
                                              task.schedule(steps).parameterCount()));
          }
          const Jobs prefix_jobs{
              prefix_states,
              [&](int i) -> MppiSummary& { return prefix_summaries[static_cast<std::size_t>(i)]; },
              [&](int i) { return record_stage.prefixes[static_cast<std::size_t>(i)]; },
              // A stream of its own: stage k's prefixes after every sequence's (k ≥ 1).
              [&](int i) {
                return static_cast<std::uint32_t>(stage * count +
                                                  beam.prefixes()[static_cast<std::size_t>(i)].first);
              },
              [&](int i) {
                announce(PlannerEvent::Kind::kPrefixDone, beam.prefixes()[static_cast<std::size_t>(i)].first,
                         prefix_summaries[static_cast<std::size_t>(i)].final_cost, stage);
              },
              [&](int i, double mass_steps_before, bool notify_now) {
                const MppiSummary& m = prefix_summaries[static_cast<std::size_t>(i)];
                summary.rollout_mass_steps += m.mass_steps - mass_steps_before;
                if (notify_now)
                  announce(PlannerEvent::Kind::kPrefixDone,
                           beam.prefixes()[static_cast<std::size_t>(i)].first, m.final_cost, stage);
              }};
          searchRound(jobs, options.search.prefix_iterations, prefix_jobs);
          if (interrupted()) break;
          for (const MppiSummary& m : prefix_summaries) record_stage.costs.push_back(m.final_cost);
          record_stage.kept = beam.keep(record_stage.costs);
          record_stage.seconds = stage_time.seconds();
          summary.beam.push_back(std::move(record_stage));
          previous = std::move(prefix_states);
        }
        if (beam.done()) {
          alive = beam.sequences();
          for (const int s : alive) {
            const auto i = static_cast<std::size_t>(s);
            const bool warm = i < task.warm_starts.size() && task.warm_starts[i].size() != 0;
            if (!warm)
              states[i].mean =
                  widen(previous[static_cast<std::size_t>(beam.prefixOf(s))].best, task.sequences[i]);
          }
        } else {
          alive.clear();  // interrupted among the prefixes: no full sequence was searched
        }
      }
    }
    for (int r = 0; r < rounds && !interrupted(); ++r) {
      searchRound(alive, round_iterations[static_cast<std::size_t>(r)], sequence_jobs);
      if (r + 1 < rounds) {
        // Keep the best fraction; ties go to the earlier sequence, so the order is fixed.
        const auto keep = static_cast<std::size_t>(
            std::max(1.0, std::ceil(mppi.prune_keep * static_cast<double>(alive.size()))));
        std::stable_sort(alive.begin(), alive.end(), [&](int a, int b) {
          return summary.sequences[static_cast<std::size_t>(a)].cost <
                 summary.sequences[static_cast<std::size_t>(b)].cost;
        });
        alive.resize(std::min(keep, alive.size()));
        std::sort(alive.begin(), alive.end());
      }
    }
    // Algorithm 1 over the survivors: the lowest MPPI cost, ties to the later sequence (the
    // paper's c <= c_min); after an interruption, over those that ran.
    std::vector<int> ranked;
    for (const int s : alive) {
      if (summary.sequences[static_cast<std::size_t>(s)].coarse) ranked.push_back(s);
    }
    std::stable_sort(ranked.begin(), ranked.end(), [&](int a, int b) {
      const double ca = summary.sequences[static_cast<std::size_t>(a)].cost;
      const double cb = summary.sequences[static_cast<std::size_t>(b)].cost;
      return ca < cb || (ca == cb && a > b);
    });
    if (!ranked.empty()) summary.chosen = ranked.front();
    summary.coarse_seconds = coarse_time.seconds();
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
    for (std::size_t c = 0; c < candidates && !interrupted(); ++c) {
      const int s = ranked[c];
      auto r = std::make_unique<Refinement>(task, options, s, summary.sequences[static_cast<std::size_t>(s)],
                                            summary);
      if (candidates == 1) {
        winner = std::move(r);
        break;
      }
      r->run(options.screening.iterations, options, count, best, total, callback, summary);
      best = std::min(best, r->outcome().cost);
      if (callback) {
        PlannerEvent screened = event(PlannerEvent::Kind::kScreened, s, r->outcome().cost);
        screened.candidate = static_cast<int>(c);
        screened.num_candidates = static_cast<int>(candidates);
        screened.iteration.iteration = static_cast<int>(r->outcome().refine.iterations.size());
        screened.validation_cost = r->outcome().validation_cost;
        callback(screened);
      }
      if (!winner || rankingCost(*r) < rankingCost(*winner)) winner = std::move(r);
    }
    if (winner) {
      summary.chosen = winner->index();
      if (!interrupted()) {
        winner->run(options.refine.max_iterations, options, count, best, total, callback, summary);
        best = std::min(best, winner->outcome().cost);
        notify(PlannerEvent::Kind::kSequenceDone, winner->index(), winner->outcome().cost);
      }
    }
  } else {
    for (int s = 0; s < count; ++s) {
      SequenceOutcome outcome;
      outcome.sequence = task.sequences[static_cast<std::size_t>(s)];
      outcome.theta = task.startingControl(s);
      Refinement(task, options, s, outcome, summary)
          .run(options.refine.max_iterations, options, count, best, total, callback, summary);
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
  summary.status = static_cast<PlannerStatus>(stopReason());  // the same values
  if (!summary.complete()) summary.message = message(summary.status);
  collectWarnings(task, summary);
  summary.total_seconds = total.seconds();
  return summary;
}

}  // namespace dloplan
