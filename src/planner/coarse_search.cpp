#include "planner/coarse_search.hpp"

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <utility>

#include "dloplan/mppi/mppi.hpp"
#include "planner/beam_search.hpp"
#include "planner/distributed_search.hpp"

namespace dloplan::detail {

std::vector<int> roundIterations(const MppiOptions& mppi, int sequences) {
  const bool prune = mppi.prune_keep < 1.0 && mppi.prune_rounds > 1 && sequences > 1;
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
  return round_iterations;
}

namespace {

// MPPI runs of one round: job j continues states[j] by `iterations` on the problem of
// steps(j) with noise stream stream(j), appending to summaryOf(j).
struct Jobs {
  // Its `iterations` are a whole run's, which its early iterations are a share of.
  const MppiOptions& mppi;
  std::vector<MppiState>& states;
  std::function<MppiSummary&(int)> summaryOf;
  std::function<GraspSequence(int)> steps;
  std::function<std::vector<double>(int)> durations;  // of steps(j)'s steps; empty: the task's
  std::function<std::uint32_t(int)> stream;
  // Job j done on this process (in a group: announced at once, booked after the exchange).
  std::function<void(int)> finished;
  // Job j's result booked, on every process in job order; `announce`: notify it now.
  std::function<void(int, double, bool)> book;
};

class CoarseSearch {
 public:
  explicit CoarseSearch(PlanRun& run) : run_(run), task_(run.task), summary_(run.summary) {
    const int count = run_.count;
    summary_.sequences.resize(static_cast<std::size_t>(count));
    states_.resize(static_cast<std::size_t>(count));
    alive_.resize(static_cast<std::size_t>(count));
    for (int s = 0; s < count; ++s) {
      alive_[static_cast<std::size_t>(s)] = s;
      SequenceOutcome& outcome = summary_.sequences[static_cast<std::size_t>(s)];
      outcome.sequence = task_.sequences[static_cast<std::size_t>(s)];
      // Fixed durations, or the task's one; with a range, decided by durationTrial().
      outcome.durations = task_.fixedDurations(s);
      if (outcome.durations.empty() && !task_.decidesDurations())
        outcome.durations.assign(outcome.sequence.size(), task_.duration);
      outcome.time_cost = task_.timeCost(outcome.durations);
      states_[static_cast<std::size_t>(s)].mean = task_.startingControl(s);
    }
  }

  std::vector<int> search() {
    const Stopwatch coarse_time;
    if (run_.options.search.kind == SequenceSearch::Kind::kBeam) beamStages();
    halvingRounds();
    std::vector<int> ranked = rank();
    if (!ranked.empty()) summary_.chosen = ranked.front();
    summary_.coarse_seconds = coarse_time.seconds();
    return ranked;
  }

 private:
  void runJob(const Jobs& on, int j, int iterations, const TerminationCondition& stop) const {
    const BatchRollout rollout(task_.problem(on.steps(j), on.durations(j)));
    MppiState& state = on.states[static_cast<std::size_t>(j)];
    MppiSummary& record = on.summaryOf(j);
    MppiSolver solver(rollout, std::move(state), std::move(record), on.mppi, task_.ensemble.seed,
                      on.stream(j), {run_.options.execution.threads, stop});
    solver.run(solver.iterationsDone() + iterations);
    state = solver.state();
    record = solver.summary();
  }

  // One round of MPPI runs, on this process alone or split over the processes.
  void searchRound(const std::vector<int>& jobs, int iterations, const Jobs& on) {
    round_done_ = 0;
    round_size_ = static_cast<int>(jobs.size());
    round_start_ = run_.total.seconds();
    const ProcessGroup* group = run_.group;
    if (group == nullptr) {
      const TerminationCondition stop([&] { return run_.stopReason(); });
      for (const int j : jobs) {
        if (run_.interrupted()) break;
        const double mass_steps_before = on.summaryOf(j).mass_steps;
        runJob(on, j, iterations, stop);
        on.book(j, mass_steps_before, true);
      }
      return;
    }
    // Each process runs its own jobs and tells the others when it has to stop; then every
    // process gets every result and books them in job order, as one process would. Its own
    // are announced as they finish (progress), the others' after.
    std::vector<double> before(on.states.size());
    for (const int j : jobs) before[static_cast<std::size_t>(j)] = on.summaryOf(j).mass_steps;
    StopNotices notices(*group);
    // Another process's reason is not sent: it stops this one as an interrupt would.
    const TerminationCondition stop([&] {
      if (notices.peerStopped()) return StopReason::kInterrupted;
      const StopReason here = run_.options.execution.stop.check();
      if (here != StopReason::kNone) notices.announce();
      return here;
    });
    std::vector<CoarseResult> mine;
    for (const int j : sequencesOf(jobs, group->rank(), group->size())) {
      if (stop()) break;
      runJob(on, j, iterations, stop);
      on.finished(j);
      mine.push_back({j, on.states[static_cast<std::size_t>(j)], on.summaryOf(j)});
    }
    (void)notices.finish();  // a stop is seen again by interrupted() below, on every process
    std::vector<char> ran(on.states.size(), 0);
    for (CoarseResult& result : exchangeCoarseResults(*group, mine)) {
      const auto j = static_cast<std::size_t>(result.sequence);
      ran[j] = 1;
      on.states[j] = std::move(result.state);
      on.summaryOf(result.sequence) = std::move(result.summary);
    }
    std::vector<char> local(on.states.size(), 0);
    for (const CoarseResult& result : mine) local[static_cast<std::size_t>(result.sequence)] = 1;
    for (const int j : jobs) {
      if (ran[static_cast<std::size_t>(j)] != 0)
        on.book(j, before[static_cast<std::size_t>(j)], local[static_cast<std::size_t>(j)] == 0);
    }
  }

