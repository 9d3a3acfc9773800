#pragma once

// The coarse search over several processes (docs/scaling.md): which sequences a process runs
// in a round, and the exchange that gives every process every sequence's MPPI result.

#include <span>
#include <vector>

#include "dloplan/common/process_group.hpp"
#include "dloplan/mppi/mppi.hpp"

namespace dloplan::detail {

// The sequences of `alive` that process `rank` of `size` runs: every size-th, from its rank.
// Static, so that it never depends on timing; round robin, so that sequences of one kind
// (listed together) spread over the processes.
std::vector<int> sequencesOf(std::span<const int> alive, int rank, int size);

// One sequence's MPPI after a round, as the process that ran it has it.
struct CoarseResult {
  int sequence = 0;
  MppiState state;
  MppiSummary summary;
};

// Collective: every process gives the results of the sequences it ran this round and gets
// those of every process, ordered by sequence.
std::vector<CoarseResult> exchangeCoarseResults(const ProcessGroup& group,
                                                const std::vector<CoarseResult>& mine);

}  // namespace dloplan::detail
