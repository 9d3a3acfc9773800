// The limits' names, and the distances of a point outside the workspace and beyond an arm's reach.
#include "dloplan/problem/limits.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include "dloplan/common/error.hpp"
#include "dloplan/control/gripper_path.hpp"
#include "problem/limit_geometry.hpp"

namespace dloplan {

using detail::polygonExcess;
using detail::sectorShape;
using detail::SectorShape;

const char* limitKindName(LimitKind kind) {
  switch (kind) {
    case LimitKind::kWorkspace:
      return "workspace";
    case LimitKind::kReach:
      return "reach";
    case LimitKind::kSpeed:
      return "speed";
    case LimitKind::kAngularSpeed:
      return "angular_speed";
    case LimitKind::kAcceleration:
      return "acceleration";
    case LimitKind::kMinGripperDistance:
      return "min_gripper_distance";
    case LimitKind::kMaxGripperDistance:
      return "max_gripper_distance";
    case LimitKind::kCrossing:
      return "crossing";
  }
  return "limit";
}

const char* limitKindField(LimitKind kind) {
  switch (kind) {
    case LimitKind::kWorkspace:
      return "limits.workspace";
    case LimitKind::kReach:
    case LimitKind::kCrossing:
      return "limits.arms";
    case LimitKind::kSpeed:
      return "limits.max_speed";
    case LimitKind::kAngularSpeed:
      return "limits.max_angular_speed";
    case LimitKind::kAcceleration:
      return "limits.max_acceleration";
    case LimitKind::kMinGripperDistance:
      return "limits.min_gripper_distance";
    case LimitKind::kMaxGripperDistance:
      return "limits.max_gripper_distance";
  }
  return "limits";
}

double distanceOutside(const std::vector<Eigen::Vector2d>& polygon, const Eigen::Vector2d& p) {
  if (polygon.empty() || polygonExcess(polygon, p, nullptr) <= 0.0) return 0.0;
  double best = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < polygon.size(); ++i) {
    const Eigen::Vector2d& a = polygon[i];
    const Eigen::Vector2d& b = polygon[(i + 1) % polygon.size()];
    const double s = std::clamp((p - a).dot(b - a) / (b - a).squaredNorm(), 0.0, 1.0);
    best = std::min(best, (a + s * (b - a) - p).norm());
  }
  return best;
}

double reachExcess(const Arm& arm, const Eigen::Vector2d& p) {
  const Eigen::Vector2d r = p - arm.base;
  const double d = r.norm();
  double excess = std::max(d - arm.max_reach, arm.min_reach - d);
  if (arm.sector && d > 0.0) {
    const SectorShape s = sectorShape(*arm.sector);
    const double off = std::abs(std::remainder(std::atan2(r.y(), r.x()) - s.middle, 2.0 * M_PI));
    excess = std::max(excess, arm.max_reach * (off - s.half));
  }
  return excess;
}

}  // namespace dloplan
