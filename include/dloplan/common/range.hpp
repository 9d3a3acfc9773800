#pragma once

#include <limits>

namespace dloplan {

// The values an option may take, both ends included. Said once, beside its Options struct,
// and used both by the struct's isValid and by the task reader (whose messages quote it).
template <class T>
struct Range {
  T min;
  T max;
  [[nodiscard]] constexpr bool contains(T value) const { return value >= min && value <= max; }
};

// [min, ∞) for a real option.
constexpr Range<double> atLeast(double min) {
  return {min, std::numeric_limits<double>::infinity()};
}

}  // namespace dloplan
