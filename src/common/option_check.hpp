#pragma once

// What the Options structs' isValid share: a message naming the field.

#include <fmt/format.h>

#include <string>

#include "dloplan/common/range.hpp"

namespace dloplan::detail {

// Sets `*error` (when given) to "field: what" and returns false, for isValid to return.
inline bool invalidOption(std::string* error, const char* field, const std::string& what) {
  if (error != nullptr) *error = fmt::format("{}: {}", field, what);
  return false;
}

template <class T>
std::string outside(const Range<T>& range) {
  return fmt::format("must be between {} and {}", range.min, range.max);
}

}  // namespace dloplan::detail
