#pragma once

#include <Eigen/Core>
#include <functional>
#include <limits>
#include <string>
#include <vector>

#include "dloplan/common/process_group.hpp"
#include "dloplan/common/range.hpp"
#include "dloplan/common/termination.hpp"
#include "dloplan/control/schedule.hpp"
#include "dloplan/model/dynamics.hpp"
#include "dloplan/model/rod.hpp"
#include "dloplan/mppi/mppi.hpp"
#include "dloplan/mppi/options.hpp"
#include "dloplan/problem/ensemble.hpp"
#include "dloplan/problem/limits.hpp"
#include "dloplan/problem/objective.hpp"
#include "dloplan/problem/robust_problem.hpp"
#include "dloplan/refine/gauss_newton.hpp"

namespace dloplan {

// Everything Algorithm 1 needs to know about a task (the task file's content, validated).
struct PlanningTask {
  RodMaterial material;
  Eigen::Matrix2Xd nominal;   // the nominal rope's initial shape
  Eigen::Matrix2Xd rest;      // its rest shape; empty: it rests in `nominal`
  Eigen::Matrix2Xd velocity;  // its initial velocity; empty: at rest
  Eigen::Matrix2Xd target;
  std::vector<GraspSequence> sequences;
  // Controls to start from, per sequence (a replan's remaining plan); missing or empty: zero.
  // MPPI starts its mean there, Gauss–Newton without MPPI its iterate.
  std::vector<Eigen::VectorXd> warm_starts;
  // Every grasp step's duration, s; with a range (max_duration > duration) the range's least.
  double duration = 1.0;
  // Durations as a decision (docs/limits.md): with max_duration > duration, the coarse search
  // tries `duration_levels` durations in [duration, max_duration] (whole time steps, evenly
  // spaced) for every step of each sequence, keeps each sequence's lowest cost plus
  // weights.time × its total duration, and every cost of the plan includes that time term.
  double max_duration = 0.0;
  int duration_levels = 3;
  // Per sequence, its steps' durations fixed in advance (a replan's remaining plan, which keeps
  // its own); missing or empty: the task's (or decided, with a range).
  std::vector<std::vector<double>> sequence_durations;
  // Pieces, settle, from rest and Δt of every sequence's schedule (a plan's is the same, with its
  // own pieces and settle).
  ScheduleSettings schedule_settings;
  EnsembleOptions ensemble;  // the coarse search's systems
  // Systems of the refinement: the coarse search's first, then more of the same draws
  // (0: as many as the coarse search).
  int refine_systems = 0;
  // Held-out systems (their own draws) on which the screened candidates are ranked; 0: ranked
  // on the optimized systems, as the paper does (docs/robustness.md).
  int validation_systems = 16;
  // With validation systems: Gauss–Newton keeps the iterate whose held-out cost is lowest
  // (early stopping), not its last.
  bool early_stopping = false;
  // Ensemble growth (beyond the paper; docs/robustness.md, "Ensemble growth"): when the chosen
  // plan's held-out cost is more than `growth_ratio` times its cost on the refined systems,
  // those systems missed a way the rope can go (a stiff rope compressed in both hands buckles
  // either way). The validation systems that showed it then join the refined ones, Gauss–Newton
  // goes on from the plan, and a fresh draw of validation systems judges the result, which is
  // kept only when its held-out cost is lower. At most `growth_rounds` rounds (0: never); needs
  // validation systems.
  double growth_ratio = 3.0;
  int growth_rounds = 2;
  ObjectiveWeights weights;
  ModelSettings model;  // full (default) or abstracted
  // The time step at which the chosen plan is checked on the nominal rope (its health and the
  // limits): the one it will run at. 0: schedule_settings.dt. A replan optimizes at a multiple
  // of the task's step (ReplanOptions::dt) and checks at the task's.
  double check_dt = 0.0;
  // The robot's limits: terms of every stage's objective, the arms assigned per sequence on
  // the nominal rope (docs/limits.md).
  RobotLimits limits;