  void announce(PlannerEvent::Kind kind, int s, double cost, int prefix_length) {
    if (!run_.callback) return;
    PlannerEvent e = run_.event(kind, s, cost);
    e.searched = ++round_done_;
    e.to_search = round_size_;
    e.round_seconds = e.elapsed_seconds - round_start_;
    e.prefix_length = prefix_length;
    e.num_stages = prefix_length > 0 ? static_cast<int>(task_.sequences.front().size()) : 0;
    run_.callback(e);
  }

  // Sequence s's MPPI state and record as its outcome: its best control and its costs with the
  // time term.
  const SequenceOutcome& book(int s) {
    SequenceOutcome& outcome = summary_.sequences[static_cast<std::size_t>(s)];
    outcome.coarse = true;
    outcome.theta = states_[static_cast<std::size_t>(s)].best;
    outcome.initial_cost = outcome.mppi.initial_cost + outcome.time_cost;
    outcome.cost = outcome.mppi.final_cost + outcome.time_cost;
    run_.best = std::min(run_.best, outcome.cost);
    return outcome;
  }

  // A full sequence's MPPI result, booked into its outcome.
  void record(int s, double mass_steps_before, bool notify_now) {
    const SequenceOutcome& outcome = book(s);
    summary_.rollout_mass_steps += outcome.mppi.mass_steps - mass_steps_before;
    if (notify_now) announce(PlannerEvent::Kind::kCoarseDone, s, outcome.cost, 0);
  }

  [[nodiscard]] Eigen::VectorXd widen(const Eigen::VectorXd& head, const GraspSequence& steps) const {
    Eigen::VectorXd theta = Eigen::VectorXd::Zero(task_.schedule(steps).parameterCount());
    theta.head(head.size()) = head;
    return theta;
  }

  // The beam search's prefix stages (SequenceSearch); then the rounds run on the full sequences
  // extending the survivors, each warm-started from its prefix's best control.
  void beamStages() {
    const PlanningTask& task = task_;
    const PlannerOptions& options = run_.options;
    const int count = run_.count;
    PrefixBeam beam(task.sequences, options.search.beam_width);
    if (!beam.prunes()) return;
    MppiOptions prefix_mppi = options.mppi;  // each stage is a run of its own
    prefix_mppi.iterations = options.search.prefix_iterations;
    std::vector<MppiState> previous;
    while (!beam.done() && !run_.interrupted()) {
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
        const PrefixBeam::Prefix& p = beam.prefixes()[i];
        record_stage.prefixes.push_back(beam.steps(static_cast<int>(i)));
        const GraspSequence& steps = record_stage.prefixes.back();
        prefix_states[i].mean =
            p.parent >= 0
                ? widen(previous[static_cast<std::size_t>(p.parent)].best, steps)
                : Eigen::VectorXd(task.startingControl(p.first).head(task.schedule(steps).parameterCount()));
      }
      const Jobs prefix_jobs{
          prefix_mppi, prefix_states,
          [&](int i) -> MppiSummary& { return prefix_summaries[static_cast<std::size_t>(i)]; },
          [&](int i) { return record_stage.prefixes[static_cast<std::size_t>(i)]; },
          [&](int i) { return prefixDurations(beam.prefixes()[static_cast<std::size_t>(i)].first, stage); },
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
            summary_.rollout_mass_steps += m.mass_steps - mass_steps_before;
            if (notify_now)
              announce(PlannerEvent::Kind::kPrefixDone, beam.prefixes()[static_cast<std::size_t>(i)].first,
                       m.final_cost, stage);
          }};
      searchRound(jobs, options.search.prefix_iterations, prefix_jobs);
      if (run_.interrupted()) break;
      for (const MppiSummary& m : prefix_summaries) record_stage.costs.push_back(m.final_cost);
      record_stage.kept = beam.keep(record_stage.costs);
      record_stage.seconds = stage_time.seconds();
      summary_.beam.push_back(std::move(record_stage));
      previous = std::move(prefix_states);
    }
    if (beam.done()) {
      alive_ = beam.sequences();
      for (const int s : alive_) {
        const auto i = static_cast<std::size_t>(s);
        const bool warm = i < task.warm_starts.size() && task.warm_starts[i].size() != 0;
        if (!warm)
          states_[i].mean =
              widen(previous[static_cast<std::size_t>(beam.prefixOf(s))].best, task.sequences[i]);
      }
    } else {
      alive_.clear();  // interrupted among the prefixes: no full sequence was searched
    }
  }

