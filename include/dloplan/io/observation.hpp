#pragma once

#include <filesystem>
#include <string_view>

#include "dloplan/planner/replan.hpp"

namespace dloplan {

// An observation file (docs/files.md): where the camera saw the rope,
//   {"positions": [[x, y], ...], "previous": {"positions": [...], "seconds_before": 0.033}},
// "previous" optional (an earlier frame, for the rope's velocity). Any number of points (at
// least kMinObservedPoints), listed from either end. Refused, naming the field, when it cannot
// be this rope: its length more than 10 % off `rope_length` (m).
inline constexpr int kMinObservedPoints = 5;
RopeObservation parseObservation(std::string_view json_text, double rope_length);
RopeObservation loadObservation(const std::filesystem::path& path, double rope_length);

}  // namespace dloplan
