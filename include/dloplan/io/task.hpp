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

struct GraspSettings {
  std::vector<int> points;  // default: 4 evenly spaced including the ends
  int sequence_length = 3;
  double duration = 1.0;                 // s per grasp step
  int pieces = 2;                        // H, cubic pieces per step and channel
  double settle = 0.0;                   // s without grasp after the last step
  std::vector<GraspSequence> sequences;  // explicit list, or all points^sequence_length
};

// A planning task as read from a task file, validated, with every default filled in.
struct Task {
  std::string description;
  RodMaterial material;
  int num_masses = 20;
  double rest_length = 0.0;  // m, uniform; default: the initial polyline's length / (N − 1)
  Eigen::Matrix2Xd initial;  // N points: the file's, resampled by arc length if needed
  Eigen::Matrix2Xd nominal;  // the nominal rope: `initial` rebuilt with the rest length
  Eigen::Matrix2Xd rest;     // `rest` rebuilt the same way; empty: the rope rests in `nominal`
  Eigen::Matrix2Xd target;   // N points
  GraspSettings grasps;
  double dt = 1e-3;
  ModelSettings model;  // "model" and the abstracted model's "abstracted" settings
  EnsembleOptions robust;
  int refine_systems = 0;                                      // robust.refine_systems (0: robust.systems)
  int validation_systems = PlanningTask{}.validation_systems;  // robust.validation_systems
  bool early_stopping = false;                                 // refine.early_stopping
  MppiOptions mppi;
  ObjectiveWeights weights;
  GaussNewtonOptions refine;          // gradient_tolerance and max_iterations from the file
  CandidateScreening screening;       // refine.candidates and refine.screen_iterations
  RobotLimits limits;                 // the robot's limits: terms of the objective (docs/limits.md)
  StabilityEstimate stability;        // of the nominal rope at rest
  std::vector<std::string> warnings;  // things worth telling the user; not errors

  [[nodiscard]] ControlSchedule schedule(const GraspSequence& sequence) const {
    return {sequence, grasps.duration, grasps.pieces, dt, grasps.settle};
  }
  // The integrator of the task's model at its dt.
  [[nodiscard]] Dynamics dynamics() const { return Dynamics::make(model, dt); }
  // The rope as the task describes it: where it lies and the shape it rests in.
  [[nodiscard]] NominalRope rope() const { return {nominal, rest}; }
  // What Algorithm 1 needs from the task, and how its solvers run (on `threads`; 0: all).
  [[nodiscard]] PlanningTask planningTask() const;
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
