#pragma once

// Algorithm 1's coarse search (beyond the paper: the beam search's prefix stages and
// successive halving's rounds; docs/mppi.md).

#include <algorithm>
#include <vector>

#include "planner/plan_run.hpp"

namespace dloplan::detail {

// MPPI over the task's sequences: the beam search's prefix stages first (SequenceSearch::kBeam),
// then the rounds over the full sequences, pruned between rounds (successive halving). Fills in
// every sequence's outcome, the beam stages, the mass-steps and the coarse time of the summary.
// Returns the sequences that went through every round (after a stop, those that ran), lowest
// MPPI cost first, ties to the later sequence (the paper's c <= c_min); the first is chosen.
std::vector<int> coarseSearch(PlanRun& run);

// With a duration range, the MPPI iterations that every duration level of a sequence gets
// before the sequence keeps one: a third of the run's (at least 1).
inline int durationTrialIterations(const MppiOptions& mppi) {
  return std::max(1, mppi.iterations / 3);
}

// Successive halving's schedule: how many iterations each round gets (one round without it).
std::vector<int> roundIterations(const MppiOptions& mppi, int sequences);

}  // namespace dloplan::detail
