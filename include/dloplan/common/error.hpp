#pragma once

#include <stdexcept>
#include <string>

namespace dloplan {

// Something a user supplied (a file, an option, a public API argument) is wrong. `field`
// names it as the user wrote it ("rod.friction", "--every", "controls[1][0][2]"); what()
// is one line: "<field>: <problem>".
class InputError : public std::runtime_error {
 public:
  InputError(std::string field, std::string problem);
  [[nodiscard]] const std::string& field() const noexcept { return field_; }
  [[nodiscard]] const std::string& problem() const noexcept { return problem_; }  // what() after the field

 private:
  std::string field_;
  std::string problem_;
};

// Programmer errors: a broken invariant inside the library. Always checked (cheap checks
// only; never inside the per-mass inner loops).
[[noreturn]] void assertionFailed(const char* condition, const char* file, int line, const char* message);

}  // namespace dloplan

#define DLOPLAN_ASSERT(condition, message) \
  ((condition) ? static_cast<void>(0) : ::dloplan::assertionFailed(#condition, __FILE__, __LINE__, message))
