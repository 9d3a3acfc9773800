#include "dloplan/mppi/options.hpp"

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
  return true;
}

}  // namespace dloplan
