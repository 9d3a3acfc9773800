#include "dloplan/control/gripper_path.hpp"

#include <array>
#include <cmath>

#include "dloplan/control/rollout.hpp"

namespace dloplan {

namespace {

// `angle` shifted by a multiple of 2π to lie within π of `previous`.
double unwrap(double angle, double previous) {
  return previous + std::remainder(angle - previous, 2.0 * M_PI);
}

}  // namespace

double graspFrameDirection(const Eigen::Matrix2Xd& x, int p) {
  const Eigen::Vector2d d = x.col(p + 1) - x.col(p);
  return std::atan2(d.y(), d.x());
}

bool walkGrippers(const Dynamics& integrator, const Rod& rod, const RodState& initial,
                  const ControlSchedule& schedule, const Eigen::VectorXd& theta, const GripperVisitor& visit,
                  RolloutHealth* health) {
  const int steps = schedule.numSteps();
  std::array<double, kMaxGrippers> previous{};  // unwrapped θ of the active step's grippers
  const auto visitStep = [&](int k, int t, const Eigen::Matrix2Xd& x, bool grasp, bool release) {
    const GraspStep& step = schedule.sequence()[static_cast<std::size_t>(k)];
    for (std::size_t g = 0; g < step.points.size(); ++g) {
      GripperVisit v;
      v.step = k;
      v.gripper = static_cast<int>(g);
      v.point = step.points[g];
      v.t = t;
      v.grasp = grasp;
      v.release = release;
      v.position = graspFramePosition(x, v.point);
      const double raw = graspFrameDirection(x, v.point);
      v.theta = grasp ? raw : unwrap(raw, previous[g]);
      previous[g] = v.theta;
      visit(v);
    }
  };
  const auto observer = [&](int t, const RodState& state, std::span<const GripperCommand> /*commands*/) {
    // The step under way at t (steps once the grasping is over) and whether t begins it.
    const int k = t < schedule.stepStart(steps) ? schedule.at(t).step : steps;
    const bool begins = t == schedule.stepStart(k);
    if (begins && k >= 1) visitStep(k - 1, t, state.x, false, true);
    if (k < steps) visitStep(k, t, state.x, begins, false);
  };
  return simulateRollout(integrator, rod, initial, schedule, theta, observer, health).diverged;
}

}  // namespace dloplan
