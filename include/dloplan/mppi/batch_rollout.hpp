#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <vector>

#include "dloplan/problem/robust_problem.hpp"

namespace dloplan {

namespace kernel {
struct StepInfo;  // src/mppi/rollout_kernel.hpp
}  // namespace kernel

// Float32 rollouts of many controls over the whole ensemble at once: the coarse search's hot
// loop (docs/results.md). The batch is (control sample × system) pairs,
// stored as structure of arrays with the batch innermost, in blocks of 16 lanes that the
// compiler turns into SIMD registers. Costs accumulate on the fly (no trajectory is stored),
// in double per lane; the physics and the objective are those of the double-precision
// reference (RobustProblem), term by term. A lane whose state becomes non-finite costs +inf.
class BatchRollout {
 public:
  // Which build of the kernel runs: the best this CPU supports, or a given one (for tests;
  // kAvx512 on a CPU without AVX-512 falls back to kPortable).
  enum class Kernel { kAuto, kPortable, kAvx512 };

  explicit BatchRollout(const RobustProblem& problem, Kernel kernel = Kernel::kAuto);
  ~BatchRollout();
  BatchRollout(const BatchRollout&);
  BatchRollout& operator=(const BatchRollout&);
  BatchRollout(BatchRollout&&) noexcept;
  BatchRollout& operator=(BatchRollout&&) noexcept;

  [[nodiscard]] int parameterCount() const { return parameters_; }
  [[nodiscard]] int numSystems() const { return systems_; }
  [[nodiscard]] const ControlSchedule& schedule() const { return schedule_; }

  // costs(k) = mean over the systems of the robust cost of control thetas.col(k), +inf when
  // any of its rollouts diverges. Independent of `threads`. `systems` > 0 evaluates on the
  // first `systems` systems only (MPPI's early iterations); each of their lanes gets the same
  // bits as in a full evaluation.
  void evaluate(const Eigen::MatrixXf& thetas, Eigen::VectorXd& costs, int threads = 0,
                int systems = 0) const;

  // Final positions of every (sample, system) pair, for tests: positions[k * systems + i].
  void finalPositions(const Eigen::MatrixXf& thetas, std::vector<Eigen::Matrix2Xd>& positions) const;

  // "avx512" or "portable": the build of the kernel this instance runs.
  [[nodiscard]] const char* kernelName() const { return avx512_ ? "avx512" : "portable"; }
  // Whether this CPU can run the AVX-512 build.
  static bool cpuHasAvx512();

  // Mass points × steps simulated per control sample (for mass-steps/s), on `systems` systems
  // (0: all).
  [[nodiscard]] double massStepsPerSample(int systems = 0) const;

 private:
  struct Block;
  // Lanes [first_lane, first_lane + lanes) of the (sample × system) pairs over the first
  // `systems` systems.
  void runBlock(const Eigen::MatrixXf& thetas, int systems, int first_lane, int lanes, double* lane_costs,
                std::vector<Eigen::Matrix2Xd>* positions) const;
  [[nodiscard]] int usedSystems(int systems) const;
  // The grasp frames' displacements since their grasp, Σ h·u of sample `sample`'s twists,
  // after every time step at which the position terms are evaluated (the same for all the
  // sample's systems): [evaluation][gripper], kMaxStepGrippers per evaluation. `boxes` gets
  // the bounding box of each gripper's evaluated displacements per grasp step:
  // [step][gripper], kMaxStepGrippers per step.
  struct FramePaths {
    std::vector<Eigen::Vector2d> displacements;
    std::vector<Eigen::AlignedBox2d> boxes;
  };
  void frameDisplacements(const Eigen::MatrixXf& thetas, int sample, FramePaths& out) const;
  // Σ of the position terms of lane l of a block, whose grasped pairs started at `starts` and
  // then moved along `paths` (its sample's). A step whose paths keep clear of every position
  // residual (LimitTerms::clearThroughout) adds nothing and is not evaluated.
  [[nodiscard]] double positionCost(const FramePaths& paths, int system, const float* starts, int l) const;

  bool avx512_ = false;
  // Shared by all lanes.
  int masses_ = 0;
  int systems_ = 0;
  int parameters_ = 0;
  float dt_ = 0.0F;
  float stiffness_ = 0.0F;
  float inv_mass_ = 0.0F;
  float smoothing2_ = 0.0F;
  float stretch_damping_ = 0.0F;
  std::vector<float> rest_lengths_;     // per edge
  std::vector<float> damping_weights_;  // 2 β / l̄_i per interior node; empty without bending damping
  ObjectiveWeights weights_;
  std::vector<double> target_;  // 2N, interleaved
  ControlSchedule schedule_;
  std::vector<kernel::StepInfo> steps_;  // what the grippers do at each time step
  // With position limits: the powers of s at each time step, for the grasp frames' paths.
  std::vector<std::array<double, ControlSchedule::kCoefficients>> powers_;
  // Per system.
  // The kernel stores each mass's displacement from its initial position (small numbers, so
  // float keeps its precision) and the initial edges separately; the rest curvature is the
  // initial shape's in the kernel's own float arithmetic, so that the initial state is an
  // exact float equilibrium as it is a double one.
  std::vector<std::vector<float>> rest_curvature_;  // [system][node]
  std::vector<std::vector<float>> bend_weights_;    // [system][node]: 2 α / l̄, α the system's own
  std::vector<float> friction_;                     // [system]: μ
  std::vector<std::vector<float>> initial_edges_;   // [system][2(N−1)], interleaved
  std::vector<Eigen::Matrix2Xd> initial_x_;         // [system]
  // The limits' terms, in double outside the kernel: the grasp frames' paths from their grasp
  // (recorded by the kernel) and θ, and the rates from θ alone.
  LimitTerms limits_;
};

}  // namespace dloplan