  // The beam's prefix of `length` steps of sequence s: its fixed durations' head; with a range,
  // every step at the range's longest (the control is retimed to each level afterwards).
  [[nodiscard]] std::vector<double> prefixDurations(int s, int length) const {
    const std::vector<double> fixed = task_.fixedDurations(s);
    if (!fixed.empty()) return {fixed.begin(), fixed.begin() + length};
    if (task_.decidesDurations())
      return std::vector<double>(static_cast<std::size_t>(length), task_.max_duration);
    return {};
  }

  // Durations as a decision (PlanningTask::max_duration): each sequence without fixed durations
  // runs its first `iterations` MPPI iterations once per duration level, every step at that
  // level, from its starting control retimed to keep its path (beam search: made at the longest
  // level) and with one noise stream; it keeps the level whose cost plus time term is lowest
  // (ties: the shorter). The rounds go on from that run.
  void durationTrial(int iterations) {
    const std::vector<double> levels = task_.durationLevels();
    const auto count_levels = static_cast<int>(levels.size());
    std::vector<int> jobs;
    std::vector<std::pair<int, int>> trial;  // job → (sequence, level)
    for (const int s : alive_) {
      if (!task_.fixedDurations(s).empty()) continue;
      for (int l = 0; l < count_levels; ++l) {
        jobs.push_back(static_cast<int>(trial.size()));
        trial.emplace_back(s, l);
      }
    }
    if (jobs.empty()) return;
    const bool beam = run_.options.search.kind == SequenceSearch::Kind::kBeam && !summary_.beam.empty();
    std::vector<MppiState> states(trial.size());
    std::vector<MppiSummary> summaries(trial.size());
    for (std::size_t j = 0; j < trial.size(); ++j) {
      const auto [s, l] = trial[j];
      const Eigen::VectorXd& start = states_[static_cast<std::size_t>(s)].mean;
      states[j].mean =
          beam ? retimedControls(start, task_.max_duration, levels[static_cast<std::size_t>(l)]) : start;
    }
    const auto durations = [&](int j) {
      const auto [s, l] = trial[static_cast<std::size_t>(j)];
      return std::vector<double>(task_.sequences[static_cast<std::size_t>(s)].size(),
                                 levels[static_cast<std::size_t>(l)]);
    };
    const Jobs trial_jobs{
        run_.options.mppi,
        states,
        [&](int j) -> MppiSummary& { return summaries[static_cast<std::size_t>(j)]; },
        [&](int j) {
          return task_.sequences[static_cast<std::size_t>(trial[static_cast<std::size_t>(j)].first)];
        },
        durations,
        [&](int j) { return static_cast<std::uint32_t>(trial[static_cast<std::size_t>(j)].first); },
        [&](int j) {
          const double cost =
              summaries[static_cast<std::size_t>(j)].final_cost + task_.timeCost(durations(j));
          run_.best = std::min(run_.best, cost);
          announce(PlannerEvent::Kind::kCoarseDone, trial[static_cast<std::size_t>(j)].first, cost, 0);
        },
        [&](int j, double mass_steps_before, bool notify_now) {
          const MppiSummary& m = summaries[static_cast<std::size_t>(j)];
          summary_.rollout_mass_steps += m.mass_steps - mass_steps_before;
          const double cost = m.final_cost + task_.timeCost(durations(j));
          run_.best = std::min(run_.best, cost);
          if (notify_now)
            announce(PlannerEvent::Kind::kCoarseDone, trial[static_cast<std::size_t>(j)].first, cost, 0);
        }};
    searchRound(jobs, iterations, trial_jobs);
    // Per sequence, the level that ran with the lowest cost plus time term.
    std::vector<int> chosen(summary_.sequences.size(), -1);
    std::vector<double> chosen_cost(summary_.sequences.size(), std::numeric_limits<double>::infinity());
    for (std::size_t j = 0; j < trial.size(); ++j) {
      if (states[j].iterations_done == 0) continue;  // stopped before it ran
      const auto s = static_cast<std::size_t>(trial[j].first);
      const double cost = summaries[j].final_cost + task_.timeCost(durations(static_cast<int>(j)));
      if (chosen[s] < 0 || cost < chosen_cost[s]) {
        chosen[s] = static_cast<int>(j);
        chosen_cost[s] = cost;
      }
    }
    std::vector<int> ran;
    for (const int s : alive_) {
      const auto i = static_cast<std::size_t>(s);
      if (!task_.fixedDurations(s).empty()) {
        ran.push_back(s);
        continue;
      }
      if (chosen[i] < 0) continue;
      const auto j = static_cast<std::size_t>(chosen[i]);
      SequenceOutcome& outcome = summary_.sequences[i];
      outcome.durations = durations(chosen[i]);
      outcome.time_cost = task_.timeCost(outcome.durations);
      states_[i] = std::move(states[j]);
      outcome.mppi = std::move(summaries[j]);
      (void)book(s);
      ran.push_back(s);
    }
    alive_ = std::move(ran);
  }

