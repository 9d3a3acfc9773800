#include "dloplan/mppi/options.hpp"

#include <algorithm>
#include <cmath>

#include "common/field_check.hpp"

namespace dloplan {

bool MppiOptions::isValid(std::string* error) const {
  return validFields(*this, error);
}

int MppiOptions::earlyIterations() const {
  if (iterations <= 1) return 0;
  return std::clamp(static_cast<int>(std::lround(early_fraction * iterations)), 0, iterations - 1);
}

}  // namespace dloplan
