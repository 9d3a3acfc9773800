#pragma once

// Implementation detail: the float32 rollout kernel of BatchRollout, compiled twice (portable and AVX-512)
// from rollout_kernel.inc and chosen at run time. Plain data only across this boundary: no
// Eigen type and no inline library template may be shared between the two builds, since
// their instruction sets differ.

namespace dloplan::kernel {

// Lanes per block: 16 floats fill one AVX-512 register, two AVX2 ones.
inline constexpr int kLanes = 16;
// Grippers per grasp step (one, or two for bimanual work).
inline constexpr int kMaxStepGrippers = 2;

// What the grippers do during one time step (the same for every lane).
struct StepInfo {
  int grippers = 0;
  int point[kMaxStepGrippers] = {0, 0};
  int coefficient[2][3] = {{0, 0, 0}, {0, 0, 0}};  // index of a0 of (gripper, channel) in θ
  float s = 0.0F;                                  // position inside the cubic piece
  int grasp = -1;  // at the first time step of grasp step k: k (its grippers' start is recorded)
};

struct Shared {
  int masses = 0;
  int steps = 0;
  float h = 0.0F;    // Δt
  float h_m = 0.0F;  // Δt / m
  float stiffness = 0.0F;
  float smoothing2 = 0.0F;
  bool fold = true;
  float stretch_damping = 0.0F;            // c, N·s/m; 0: the term is not compiled in
  const float* rest_lengths = nullptr;     // per edge
  const float* damping_weights = nullptr;  // per interior node: 2 β / l̄; null: no bending damping
  const StepInfo* schedule = nullptr;      // per time step
};

// One block of kLanes lanes; every array is [index][lane].
struct Lanes {
  float* x;  // displacement from the initial position
  float* y;
  float* vx;
  float* vy;
  const float* edge_x;  // per edge: initial x_{e+1} − x_e
  const float* edge_y;
  const float* rest_curvature;  // per interior node
  const float* bend_weights;    // per interior node: 2 α / l̄ (α is the lane's own)
  const float* friction;        // [kLanes]: μ, the lane's own
  const float* coefficients;    // per θ entry
  float* scratch;               // 2 masses + 4 (masses − 1) rows of kLanes
  double* sums;                 // [4][kLanes]: Σ|v|², Σ|Δv|², Σ|u|², Σρ over the run
  // Null, or [grasp step][gripper][x_p, y_p, x_q, y_q][kLanes]: the displacements of each
  // grasped pair at its grasp (for the limits' terms, which follow the frame from there).
  float* grasp_starts = nullptr;
};

// κ = 2 (a × b) / (|a||b| + a·b) as the kernel evaluates it (same operations, same order, no
// contraction), for the rest curvature of the initial shape.
inline float kernelCurvature(float ax, float ay, float bx, float by) {
  const float a_len2 = ax * ax + ay * ay;
  const float a_len = a_len2 * (1.0F / __builtin_sqrtf(a_len2));
  const float b_len2 = bx * bx + by * by;
  const float b_len = b_len2 * (1.0F / __builtin_sqrtf(b_len2));
  const float cross = ax * by - ay * bx;
  const float dot = ax * bx + ay * by;
  return 2.0F * cross / (a_len * b_len + dot);
}

namespace portable {
void simulate(const Shared& shared, const Lanes& lanes);
}
namespace avx512 {
void simulate(const Shared& shared, const Lanes& lanes);
}

}  // namespace dloplan::kernel
