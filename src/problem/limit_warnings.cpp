// The after-plan check's warnings, one line per kind of limit exceeded.
#include "dloplan/problem/limits.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include "dloplan/common/error.hpp"
#include "dloplan/control/gripper_path.hpp"

namespace dloplan {

std::vector<std::string> limitWarnings(const std::vector<LimitViolation>& violations,
                                       const RobotLimits& limits, int per_kind) {
  std::vector<std::string> lines;
  std::array<int, kLimitKinds> count{};
  const auto armName = [&](int a) {
    return a >= 0 ? fmt::format("arm \"{}\"", limits.arms[static_cast<std::size_t>(a)].name)
                  : std::string("its arm");
  };
  for (const LimitViolation& v : violations) {
    const auto kind = static_cast<std::size_t>(v.kind);
    if (++count[kind] > per_kind) continue;
    const std::string span = v.start_time == v.end_time
                                 ? ""
                                 : fmt::format(" (from t = {:.3f} to {:.3f} s)", v.start_time, v.end_time);
    const std::string who =
        fmt::format("gripper {} of step {} (point {}) at t = {:.3f} s", v.gripper, v.step, v.point, v.time);
    const std::string pair = fmt::format("grippers 0 and 1 of step {} (points {} and {}) at t = {:.3f} s",
                                         v.step, v.point, v.other_point, v.time);
    switch (v.kind) {
      case LimitKind::kWorkspace:
        lines.push_back(fmt::format("{}: position ({:.4g}, {:.4g}) m is {:.3g} m outside limits.workspace{}",
                                    who, v.position.x(), v.position.y(), v.excess, span));
        break;
      case LimitKind::kReach:
        lines.push_back(
            fmt::format("{}: position ({:.4g}, {:.4g}) m is {:.3g} m out of the reach of {} "
                        "(limits.arms){}",
                        who, v.position.x(), v.position.y(), v.excess, armName(v.arm), span));
        break;
      case LimitKind::kSpeed:
        lines.push_back(
            fmt::format("{}: speed {:.3g} m/s exceeds limits.max_speed {:g}{}", who, v.value, v.limit, span));
        break;
      case LimitKind::kAngularSpeed:
        lines.push_back(fmt::format("{}: angular speed {:.3g} rad/s exceeds limits.max_angular_speed {:g}{}",
                                    who, v.value, v.limit, span));
        break;
      case LimitKind::kAcceleration:
        lines.push_back(fmt::format("{}: acceleration {:.3g} m/s² exceeds limits.max_acceleration {:g}{}",
                                    who, v.value, v.limit, span));
        break;
      case LimitKind::kMinGripperDistance:
        lines.push_back(fmt::format("{}: distance {:.3g} m is below limits.min_gripper_distance {:g}{}", pair,
                                    v.value, v.limit, span));
        break;
      case LimitKind::kMaxGripperDistance:
        lines.push_back(fmt::format("{}: distance {:.3g} m is above limits.max_gripper_distance {:g}{}", pair,
                                    v.value, v.limit, span));
        break;
      case LimitKind::kCrossing:
        lines.push_back(fmt::format("{}: the two arms cross (limits.arms){}", pair, span));
        break;
    }
  }
  for (std::size_t kind = 0; kind < count.size(); ++kind) {
    if (count[kind] > per_kind) {
      const auto k = static_cast<LimitKind>(kind);
      lines.push_back(fmt::format("and {} more {} violations ({})", count[kind] - per_kind, limitKindName(k),
                                  limitKindField(k)));
    }
  }
  return lines;
}

}  // namespace dloplan
