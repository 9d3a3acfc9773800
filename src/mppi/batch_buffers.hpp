#pragma once

// Internal: the buffers of the batched rollout (batch_rollout.cpp) in numbers per lane of a
// block and per system. Said once: the rollout allocates them, the memory estimate
// (planner/memory.cpp) counts them.

#include "mppi/rollout_kernel.hpp"

namespace dloplan::detail {

// Numbers per lane of each of a block's buffers (kernel::Lanes; floats unless said).
struct BlockLayout {
  static constexpr int kSums = 4;  // doubles: Σ|v|², Σ|Δv|², Σ|u|², Σρ over the run

  int masses;        // each of x, y, vx, vy
  int edges;         // each of edge_x, edge_y
  int nodes;         // each of rest_curvature, bend_weights
  int parameters;    // the lane's θ
  int scratch;       // the kernel's rows: 2 masses + 4 (masses − 1)
  int grasp_starts;  // with the limits' position terms: [grasp step][gripper][x_p, y_p, x_q, y_q]

  constexpr BlockLayout(int num_masses, int num_parameters, int grasp_steps)
      : masses(num_masses),
        edges(num_masses - 1),
        nodes(num_masses - 2),
        parameters(num_parameters),
        scratch(2 * num_masses + 4 * (num_masses - 1)),
        grasp_starts(grasp_steps * kernel::kMaxStepGrippers * 4) {}

  // Bytes of one lane: the buffers above and the lane's friction.
  [[nodiscard]] constexpr double bytesPerLane() const {
    const double floats =
        4.0 * masses + 2.0 * edges + 2.0 * nodes + 1.0 + parameters + scratch + grasp_starts;
    return floats * sizeof(float) + kSums * sizeof(double);
  }
};

// Bytes kept per system beside the blocks: its initial positions (double), initial edges, rest
// curvature, bending weights and friction (float).
constexpr double batchSystemBytes(int masses) {
  return 2.0 * masses * sizeof(double) + (2.0 * (masses - 1) + 2.0 * (masses - 2) + 1.0) * sizeof(float);
}

}  // namespace dloplan::detail
