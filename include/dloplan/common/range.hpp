#pragma once

#include <limits>

namespace dloplan {

// The values an option may take, both ends included unless `above_min` (then min itself is
// not: "positive" is {0, ∞, above_min}). Said once, in the option's struct's field list
// (common/fields.hpp), which its isValid, the task reader and the messages all use.
template <class T>
struct Range {
  T min;
  T max;
  bool above_min = false;
  [[nodiscard]] constexpr bool contains(T value) const {
    return (above_min ? value > min : value >= min) && value <= max;
  }
};

// [min, ∞) for a real option.
constexpr Range<double> atLeast(double min) {
  return {min, std::numeric_limits<double>::infinity()};
}
// (0, ∞).
inline constexpr Range<double> kPositive{0.0, std::numeric_limits<double>::infinity(), true};

}  // namespace dloplan
