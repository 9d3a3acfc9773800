// The after-plan check: every limit on a plan's nominal rollout, and the largest excess per kind.
#include "dloplan/problem/limits.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include "dloplan/common/error.hpp"
#include "dloplan/control/gripper_path.hpp"
#include "problem/limit_geometry.hpp"

namespace dloplan {

using detail::segmentsCross;

namespace {
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
}  // namespace

std::vector<LimitViolation> checkLimits(const Dynamics& integrator, const Rod& rod, const RodState& initial,
                                        const ControlSchedule& schedule, const Eigen::VectorXd& theta,
                                        const RobotLimits& limits, const ArmAssignment& assignment) {
  std::vector<LimitViolation> found;
  if (!limits.any()) return found;
  const double dt = schedule.dt();
  // An open violation per gripper of the active step and kind (pair kinds: on gripper 0).
  struct Open {
    bool active = false;
    LimitViolation v;
  };
  std::array<std::array<Open, kLimitKinds>, kMaxGrippers> open{};
  std::array<Eigen::Vector2d, kMaxGrippers> last_position{};
  std::array<Eigen::Vector2d, kMaxGrippers> last_velocity{};
  std::array<double, kMaxGrippers> last_theta{};
  std::array<Eigen::Vector2d, kMaxGrippers> position_now{};
  std::array<int, kMaxGrippers> point_now{};
  const auto cleanTime = [dt](int t) {
    return std::stod(fmt::format("{:.15g}", t * dt));
  };

  const auto close = [&](int g, LimitKind kind) {
    Open& o = open[static_cast<std::size_t>(g)][static_cast<std::size_t>(kind)];
    if (o.active) found.push_back(o.v);
    o.active = false;
  };
  // Extends or closes gripper's open violation of `kind` with its excess at this visit.
  const auto note = [&](const GripperVisit& at, LimitKind kind, double excess, double value, double limit,
                        int gripper, int arm) {
    Open& o = open[static_cast<std::size_t>(gripper)][static_cast<std::size_t>(kind)];
    if (!(excess > 0.0)) {
      close(gripper, kind);
      return;
    }
    const double time = cleanTime(at.t);
    if (!o.active) {
      o.active = true;
      o.v = LimitViolation{};
      o.v.kind = kind;
      o.v.step = at.step;
      o.v.gripper = gripper;
      o.v.point = point_now[static_cast<std::size_t>(gripper)];
      o.v.arm = arm;
      o.v.start_time = time;
      o.v.time = time;
      o.v.excess = excess;
      o.v.value = value;
      o.v.limit = limit;
      o.v.position = position_now[static_cast<std::size_t>(gripper)];
    } else if (excess > o.v.excess + 1e-9 * std::abs(o.v.excess)) {
      // Worse beyond rounding: a constant excess is reported where it starts.
      o.v.time = time;
      o.v.excess = excess;
      o.v.value = value;
      o.v.position = position_now[static_cast<std::size_t>(gripper)];
    }
    o.v.end_time = time;
    if (kind == LimitKind::kMinGripperDistance || kind == LimitKind::kMaxGripperDistance ||
        kind == LimitKind::kCrossing)
      o.v.other_point = point_now[1];
  };
  const auto armOf = [&](int step, int g) {
    return assignment.empty() ? -1
                              : assignment.arms[static_cast<std::size_t>(step)][static_cast<std::size_t>(g)];
  };

  walkGrippers(integrator, rod, initial, schedule, theta, [&](const GripperVisit& v) {
    const auto g = static_cast<std::size_t>(v.gripper);
    if (v.grasp) {
      for (int kind = 0; kind < kLimitKinds; ++kind) close(v.gripper, static_cast<LimitKind>(kind));
      last_velocity[g].setZero();
    }
    point_now[g] = v.point;
    position_now[g] = v.position;
    if (!limits.workspace.empty()) {
      const double d = distanceOutside(limits.workspace, v.position);
      note(v, LimitKind::kWorkspace, d, d, 0.0, v.gripper, -1);
    }
    if (const int a = armOf(v.step, v.gripper); a >= 0) {
      const Arm& arm = limits.arms[static_cast<std::size_t>(a)];
      const double e = reachExcess(arm, v.position);
      note(v, LimitKind::kReach, e, (v.position - arm.base).norm(), arm.max_reach, v.gripper, a);
    }
    if (!v.grasp) {
      const Eigen::Vector2d velocity = (v.position - last_position[g]) / dt;
      if (limits.max_speed) {
        const double speed = velocity.norm();
        note(v, LimitKind::kSpeed, speed - *limits.max_speed, speed, *limits.max_speed, v.gripper, -1);
      }
      if (limits.max_angular_speed) {
        const double omega = std::abs(v.theta - last_theta[g]) / dt;
        note(v, LimitKind::kAngularSpeed, omega - *limits.max_angular_speed, omega, *limits.max_angular_speed,
             v.gripper, -1);
      }
      if (limits.max_acceleration) {
        double a = (velocity - last_velocity[g]).norm() / dt;
        if (v.release) a = std::max(a, velocity.norm() / dt);  // and then to rest
        note(v, LimitKind::kAcceleration, a - *limits.max_acceleration, a, *limits.max_acceleration,
             v.gripper, -1);
      }
      last_velocity[g] = velocity;
    }
    if (v.gripper == 1) {
      const double distance = (position_now[1] - position_now[0]).norm();
      if (limits.min_gripper_distance) {
        note(v, LimitKind::kMinGripperDistance, *limits.min_gripper_distance - distance, distance,
             *limits.min_gripper_distance, 0, -1);
      }
      if (limits.max_gripper_distance) {
        note(v, LimitKind::kMaxGripperDistance, distance - *limits.max_gripper_distance, distance,
             *limits.max_gripper_distance, 0, -1);
      }
      const int a0 = armOf(v.step, 0);
      const int a1 = armOf(v.step, 1);
      if (a0 >= 0 && a1 >= 0) {
        const bool crossing = segmentsCross(limits.arms[static_cast<std::size_t>(a0)].base, position_now[0],
                                            limits.arms[static_cast<std::size_t>(a1)].base, position_now[1]);
        // A crossing has no size: its excess is 1 while it lasts.
        note(v, LimitKind::kCrossing, crossing ? 1.0 : 0.0, 0.0, 0.0, 0, a0);
      }
    }
    last_position[g] = v.position;
    last_theta[g] = v.theta;
    if (v.release) {
      // The pair kinds belong to the step: they close with its last gripper.
      for (int kind = 0; kind < kLimitKinds; ++kind) {
        const auto k = static_cast<LimitKind>(kind);
        if (k != LimitKind::kMinGripperDistance && k != LimitKind::kMaxGripperDistance &&
            k != LimitKind::kCrossing)
          close(v.gripper, k);
      }
      if (v.gripper + 1 == schedule.numGrippers(v.step)) {
        close(0, LimitKind::kMinGripperDistance);
        close(0, LimitKind::kMaxGripperDistance);
        close(0, LimitKind::kCrossing);
      }
    }
  });
  // A diverged rollout ends without a release.
  for (int g = 0; g < kMaxGrippers; ++g) {
    for (int kind = 0; kind < kLimitKinds; ++kind) close(g, static_cast<LimitKind>(kind));
  }
  std::stable_sort(found.begin(), found.end(), [](const LimitViolation& a, const LimitViolation& b) {
    if (a.kind != b.kind) return static_cast<int>(a.kind) < static_cast<int>(b.kind);
    if (a.start_time != b.start_time) return a.start_time < b.start_time;
    if (a.step != b.step) return a.step < b.step;
    return a.gripper < b.gripper;
  });
  return found;
}

std::array<double, kLimitKinds> largestExcess(const std::vector<LimitViolation>& violations,
                                              const RobotLimits& limits) {
  std::array<double, kLimitKinds> out{};
  const auto set = [&](LimitKind kind, bool present) {
    out[static_cast<std::size_t>(kind)] = present ? 0.0 : kNaN;
  };
  set(LimitKind::kWorkspace, !limits.workspace.empty());
  set(LimitKind::kReach, !limits.arms.empty());
  set(LimitKind::kSpeed, limits.max_speed.has_value());
  set(LimitKind::kAngularSpeed, limits.max_angular_speed.has_value());
  set(LimitKind::kAcceleration, limits.max_acceleration.has_value());
  set(LimitKind::kMinGripperDistance, limits.min_gripper_distance.has_value());
  set(LimitKind::kMaxGripperDistance, limits.max_gripper_distance.has_value());
  set(LimitKind::kCrossing, limits.arms.size() > 1);
  for (const LimitViolation& v : violations) {
    double& slot = out[static_cast<std::size_t>(v.kind)];
    slot = std::max(slot, v.excess);
  }
  return out;
}

}  // namespace dloplan