  // MPPI on the surviving full sequences, in rounds; after each but the last only the best
  // prune_keep fraction goes on (successive halving).
  void halvingRounds() {
    const Jobs sequence_jobs{
        run_.options.mppi,
        states_,
        [&](int s) -> MppiSummary& { return summary_.sequences[static_cast<std::size_t>(s)].mppi; },
        [&](int s) { return task_.sequences[static_cast<std::size_t>(s)]; },
        [&](int s) { return summary_.sequences[static_cast<std::size_t>(s)].durations; },
        [](int s) { return static_cast<std::uint32_t>(s); },
        [&](int s) {
          const double cost = summary_.sequences[static_cast<std::size_t>(s)].mppi.final_cost;
          run_.best = std::min(run_.best, cost);
          announce(PlannerEvent::Kind::kCoarseDone, s, cost, 0);
        },
        [&](int s, double mass_steps_before, bool notify_now) {
          record(s, mass_steps_before, notify_now);
        }};
    const MppiOptions& mppi = run_.options.mppi;
    std::vector<int> round_iterations = roundIterations(mppi, run_.count);
    if (task_.decidesDurations() && !run_.interrupted()) {
      const int trial = durationTrialIterations(mppi);
      durationTrial(trial);
      // The trial's iterations are the first of the sequence's budget: the rounds run the rest.
      int left = trial;
      for (int& its : round_iterations) {
        const int taken = std::min(its, left);
        its -= taken;
        left -= taken;
      }
      std::erase(round_iterations, 0);
    }
    const int rounds = static_cast<int>(round_iterations.size());
    std::vector<int>& alive = alive_;
    for (int r = 0; r < rounds && !run_.interrupted(); ++r) {
      searchRound(alive, round_iterations[static_cast<std::size_t>(r)], sequence_jobs);
      if (r + 1 < rounds) {
        // Keep the best fraction; ties go to the earlier sequence, so the order is fixed.
        const auto keep = static_cast<std::size_t>(
            std::max(1.0, std::ceil(mppi.prune_keep * static_cast<double>(alive.size()))));
        std::stable_sort(alive.begin(), alive.end(), [&](int a, int b) {
          return summary_.sequences[static_cast<std::size_t>(a)].cost <
                 summary_.sequences[static_cast<std::size_t>(b)].cost;
        });
        alive.resize(std::min(keep, alive.size()));
        std::sort(alive.begin(), alive.end());
      }
    }
  }

  // Algorithm 1 over the survivors: the lowest MPPI cost, ties to the later sequence (the
  // paper's c <= c_min); after an interruption, over those that ran.
  [[nodiscard]] std::vector<int> rank() const {
    std::vector<int> ranked;
    for (const int s : alive_) {
      if (summary_.sequences[static_cast<std::size_t>(s)].coarse) ranked.push_back(s);
    }
    std::stable_sort(ranked.begin(), ranked.end(), [&](int a, int b) {
      const double ca = summary_.sequences[static_cast<std::size_t>(a)].cost;
      const double cb = summary_.sequences[static_cast<std::size_t>(b)].cost;
      return ca < cb || (ca == cb && a > b);
    });
    return ranked;
  }

  PlanRun& run_;
  const PlanningTask& task_;
  PlannerSummary& summary_;
  std::vector<MppiState> states_;  // per sequence
  std::vector<int> alive_;         // the sequences still searched, ascending
  // The round (or beam stage) under way, for the progress events.
  int round_done_ = 0;
  int round_size_ = 0;
  double round_start_ = 0.0;
};

}  // namespace

std::vector<int> coarseSearch(PlanRun& run) {
  return CoarseSearch(run).search();
}

}  // namespace dloplan::detail