  // The schedule of `sequence` with its steps' `durations` (empty: each the task's duration).
  [[nodiscard]] ControlSchedule schedule(const GraspSequence& sequence,
                                         const std::vector<double>& durations = {}) const {
    if (durations.empty()) return {sequence, duration, schedule_settings};
    return {sequence, durations, schedule_settings};
  }
  [[nodiscard]] bool decidesDurations() const { return max_duration > duration; }
  // The durations the coarse search tries per step (ascending, whole time steps; with a range).
  [[nodiscard]] std::vector<double> durationLevels() const;
  // Sequence `index`'s fixed durations (sequence_durations), or empty.
  [[nodiscard]] std::vector<double> fixedDurations(int index) const;
  // weights.time × the total of `durations` when the task decides durations, else 0: a plan
  // of fixed durations costs what it did before durations were a decision.
  [[nodiscard]] double timeCost(const std::vector<double>& durations) const;
  [[nodiscard]] Dynamics dynamics() const { return Dynamics::make(model, schedule_settings.dt); }
  [[nodiscard]] NominalRope rope() const { return {nominal, rest, velocity}; }
  // Sequence `index`'s starting control: its warm start, or zero.
  [[nodiscard]] Eigen::VectorXd startingControl(int index) const;
  // The limits' terms of one sequence, its arms assigned on the nominal rope (empty without
  // limits). Throws InputError naming limits.arms when no arm can execute the sequence on the
  // nominal rope (the task reader drops such sequences; a replan's rope may have moved).
  [[nodiscard]] LimitTerms limitTerms(const GraspSequence& sequence,
                                      const std::vector<double>& durations = {}) const;
  // The robust problem of one sequence (its steps' durations as for schedule()) over the coarse
  // search's ensemble.
  [[nodiscard]] RobustProblem problem(const GraspSequence& sequence,
                                      const std::vector<double>& durations = {}) const;
  // The same over the refinement's ensemble.
  [[nodiscard]] RobustProblem refineProblem(const GraspSequence& sequence,
                                            const std::vector<double>& durations = {}) const;
  // The same over the held-out validation systems (needs validation_systems > 0); draw d > 0:
  // the next validation_systems of the same stream (ensemble growth's fresh draws).
  [[nodiscard]] RobustProblem validationProblem(const GraspSequence& sequence,
                                                const std::vector<double>& durations = {},
                                                int draw = 0) const;
  // The refinement's systems and the validation systems of draws 0 … draws − 1 (ensemble growth).
  [[nodiscard]] RobustProblem grownProblem(const GraspSequence& sequence,
                                           const std::vector<double>& durations, int draws) const;
};

// Which of the coarse search's sequences Gauss–Newton refines (beyond the paper, which refines
// the one with the lowest MPPI cost). MPPI's ranking near the top is noisy, so the
// `candidates` lowest MPPI costs are each refined for `iterations` Gauss–Newton iterations,
// and the lowest cost then goes on to the full refinement (docs/mppi.md). candidates = 1 is
// the paper's Algorithm 1.
struct CandidateScreening {
  int candidates = 5;
  int iterations = 10;

  // As the task file's refine.candidates and refine.screen_iterations (common/fields.hpp).
  template <class Self, class Visit>
  static void fields(Self& o, Visit&& visit) {
    visit("candidates", o.candidates, Range<int>{1, 1000000});
    visit("screen_iterations", o.iterations, Range<int>{0, 1000000});
  }
};

// How the coarse search walks the grasp sequences (beyond the paper; docs/mppi.md). Exhaustive:
// MPPI on every sequence. Beam: stage k = 1 … L − 1 runs `prefix_iterations` MPPI iterations
// on every k-step prefix that extends a survivor of stage k − 1 (scored by its robust cost
// after its k steps, on the coarse search's systems) and keeps the `beam_width` lowest; the
// final stage is the exhaustive search (successive halving, screening and refinement included)
// over the full sequences that extend the survivors, each warm-started from its prefix's
// control. All sequences must have one length L. When no stage would prune, the beam search
// is the exhaustive one.
struct SequenceSearch {
  enum class Kind { kExhaustive, kBeam } kind = Kind::kExhaustive;
  int beam_width = 4;
  int prefix_iterations = 10;

