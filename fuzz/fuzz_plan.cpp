// libFuzzer target: the plan parser (dloplan::parsePlan) on arbitrary bytes, and the round trip
// of every plan it accepts through planToJson.

#include <cstdint>

#include "dloplan/io/plan.hpp"
#include "fuzz_common.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace dloplan;
  fuzz::expectOnlyInputErrors([&] {
    const Plan plan = parsePlan(fuzz::asText(data, size));
    if (!plan.theta.allFinite()) fuzz::finding("a non-finite coefficient in an accepted plan");
    // A written plan reads back exactly: simulate and evaluate run what plan wrote.
    Plan back;
    try {
      back = parsePlan(planToJson(plan));
    } catch (const InputError& e) {
      std::fprintf(stderr, "dloplan fuzz finding: a written plan does not read back: %s\n", e.what());
      std::abort();
    }
    if (back.sequence != plan.sequence || back.durations != plan.durations || back.pieces != plan.pieces ||
        back.settle != plan.settle || back.complete != plan.complete || back.theta != plan.theta ||
        planStatsToJson(back.stats) != planStatsToJson(plan.stats))
      fuzz::finding("a plan changed on the round trip through planToJson");
  });
  return 0;
}
