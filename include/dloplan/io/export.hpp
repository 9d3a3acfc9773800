#pragma once

// Gripper trajectories for a robot: the grasp frame of every gripper of every grasp step,
// sampled at a chosen rate, with grasp and release events (docs/export.md).

#include <Eigen/Core>
#include <filesystem>
#include <string>
#include <vector>

#include "dloplan/control/schedule.hpp"
#include "dloplan/io/task.hpp"
#include "dloplan/model/dynamics.hpp"
#include "dloplan/model/health.hpp"
#include "dloplan/model/rod.hpp"
#include "dloplan/problem/limits.hpp"

namespace dloplan {

struct GripperSample {
  enum class Event { kNone, kGrasp, kRelease };
  double time = 0.0;  // s, a whole number of simulation steps
  int time_step = 0;  // the simulation step, time = time_step · dt
  Event event = Event::kNone;
  Eigen::Vector2d position = Eigen::Vector2d::Zero();  // m, midpoint of the grasped pair
  double theta = 0.0;  // rad, direction of x_{p+1} − x_p, unwrapped continuously within the grasp
};

// One gripper of one grasp step, from its grasp to its release.
struct GripperMotion {
  int step = 0;               // grasp step
  int gripper = 0;            // index within the step: 0, or 1 for the second gripper of a bimanual step
  int point = 0;              // grasp point p: the gripper holds masses p and p + 1
  double grasp_time = 0.0;    // s
  double release_time = 0.0;  // s
  std::vector<GripperSample> samples;  // first: the grasp, last: the release
};

struct GripperExport {
  double rate = 0.0;                    // Hz, as asked
  double dt = 0.0;                      // s, the simulation step
  double final_time = 0.0;              // s, end of the plan (settle time included)
  bool diverged = false;                // the rollout became non-finite; the motions stop there
  RolloutHealth health;                 // how far the nominal rollout strayed from the model
  std::vector<GripperMotion> grippers;  // in step order, gripper 0 before 1
};

// Rolls θ out under the schedule (the nominal rope) and samples every gripper's grasp frame at
// the simulation steps nearest to the multiples of 1/rate, the grasp and release instants always
// included. Throws InputError naming `rate_field` unless 0 < rate <= 1/dt.
GripperExport exportGrippers(const Dynamics& integrator, const Rod& rod, const RodState& initial,
                             const ControlSchedule& schedule, const Eigen::VectorXd& theta, double rate,
                             const std::string& rate_field = "rate");

enum class ExportFormat { kCsv, kJson };
// By the extension of `path` (.csv or .json), or InputError naming `field`.
ExportFormat exportFormatFor(const std::filesystem::path& path, const std::string& field = "output");

// CSV: header time,gripper,step,point,event,x,y,theta; one row per sample, ordered by time,
// then step, then gripper; event is empty, "grasp" or "release".
std::string exportToCsv(const GripperExport& exported);
// JSON: rate, dt, final_time, units, frame, grippers (each with its samples) and events.
std::string exportToJson(const GripperExport& exported);

}  // namespace dloplan
