#pragma once

// How many members an aggregate has (the largest brace-initialization from values convertible
// to anything that compiles), to check that a struct's field list (common/fields.hpp) has them
// all: a member left out of it would not be read from the task file, validated or sent to the
// other processes.

#include <cstddef>

namespace dloplan::test {

struct AnyMember {
  template <class T>
  operator T() const;  // NOLINT(google-explicit-constructor): unevaluated only
};

template <class T, class... Members>
constexpr std::size_t memberCount() {
  if constexpr (requires { T{Members{}..., AnyMember{}}; }) {
    return memberCount<T, Members..., AnyMember>();
  } else {
    return sizeof...(Members);
  }
}

// How many fields the struct's field list visits.
template <class T>
std::size_t fieldCount() {
  std::size_t count = 0;
  const T value{};
  T::fields(value, [&](const char* /*name*/, const auto&... /*value and range*/) { ++count; });
  return count;
}

}  // namespace dloplan::test