  // Valid ranges (the task file's grasps.beam_width and grasps.beam_iterations).
  static constexpr Range<int> kBeamWidthRange{1, 100000};
  static constexpr Range<int> kPrefixIterationsRange{1, 1000000};
};

struct PlannerOptions {
  MppiOptions mppi;
  GaussNewtonOptions refine;
  CandidateScreening screening;
  SequenceSearch search;
  // The threads, the processes and the termination condition (OMPL-style: a time limit, a flag
  // that another thread or a signal handler sets, combined with ||) of the whole plan, the one
  // place they are set: every solver the planner runs gets them. When the condition stops the
  // plan, the best result so far is returned and PlannerSummary::status says why. Processes
  // that plan together (mpirun, docs/scaling.md) each call plan() with the same task and
  // options: the coarse search splits the sequences over them, the refinement its systems, and
  // every process returns the same summary (wall-clock times aside).
  Execution execution;
};

// Progress of a plan, for a terminal.
struct PlannerEvent {
  // kPrefixDone: MPPI on a prefix of the beam search is done.
  enum class Kind {
    kCoarseDone,
    kRefineIteration,
    kScreened,
    kSequenceDone,
    kPrefixDone
  } kind = Kind::kRefineIteration;
  int sequence = 0;  // index into PlanningTask::sequences (kPrefixDone: the first with that prefix)
  int num_sequences = 0;
  // kCoarseDone and kPrefixDone: how many MPPI runs of this round (or stage) are done, of how many.
  int searched = 0;
  int to_search = 0;
  int prefix_length = 0;  // kPrefixDone: steps of the prefix, a beam stage of `num_stages`
  int num_stages = 0;
  int candidate = 0;  // for kScreened: rank of the sequence's MPPI cost among the candidates
  int num_candidates = 0;
  GaussNewtonIteration iteration;  // for kRefineIteration; for kScreened its iteration count
  double sequence_cost = 0.0;      // for kCoarseDone and kPrefixDone (MPPI cost) and kSequenceDone
  double validation_cost = std::numeric_limits<double>::quiet_NaN();  // kScreened: on held-out systems
  double best_cost = 0.0;
  double elapsed_seconds = 0.0;
  double round_seconds = 0.0;  // kCoarseDone and kPrefixDone: since this round (stage) began
};
using PlannerCallback = std::function<void(const PlannerEvent&)>;

// One round of ensemble growth: the systems refined over, and the held-out cost of the plan on
// a fresh validation draw before and after that refinement (kept: lower after).
struct EnsembleGrowth {
  int systems = 0;
  double validation_before = 0.0;
  double validation_after = 0.0;
  bool kept = false;
};

struct SequenceOutcome {
  GraspSequence sequence;
  // Its steps' durations (the task's fixed ones, or the coarse search's choice) and their time
  // term (PlanningTask::timeCost), which every cost below includes.
  std::vector<double> durations;
  double time_cost = 0.0;
  Eigen::VectorXd theta;
  double initial_cost = 0.0;  // of the zero control
  double cost = 0.0;          // after the last stage run on this sequence
  bool coarse = false;        // MPPI ran on it
  MppiSummary mppi;
  bool refined = false;  // Gauss–Newton ran on it (maybe only the screening's iterations)
  GaussNewtonSummary refine;
  // Mean cost on the held-out validation systems of the control kept (NaN: not validated).
  double validation_cost = std::numeric_limits<double>::quiet_NaN();
  // With early stopping, the held-out cost of the starting control and of every iterate after
  // it; `kept_iteration` is the one kept (0: the starting control). Without, the last.
  std::vector<double> validation_costs;
  int kept_iteration = 0;
  // The rounds of ensemble growth tried on it (PlanningTask::growth_ratio).
  std::vector<EnsembleGrowth> growth;
};

// One stage of the beam search: the prefixes searched and the ones kept.
struct BeamStage {
  int length = 0;  // steps of its prefixes
  int iterations = 0;
  std::vector<GraspSequence> prefixes;  // in the order of their first sequence
  std::vector<double> costs;            // MPPI's, per prefix
  std::vector<int> kept;                // indices into `prefixes`, ascending
  double seconds = 0.0;
};

struct PlannerSummary {
  std::vector<SequenceOutcome> sequences;  // every sequence refined, in task order
  int chosen = -1;                         // index of the best
  // The beam search's prefix stages (empty for the exhaustive search); the final stage's
  // sequences are those in `sequences` with `coarse` set.
  std::vector<BeamStage> beam;
  double coarse_seconds = 0.0;
  double refine_seconds = 0.0;
  double total_seconds = 0.0;
  double rollout_mass_steps = 0.0;  // mass points × steps × rollouts in the coarse search
  double dt = 0.0;                  // s, the time step of the search's and refinement's rollouts
  // How the plan ended (OMPL's PlannerStatus): kCompleted (searched and refined to the end) or
  // the termination condition's stop.
  Termination status = Termination::kCompleted;
  std::string message;  // how it ended, in words: "interrupted", "time limit reached", …
  // Numerical faults met on the way (diverged samples or trial steps) and found in the
  // chosen plan's nominal rollout (torn, folded, collapsed, too fast), one line each.
  std::vector<std::string> warnings;
  // The chosen plan against the robot's limits, checked on its nominal rollout at every
  // simulation step: the arms that run it, every violation and the largest excess of each
  // kind (0: met, NaN: not a limit of the task).
  ArmAssignment arms;
  std::vector<LimitViolation> limit_violations;
  std::array<double, kLimitKinds> limit_excess{};
  // Whether the plan ran to the end (the plan file's "complete").
  [[nodiscard]] bool complete() const { return status == Termination::kCompleted; }
  [[nodiscard]] bool hasResult() const { return chosen >= 0; }
  [[nodiscard]] const SequenceOutcome& best() const { return sequences.at(static_cast<std::size_t>(chosen)); }
};

// Algorithm 1: MPPI on every sequence from a zero control, then Gauss–Newton warm-started
// from the MPPI control of the sequence with the lowest MPPI cost, or of the best of the
// screened candidates (CandidateScreening). With mppi.iterations == 0
// every sequence is refined from a zero control instead (the paper's "gradient based
// optimization starting from a zero guess") and the best is kept.
PlannerSummary plan(const PlanningTask& task, const PlannerOptions& options,
                    const PlannerCallback& callback = {});

}  // namespace dloplan
