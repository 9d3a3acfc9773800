#pragma once

// One list of a struct's fields, written once beside its members (as Drake's
// Serialize(Archive*)). A struct with one has
//
//   template <class Self, class Visit>
//   static void fields(Self& self, Visit&& visit);
//
// that calls visit(name, self.member) for every member, in order, or, for an option,
// visit(name, self.member, range) with the values it may take. `Self` is the struct or a const
// one, so that the same list is read from and written to. The name is the task file's key.
// Users: the struct's isValid (validFields below), the task reader (io/json_reader.hpp,
// readFields), the messages between processes (common/distributed.hpp, putFields/getFields) and
// the plan file's stats. A new field is then one line of the list.

#include <fmt/format.h>

#include <string>
#include <type_traits>

#include "dloplan/common/range.hpp"

namespace dloplan {

// "must be between 1 and 20", "must be >= 0", "must be positive": what `range` asks for.
template <class T>
std::string rangeText(const Range<T>& range) {
  if (range.above_min && range.min == T{0} && range.max == std::numeric_limits<T>::infinity())
    return "must be positive";
  if (range.max == std::numeric_limits<T>::max() || range.max == std::numeric_limits<T>::infinity())
    return fmt::format("must be {} {}", range.above_min ? ">" : ">=", range.min);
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
