#pragma once

// The grasp frames of a rollout: where each gripper of each grasp step is at every simulation
// step, from its grasp to its release (docs/export.md). The export and the limit checks walk it.

#include <Eigen/Core>
#include <functional>

#include "dloplan/control/schedule.hpp"
#include "dloplan/model/dynamics.hpp"
#include "dloplan/model/health.hpp"

namespace dloplan {

// The grasp frame of point p in positions x: the midpoint of masses p and p + 1, and the
// direction of x_{p+1} − x_p.
inline Eigen::Vector2d graspFramePosition(const Eigen::Matrix2Xd& x, int p) {
  return 0.5 * (x.col(p) + x.col(p + 1));
}
double graspFrameDirection(const Eigen::Matrix2Xd& x, int p);

// What the walk tells a visitor: gripper `gripper` of grasp step `step` at simulation step t,
// its grasp frame (θ unwrapped from the grasp on), whether t is its grasp or release instant.
struct GripperVisit {
  int step = 0;
  int gripper = 0;
  int point = 0;
  int t = 0;
  bool grasp = false;
  bool release = false;
  Eigen::Vector2d position = Eigen::Vector2d::Zero();
  double theta = 0.0;
};
using GripperVisitor = std::function<void(const GripperVisit&)>;

// Rolls θ out and visits every gripper of every grasp step at every simulation step from its
// grasp (the step's first instant) to its release (its last), the release of step k before the
// grasp of step k + 1 at their shared instant. Returns whether the rollout diverged.
bool walkGrippers(const Dynamics& integrator, const Rod& rod, const RodState& initial,
                  const ControlSchedule& schedule, const Eigen::VectorXd& theta, const GripperVisitor& visit,
                  RolloutHealth* health = nullptr);

}  // namespace dloplan
