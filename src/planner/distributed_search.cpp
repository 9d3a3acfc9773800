#include "planner/distributed_search.hpp"

#include <algorithm>

#include "common/distributed.hpp"

namespace dloplan::detail {

namespace {

// Every field of MppiState and MppiSummary travels: their field lists (common/fields.hpp).
void pack(ByteWriter& out, const CoarseResult& r) {
  out.put(r.sequence);
  out.putFields(r.state);
  out.putFields(r.summary);
}

void unpack(ByteReader& in, CoarseResult& r) {
  in.get(r.sequence);
  in.getFields(r.state);
  in.getFields(r.summary);
}

}  // namespace

std::vector<int> sequencesOf(std::span<const int> alive, int rank, int size) {
  std::vector<int> mine;
  for (std::size_t i = static_cast<std::size_t>(rank); i < alive.size();
       i += static_cast<std::size_t>(size)) {
    mine.push_back(alive[i]);
  }
  return mine;
}

std::vector<CoarseResult> exchangeCoarseResults(const ProcessGroup& group,
                                                const std::vector<CoarseResult>& mine) {
  ByteWriter out;
  out.put(static_cast<long long>(mine.size()));
  for (const CoarseResult& r : mine) pack(out, r);
  const std::vector<std::vector<std::byte>> all = allGather(group, out.bytes());
  std::vector<CoarseResult> results;
  for (const std::vector<std::byte>& bytes : all) {
    ByteReader in(bytes);
    long long count = 0;
    in.get(count);
    for (long long k = 0; k < count; ++k) {
      CoarseResult r;
      unpack(in, r);
      results.push_back(std::move(r));
    }
    DLOPLAN_ASSERT(in.done(), "a coarse-search message is longer than expected");
  }
  std::sort(results.begin(), results.end(),
            [](const CoarseResult& a, const CoarseResult& b) { return a.sequence < b.sequence; });
  return results;
}

}  // namespace dloplan::detail
