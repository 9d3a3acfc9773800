#pragma once

// Internal: isValid from a struct's field list (dloplan/common/fields.hpp).

#include <fmt/format.h>

#include <limits>
#include <string>

#include "dloplan/common/fields.hpp"

namespace dloplan {

// "must be between 1 and 20", "must be >= 0", "must be positive": what `range` asks for.
template <class T>
std::string rangeText(const Range<T>& range) {
  const bool unbounded = std::numeric_limits<T>::has_infinity
                             ? range.max == std::numeric_limits<T>::infinity()
                             : range.max == std::numeric_limits<T>::max();
  if (range.above_min && range.min == T{0} && unbounded) return "must be positive";
  if (unbounded) return fmt::format("must be {} {}", range.above_min ? ">" : ">=", range.min);
  return fmt::format("must be {} {} and {}", range.above_min ? "above" : "between", range.min, range.max);
}

namespace detail {
// validFields' visitor: the first field outside its range.
struct RangeCheck {
  std::string* error = nullptr;
  bool valid = true;
  void operator()(const char* /*name*/, const auto& /*value*/) {}  // no range: any value
  template <class T>
  void operator()(const char* name, const T& value, const Range<T>& range) {
    if (!valid || range.contains(value)) return;
    valid = false;
    if (error != nullptr) *error = fmt::format("{}: {}, got {}", name, rangeText(range), value);
  }
};
}  // namespace detail

// Whether every option of `options` lies in its range; when not, false and `*error` (if given)
// says "field: must be ..., got v" for the first that does not.
template <class Options>
bool validFields(const Options& options, std::string* error) {
  detail::RangeCheck check{error};
  Options::fields(options, check);
  return check.valid;
}

}  // namespace dloplan
