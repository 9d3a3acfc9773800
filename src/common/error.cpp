#include "dloplan/common/error.hpp"

#include <cstdio>
#include <cstdlib>

namespace dloplan {

InputError::InputError(std::string field, std::string problem)
    : std::runtime_error(field.empty() ? problem : field + ": " + problem),
      field_(std::move(field)),
      problem_(std::move(problem)) {}

void assertionFailed(const char* condition, const char* file, int line, const char* message) {
  std::fprintf(stderr, "dloplan: internal error: %s (%s) at %s:%d\n", message, condition, file, line);
  std::abort();
}

}  // namespace dloplan
