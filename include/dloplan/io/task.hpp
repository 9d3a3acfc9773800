#pragma once

#include <Eigen/Core>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "dloplan/control/schedule.hpp"
#include "dloplan/model/rod.hpp"
#include "dloplan/model/stability.hpp"
#include "dloplan/mppi/options.hpp"
#include "dloplan/planner/planner.hpp"
#include "dloplan/problem/ensemble.hpp"
#include "dloplan/problem/limits.hpp"
#include "dloplan/problem/objective.hpp"
#include "dloplan/refine/gauss_newton.hpp"

namespace dloplan {

// How the task file's "grasps" generates the sequences (Task::sequences: the explicit list, or
// all points^sequence_length); its duration, pieces and settle are Task's (PlanningTask's).
struct GraspSettings {
  std::vector<int> points;  // default: 4 evenly spaced including the ends
  int sequence_length = 3;
};

// A planning task as read from a task file, validated, with every default filled in: what
// Algorithm 1 needs (the PlanningTask it is: the rod's `material`, the `nominal` rope and its
// `rest` shape, the `target`, the grasp `sequences` with their `duration`, `pieces` and
// `settle`, `dt`, the `model`, the `ensemble` (the file's "robust"), `refine_systems`,
// `validation_systems`, `early_stopping` and the `weights`; no `velocity` or `warm_starts`: a
// task's rope lies at rest), and what the file says besides.
struct Task : PlanningTask {
  std::string description;
  int num_masses = 20;
  double rest_length = 0.0;  // m, uniform; default: the initial polyline's length / (N − 1)
  Eigen::Matrix2Xd initial;  // N points: the file's, resampled by arc length if needed
  GraspSettings grasps;      // how `sequences` were generated
  MppiOptions mppi;
  GaussNewtonOptions refine;          // gradient_tolerance and max_iterations from the file
  CandidateScreening screening;       // refine.candidates and refine.screen_iterations
  SequenceSearch search;              // grasps.search, beam_width and beam_iterations
  StabilityEstimate stability;        // of the nominal rope at rest
  std::vector<std::string> warnings;  // things worth telling the user; not errors

  // What Algorithm 1 needs from the task, and how its solvers run (on `threads`; 0: all).
  [[nodiscard]] const PlanningTask& planningTask() const { return *this; }
  [[nodiscard]] PlannerOptions plannerOptions(int threads = 0) const;
};

// Throw InputError with the offending field ("rod.friction: must be >= 0, got -1").
Task parseTask(std::string_view json_text);
Task loadTask(const std::filesystem::path& path);

// The task file `task_json` with its rope replaced: `initial` and `rest` set to the given
// polylines (N points each), everything else as written. The task of a rope observed mid-plan.
std::string taskWithRope(std::string_view task_json, const Eigen::Matrix2Xd& initial,
                         const Eigen::Matrix2Xd& rest);

// "rigid_fit" or "from_start", or InputError naming `field`.
Placement readPlacement(const std::string& text, const std::string& field);

// The "4 evenly spaced including the ends" grasp points for a rod of n masses.
std::vector<int> defaultGraspPoints(int num_masses);

}  // namespace dloplan
