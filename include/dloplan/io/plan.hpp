#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "dloplan/control/schedule.hpp"
#include "dloplan/planner/planner.hpp"
#include "dloplan/problem/limits.hpp"

namespace dloplan {

struct Task;

// What the planner records of one sequence it searched (a plan's "stats.sequences").
struct SequenceStats {
  int index = 0;  // into the task's list of sequences
  GraspSequence sequence;
  double initial_cost = 0.0;                 // of the starting control
  double cost = 0.0;                         // after the last stage run on it
  std::optional<MppiSummary> mppi;           // when MPPI ran on it
  std::optional<GaussNewtonSummary> refine;  // when Gauss–Newton ran on it (linear_solver_seconds
                                             // is not written)
  std::optional<double> validation_cost;     // on the held-out systems
  // With early stopping (more than one entry): the held-out cost of every iterate, and the
  // one kept.
  std::vector<double> validation_costs;
  int kept_iteration = 0;
  std::vector<EnsembleGrowth> growth;  // the rounds of ensemble growth tried on it
  // When the task decides durations: the steps' durations tried last and their time term
  // (included in the costs above).
  std::vector<double> durations;
  std::optional<double> time_cost;
};

// What `dloplan replan` adds (a plan's "stats.replan", docs/files.md).
struct ReplanStats {
  int after = 0;  // steps of the earlier plan that had run
  bool search = false;
  bool flipped = false;                   // the observation was listed from the rope's other end
  std::string velocity;                   // "at rest" or "from the earlier frame"
  double observed_rms_to_expected = 0.0;  // m
  double perturbation_std = 0.0;          // rad, of the ensemble around the observation
  double dt = 0.0;                        // s, the replan's rollouts' (the plan runs at the task's)
  int systems = 0;                        // of the replan's ensemble
  double rest_perturbation_std = 0.0;     // rad, of its copies' rest shapes (σ_ρ in use)
};

// The planner's record in a plan file ("stats", docs/files.md): costs after each stage, the
// solvers' summaries, timings, the systems and the memory. Times are NaN where not recorded
// (--reproducible) and are written as null, as are costs that are not finite.
struct PlanStats {
  double cost = 0.0;                  // of the plan
  std::optional<double> coarse_cost;  // MPPI's, when it ran on the chosen sequence
  std::optional<CostTerms> terms;     // Gauss–Newton's final terms, when it refined the chosen one
  int chosen = -1;                    // index of the chosen sequence in the task's list
  double coarse_seconds = 0.0;
  double refine_seconds = 0.0;
  double total_seconds = 0.0;
  double rollout_mass_steps = 0.0;
  std::optional<int> threads;    // left out with --reproducible
  std::optional<int> processes;  // under mpirun; left out with --reproducible
  std::uint64_t seed = 0;
  int systems = 0;
  int refine_systems = 0;
  int validation_systems = 0;
  std::string version;
  std::vector<std::string> warnings;
  std::vector<SequenceStats> sequences;            // the sequences searched, in task order
  std::vector<BeamStage> beam;                     // the beam search's prefix stages (docs/mppi.md)
  std::optional<double> memory_estimate_bytes;     // null with --reproducible
  std::optional<std::uint64_t> memory_peak_bytes;  // null with --reproducible or unmeasured
  std::optional<ReplanStats> replan;
  // With limits: the chosen plan's largest excess of each of the task's kinds of limit on its
  // nominal rollout ("workspace", "speed", ...; 0: met), in LimitKind order.
  std::vector<std::pair<std::string, double>> limit_excess;
};

// A plan: the grasp sequence and the piecewise-cubic controls of every gripper
// (docs/files.md). `theta` is in ControlSchedule order.
struct Plan {
  GraspSequence sequence;
  // Each step's duration, s: written as one "duration" when they are all one (the format
  // before durations were a decision), else as "durations".
  std::vector<double> durations;
  int pieces = 1;
  std::optional<double> settle;  // absent: the task's grasps.settle
  Eigen::VectorXd theta;
  bool complete = true;
  // Which arm of the task's limits.arms runs each gripper of each step, by name; empty: the
  // task has no arms (or the plan was written without them, then they are assigned again).
  std::vector<std::vector<std::string>> arms;
  std::optional<PlanStats> stats;  // the planner's record; absent in a plan written by hand

  // The schedule to run this plan under `task` (its dt and rod); throws InputError when
  // the plan does not fit the task (grasp points outside the rod, a duration not a whole
  // number of time steps).
  [[nodiscard]] ControlSchedule schedule(const Task& task) const;
  // The arms that run it under `task`: the plan's own, by name, or assigned on the task's rope
  // when the plan names none. Throws InputError for a name the task lacks or a sequence no
  // arm can execute.
  [[nodiscard]] ArmAssignment armAssignment(const Task& task) const;
};

// The plan of the best sequence of a planner run, with the costs, the solvers' summaries and
// the timings under "stats" (docs/files.md).
// With `reproducible`, every wall-clock time ("…seconds") and both memory numbers are written
// as null and the thread count left out, so that the same task and seed give a byte-identical
// file.
struct PlanMemory {
  double estimate_bytes = 0.0;              // estimatePlanMemory's
  std::optional<std::uint64_t> peak_bytes;  // measured, where the system says
};
Plan makePlan(const PlannerSummary& summary, const PlanningTask& task, int threads, bool reproducible = false,
              const PlanMemory& memory = {});

// Reads a plan file. Its "stats" are informational: a field there that is missing or not of
// its type reads as absent (NaN, empty), never as an error; an empty or absent "stats" reads
// as none.
Plan parsePlan(std::string_view json_text);
Plan loadPlan(const std::filesystem::path& path);
std::string planToJson(const Plan& plan);
// The "stats" object of a plan file, as JSON text (`{}` for none), e.g. for Python's dict.
std::string planStatsToJson(const std::optional<PlanStats>& stats);

}  // namespace dloplan
