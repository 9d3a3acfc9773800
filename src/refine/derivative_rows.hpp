#pragma once

// Internal: the row buffers of one system's derivative pass (sensitivity.cpp), each as wide as
// the controls' parameters, in doubles. Said once: the pass allocates them, the memory
// estimate (planner/memory.cpp) counts them.

namespace dloplan::detail {

// Time steps whose rank-update rows are gathered before they are added to the Hessian.
inline constexpr int kStepsPerFlush = 16;

// The position and velocity sensitivities S_x, S_v, now and next: 4 × 2N rows.
constexpr int sensitivityRows(int masses) {
  return 4 * 2 * masses;
}

// The terminal rows: 2 × 2N at the end (the last velocity and the goal).
constexpr int terminalRows(int masses) {
  return 2 * 2 * masses;
}

// The rank-update rows: per gathered step 2N (the running terms), up to N (the folds) and
// `limit_rows` (the limits' grasp-frame residuals), and the terminal rows.
constexpr int rankUpdateRows(int masses, int limit_rows = 0) {
  return kStepsPerFlush * (2 * masses + masses + limit_rows) + terminalRows(masses);
}

}  // namespace dloplan::detail
