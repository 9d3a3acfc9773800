// Which arm runs each gripper of a sequence (docs/limits.md, "Arms").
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

std::optional<ArmAssignment> assignArms(const RobotLimits& limits, const GraspSequence& sequence,
                                        const Eigen::Matrix2Xd& x, std::string* why) {
  ArmAssignment out;
  if (limits.arms.empty()) return out;
  const int arms = static_cast<int>(limits.arms.size());
  for (std::size_t k = 0; k < sequence.size(); ++k) {
    const std::vector<int>& points = sequence[k].points;
    std::array<int, kMaxGrippers> chosen{-1, -1};
    std::array<Eigen::Vector2d, kMaxGrippers> at{};
    for (std::size_t g = 0; g < points.size(); ++g) at[g] = graspFramePosition(x, points[g]);
    // Depth of point g in arm a's reach (>= 0: reachable).
    const auto depth = [&](int a, std::size_t g) {
      return -reachExcess(limits.arms[static_cast<std::size_t>(a)], at[g]);
    };
    double best = -1.0;
    if (points.size() == 1) {
      for (int a = 0; a < arms; ++a) {
        const double d = depth(a, 0);
        if (d >= 0.0 && d > best) {
          best = d;
          chosen[0] = a;
        }
      }
    } else {
      for (int a = 0; a < arms; ++a) {
        for (int b = 0; b < arms; ++b) {
          if (a == b) continue;
          const double d = std::min(depth(a, 0), depth(b, 1));
          if (d < 0.0 || !(d > best)) continue;
          if (segmentsCross(limits.arms[static_cast<std::size_t>(a)].base, at[0],
                            limits.arms[static_cast<std::size_t>(b)].base, at[1]))
            continue;
          best = d;
          chosen = {a, b};
        }
      }
    }
    if (chosen[0] < 0) {
      if (why != nullptr) {
        *why = points.size() == 1
                   ? fmt::format("step {}: grasp point {} at ({:.3g}, {:.3g}) m is out of every arm's reach",
                                 k, points[0], at[0].x(), at[0].y())
                   : fmt::format(
                         "step {}: no two arms reach grasp points {} and {} at ({:.3g}, {:.3g}) and "
                         "({:.3g}, {:.3g}) m without crossing",
                         k, points[0], points[1], at[0].x(), at[0].y(), at[1].x(), at[1].y());
      }
      return std::nullopt;
    }
    out.arms.push_back(chosen);
  }
  return out;
}

}  // namespace dloplan
