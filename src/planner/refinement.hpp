#pragma once

// Algorithm 1's refinement: Gauss–Newton on the coarse search's best sequence, or on the best
// of a few screened candidates (CandidateScreening, beyond the paper; docs/mppi.md), or on
// every sequence when there is no coarse search.

#include <vector>

#include "planner/plan_run.hpp"

namespace dloplan::detail {

// Screens the first candidates of `ranked` (the coarse search's order) with a few Gauss–Newton
// iterations each and refines the winner to the end; sets the summary's chosen sequence.
void screenAndRefine(PlanRun& run, const std::vector<int>& ranked);

// Without a coarse search: every sequence refined from its starting control, the lowest cost
// chosen.
void refineEverySequence(PlanRun& run);

// Ensemble growth on the chosen sequence (PlanningTask::growth_ratio): while its held-out cost is
// more than growth_ratio times its cost, the validation systems join the refined ones and it is
// refined on, kept when a fresh validation draw rates it lower.
void growEnsemble(PlanRun& run);

}  // namespace dloplan::detail
