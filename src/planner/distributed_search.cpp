#include "planner/distributed_search.hpp"

#include <algorithm>

#include "common/distributed.hpp"

namespace dloplan::detail {

namespace {

// Every field of MppiState and MppiSummary travels. These mirrors have the fields packed
// below; when one of the structs gains a field, its size changes and the build stops here,
// before the processes could silently disagree: add the field to pack() and unpack().
struct StateFields {
  Eigen::VectorXd mean, best;
  double best_cost;
  int iterations_done;
};
struct SummaryFields {
  MppiTermination termination;
  std::string message;
  std::vector<double> best_cost, mean_cost, effective_samples;
  double initial_cost, final_cost, seconds, mass_steps;
  long long samples, diverged;
  int early_iterations, early_systems;
};
static_assert(sizeof(MppiState) == sizeof(StateFields),
              "MppiState changed: update the coarse search's message");
static_assert(sizeof(MppiSummary) == sizeof(SummaryFields),
              "MppiSummary changed: update the coarse search's message");

void pack(ByteWriter& out, const CoarseResult& r) {
  out.put(r.sequence);
  out.put(r.state.mean);
  out.put(r.state.best);
  out.put(r.state.best_cost);
  out.put(r.state.iterations_done);
  const MppiSummary& s = r.summary;
  out.put(s.termination);
  out.put(s.message);
  out.put(s.best_cost);
  out.put(s.mean_cost);
  out.put(s.effective_samples);
  out.put(s.initial_cost);
  out.put(s.final_cost);
  out.put(s.seconds);
  out.put(s.mass_steps);
  out.put(s.samples);
  out.put(s.diverged);
  out.put(s.early_iterations);
  out.put(s.early_systems);
}

void unpack(ByteReader& in, CoarseResult& r) {
  in.get(r.sequence);
  in.get(r.state.mean);
  in.get(r.state.best);
  in.get(r.state.best_cost);
  in.get(r.state.iterations_done);
  MppiSummary& s = r.summary;
  in.get(s.termination);
  in.get(s.message);
  in.get(s.best_cost);
  in.get(s.mean_cost);
  in.get(s.effective_samples);
  in.get(s.initial_cost);
  in.get(s.final_cost);
  in.get(s.seconds);
  in.get(s.mass_steps);
  in.get(s.samples);
  in.get(s.diverged);
  in.get(s.early_iterations);
  in.get(s.early_systems);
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
