#pragma once

// The commands a user runs (plan, replan, simulate, evaluate, calibrate, export), as the CLI and
// the Python module both run them. Each is a request, the command's options with a validate()
// that holds every check of them, and an outcome: the result, a status and the warnings. The CLI
// and the module are adapters: they read their inputs (files, arrays), fill a request, run it and
// report the outcome, so that a check exists once and both refuse the same input with the same
// message. Errors are InputError naming the request's field as the Python keyword spells it
// ("perturbation_std"); the CLI names its option instead ("--perturbation-std").

#include <atomic>
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "dloplan/common/process_group.hpp"
#include "dloplan/io/evaluation_file.hpp"
#include "dloplan/io/export.hpp"
#include "dloplan/io/plan.hpp"
#include "dloplan/io/task.hpp"
#include "dloplan/io/trajectory.hpp"
#include "dloplan/planner/memory.hpp"
#include "dloplan/planner/planner.hpp"
#include "dloplan/planner/replan.hpp"
#include "dloplan/refine/calibration.hpp"

namespace dloplan {

// How a command ended.
enum class CommandStatus {
  kDone,         // the result is complete
  kTimeLimit,    // stopped at the time limit: the result is the best so far, marked incomplete
  kInterrupted,  // stopped by the caller (Ctrl-C): the best so far, where there is one
  kFailed,       // no result (`error` says why): e.g. every rollout diverged
};

// What every outcome has besides its result.
struct CommandOutcome {
  CommandStatus status = CommandStatus::kDone;
  std::string error;                  // why there is no result; empty when there is one
  std::vector<std::string> warnings;  // one line each, "simulate: ..." (no program name)
  [[nodiscard]] bool hasResult() const { return error.empty(); }
};

// A seed as a task file holds it (robust.seed): a whole number from 0 to 2^53, which survives a
// round trip through JSON. The problem text for `got`, which is out of range or no such number.
inline constexpr std::uint64_t kMaxSeed = std::uint64_t{1} << 53;
std::string seedProblem(const std::string& got);

// ---- plan (Algorithm 1) and replan ------------------------------------------------------------

struct PlanRequest {
  std::optional<std::uint64_t> seed;  // of the perturbed systems; default: the task's robust.seed
  std::optional<double> time_limit;   // s: the best plan so far after it; default: none
  int threads = 0;                    // 0: all cores
  bool reproducible = false;          // no wall-clock times or thread count in the plan
  void validate() const;
};

// How a caller watches and stops a plan. `progress` gets each planner event with the planning
// task it belongs to (its sequences name the event's sequence).
struct PlanControl {
  std::function<void(const PlannerEvent&, const PlanningTask&)> progress;
  const std::atomic<bool>* interrupt = nullptr;  // set: stop at the next check (Ctrl-C)
  const ProcessGroup* processes = nullptr;       // all run the planner (docs/scaling.md); null: one
  std::string task_source;  // where the task came from (a file), named with its fields in errors
};

struct PlanOutcome : CommandOutcome {
  std::optional<Plan> plan;  // with hasResult()
  PlannerSummary summary;
  MemoryEstimate memory;
};

// The task's planning problem under the request's seed.
PlanningTask planningTask(const Task& task, const PlanRequest& request);
// Validates, refuses a plan that would not fit in the memory here (InputError naming the field
// to lower, with `control.task_source`), and plans with the task's solver settings.
PlanOutcome runPlan(const Task& task, const PlanRequest& request, const PlanControl& control);

struct ReplanRequest {
  int after = 0;                           // grasp steps of the plan that have run
  RopeObservation observation;             // "observed": where the camera saw the rope then
  bool search = false;                     // also re-choose the remaining grasp points
  std::optional<double> perturbation_std;  // rad, around the observed rope; default: ReplanOptions'
  bool thorough = false;                   // the task's budget, not a replan's (ReplanOptions::thorough)
  PlanRequest run;
  void validate() const;  // the options; `after` and the observation against the plan, in prepareReplan
};

// A replan up to the planning: the observed rope and the problem of the remaining steps.
struct PreparedReplan {
  ReplanRequest request;
  Task task;           // the plan's, under the request's seed
  Task observed_task;  // the same with the observed rope as its initial and nominal shape
  ObservedRope observed{NominalRope(Eigen::Matrix2Xd()), false, 0.0};
  RemainingPlan remaining;
  ReplanOptions options;
  PlanningTask original;  // the plan's problem
  PlanningTask next;      // of the remaining steps from the observed rope
  ReplanStats stats;
};
// Validates and places the observation (InputError naming "after", "observed" or "previous").
PreparedReplan prepareReplan(const Task& task, const Plan& plan, const ReplanRequest& request);
// The outcome's plan carries `prepared.stats` under "stats".
PlanOutcome runReplan(const PreparedReplan& prepared, const PlanControl& control);

// ---- simulate, evaluate, export ----------------------------------------------------------------

struct SimulateRequest {
  int every = 1;  // record every k-th time step (the first and last always)
  void validate() const;
};
struct SimulateOutcome : CommandOutcome {
  Trajectory trajectory;  // up to its last finite frame when it diverged (status kFailed)
};
SimulateOutcome runSimulate(const Task& task, const Plan& plan, const SimulateRequest& request);

struct EvaluateRequest {
  int systems = 32;  // new perturbed ropes
  std::optional<std::uint64_t> seed;
  std::optional<double> perturbation_std;       // rad; default: the task's robust.perturbation_std
  std::optional<double> rest_perturbation_std;  // rad; default: the task's robust.rest_perturbation_std
  std::optional<double> material_std;           // default: the task's robust.bending_std, friction_std
  std::string placement;                        // "rigid_fit" or "from_start"; empty: the task's
  double tolerance = 0.01;                      // m: the RMS a success is within
  bool sweep = false;                           // also over perturbation sizes 1e-4 ... 0.2 rad
  int threads = 0;
  void validate() const;
};
struct EvaluateOutcome : CommandOutcome {
  EvaluationReport report;
};
EvaluateOutcome runEvaluate(const Task& task, const Plan& plan, const EvaluateRequest& request);

struct ExportRequest {
  double rate = 100.0;  // Hz
  void validate() const;
};
struct ExportOutcome : CommandOutcome {
  GripperExport exported;  // with hasResult(): a robot never gets a motion the model could not follow
};
// The warnings include the task's limits that the plan's rollout breaks.
ExportOutcome runExport(const Task& task, const Plan& plan, const ExportRequest& request);

// ---- calibrate ----------------------------------------------------------------------------------

struct CalibrateRequest {
  std::vector<std::string> trials;  // trial files (docs/closed_loop.md, "Calibration")
  std::vector<std::string> fit = {"bending_stiffness", "friction"};  // rod parameters
  double noise = 1e-3;                                               // m: the camera's
  std::optional<double> time_limit;  // s: the fit so far after it, marked incomplete
  // The options (CalibrationOptions::isValid holds their ranges); runCalibrate checks the
  // parameters against the task's rod too.
  void validate() const;
};
struct CalibrateOutcome : CommandOutcome {
  CalibrationSummary summary;
  std::vector<int> flipped;  // per trial file: frames listed from the rope's other end (reversed)
};
// Reads the trials (errors name the file) and fits the task's rod to them; `interrupt` set
// (Ctrl-C) stops the fit as the time limit does (status kInterrupted, the fit so far).
CalibrateOutcome runCalibrate(const Task& task, const CalibrateRequest& request,
                              const std::atomic<bool>* interrupt = nullptr);

}  // namespace dloplan
