#include "dloplan/mppi/options.hpp"

#include <algorithm>
#include <cmath>

#include "common/option_check.hpp"

namespace dloplan {

bool MppiOptions::isValid(std::string* error) const {
  using detail::outside;
  const auto fail = [&](const char* field, const std::string& what) {
    return detail::invalidOption(error, field, what);
  };
  if (!kSamplesRange.contains(samples)) return fail("samples", outside(kSamplesRange));
  if (!kIterationsRange.contains(iterations)) return fail("iterations", outside(kIterationsRange));
  if (!kSigmaRange.contains(sigma)) return fail("sigma", "must be zero or more");
  if (!(lambda > 0.0)) return fail("lambda", "must be positive");
  if (!kPruneKeepRange.contains(prune_keep)) return fail("prune_keep", outside(kPruneKeepRange));
  if (!kPruneRoundsRange.contains(prune_rounds)) return fail("prune_rounds", outside(kPruneRoundsRange));
  if (!kEarlyFractionRange.contains(early_fraction))
    return fail("early_fraction", outside(kEarlyFractionRange));
  if (!kEarlySystemsRange.contains(early_systems)) return fail("early_systems", outside(kEarlySystemsRange));
  return true;
}

int MppiOptions::earlyIterations() const {
  if (iterations <= 1) return 0;
  return std::clamp(static_cast<int>(std::lround(early_fraction * iterations)), 0, iterations - 1);
}

}  // namespace dloplan
