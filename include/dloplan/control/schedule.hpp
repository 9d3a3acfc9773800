#pragma once

#include <Eigen/Core>
#include <Eigen/SparseCore>
#include <array>
#include <vector>

#include "dloplan/control/parametrization.hpp"
#include "dloplan/model/step.hpp"

namespace dloplan {

// One grasp step: the grasp points held at once (one gripper, or two for bimanual work).
// Point p holds masses (p, p + 1).
struct GraspStep {
  std::vector<int> points;
  friend bool operator==(const GraspStep&, const GraspStep&) = default;
};
using GraspSequence = std::vector<GraspStep>;

// Controls as the paper's piecewise cubics, one per gripper, channel (vx, vy, ω) and piece:
// inside a step at local time τ, piece j = ⌊τH/duration⌋, s = τH/duration − j and
// u = a0 + a1 s + a2 s² + a3 s³. θ stacks the coefficients in the order
// [step][gripper][channel][piece][a0..a3], the plan file's order.
//
// The schedule also maps time steps to grasp steps: step k runs for its duration T_k (a whole
// number of time steps; one for every step, or each its own: docs/limits.md), the next starts
// at once, and an optional settle time with no grasp ends the trajectory.
//
// From rest (`from_rest`): every gripper starts and ends each grasp step at rest, and its twist
// is continuous from piece to piece, so that the grippers' accelerations are finite
// (docs/limits.md). Such controls are a subspace, θ = B φ (parametrization()); the solvers move
// θ only inside it.

// How a sequence's grasp steps become time steps and controls, besides the steps' durations:
// the task's (PlanningTask::schedule_settings), and a plan's schedule is the task's with the
// plan's own pieces and settle (Plan::schedule).
struct ScheduleSettings {
  int pieces = 2;          // cubic pieces per grasp step, gripper and channel
  double settle = 0.0;     // s with no grasp after the last step
  bool from_rest = false;  // every step from rest to rest with a continuous twist
  double dt = 1e-3;        // s, the time step
};

class ControlSchedule {
 public:
  static constexpr int kChannels = 3;
  static constexpr int kCoefficients = 4;

  // Throws InputError when a duration or settle is not a whole number of time steps, or
  // pieces < 1. `durations` has one entry per step.
  ControlSchedule(GraspSequence sequence, std::vector<double> durations, const ScheduleSettings& settings);
  // Every step `duration` long.
  ControlSchedule(GraspSequence sequence, double duration, const ScheduleSettings& settings);
  // The same with the settings spelled out (tests, benchmarks).
  ControlSchedule(GraspSequence sequence, std::vector<double> durations, int pieces, double dt,
                  double settle = 0.0, bool from_rest = false)
      : ControlSchedule(std::move(sequence), std::move(durations),
                        ScheduleSettings{pieces, settle, from_rest, dt}) {}
  ControlSchedule(GraspSequence sequence, double duration, int pieces, double dt, double settle = 0.0,
                  bool from_rest = false)
      : ControlSchedule(std::move(sequence), duration, ScheduleSettings{pieces, settle, from_rest, dt}) {}

  [[nodiscard]] const GraspSequence& sequence() const { return sequence_; }
  [[nodiscard]] int numSteps() const { return static_cast<int>(sequence_.size()); }
  [[nodiscard]] int numGrippers(int step) const {
    return static_cast<int>(sequence_[static_cast<std::size_t>(step)].points.size());
  }
  [[nodiscard]] const ScheduleSettings& settings() const { return settings_; }
  [[nodiscard]] int pieces() const { return settings_.pieces; }
  // Step k's duration T_k in seconds, all of them, and whether they are all one.
  [[nodiscard]] double duration(int step) const { return durations_[static_cast<std::size_t>(step)]; }
  [[nodiscard]] const std::vector<double>& durations() const { return durations_; }
  [[nodiscard]] bool uniformDurations() const;
  [[nodiscard]] double settle() const { return settings_.settle; }
  [[nodiscard]] double dt() const { return settings_.dt; }
  [[nodiscard]] bool fromRest() const { return settings_.from_rest; }
  // Step k's first time step (k = numSteps(): where the grasping ends) and its time steps.
  [[nodiscard]] int stepStart(int step) const { return step_starts_[static_cast<std::size_t>(step)]; }
  [[nodiscard]] int stepLength(int step) const { return stepStart(step + 1) - stepStart(step); }
  // The largest number of time steps that divides every step's length.
  [[nodiscard]] int commonStepDivisor() const { return common_divisor_; }
  [[nodiscard]] int numTimeSteps() const { return step_starts_.back() + settle_steps_; }
  [[nodiscard]] double finalTime() const { return numTimeSteps() * settings_.dt; }

  // Size of θ and the index of a0 of one cubic.
  [[nodiscard]] int parameterCount() const { return parameter_count_; }
  [[nodiscard]] int offset(int step, int gripper, int channel, int piece) const;

  // The controls the solvers move (θ = B φ): from rest, the subspace; else the identity.
  [[nodiscard]] const ControlParametrization& parametrization() const { return parametrization_; }

  // Where time step t (0 <= t < numTimeSteps()) falls: grasp step (−1 while settling), its
  // time step inside the grasp step, piece, and s ∈ [0, 1) inside the piece.
  struct Instant {
    int step = -1;
    int local = 0;
    int piece = 0;
    double s = 0.0;
  };
  [[nodiscard]] Instant at(int t) const;

  // The grippers' commands at time step t under θ; returns how many (0 while settling).
  int commands(int t, const Eigen::VectorXd& theta, std::array<GripperCommand, kMaxGrippers>& out) const;

  // du/dθ at time step t: (3 × grippers) × parameterCount(), gripper g's (vx, vy, ω) in rows
  // 3g..3g+2. Zero while settling.
  [[nodiscard]] Eigen::MatrixXd twistJacobian(int t) const;

  // du/dθ at t is sparse: twist channel c of gripper g is Σ_k s^k θ[offset(step, g, c, piece) + k].
  [[nodiscard]] static std::array<double, kCoefficients> powers(double s) {
    return {1.0, s, s * s, s * s * s};
  }

 private:
  void setTiming();  // step_starts_ and common_divisor_ from durations_ (checked)

  GraspSequence sequence_;
  ScheduleSettings settings_;
  std::vector<int> step_offsets_;  // θ offset of each step's first gripper
  std::vector<double> durations_;
  std::vector<int> step_starts_;  // numSteps() + 1 time steps
  int common_divisor_ = 1;
  int settle_steps_ = 0;
  int parameter_count_ = 0;
  ControlParametrization parametrization_;
};

// Longest trajectory, in time steps (about 28 hours at Δt = 1 ms).
inline constexpr int kMaxTimeSteps = 100'000'000;

// Controls made for steps of `from` seconds that move the grippers along the same paths in steps
// of `to` seconds: the coefficients are velocities over the step's normalized time, so θ·from/to.
[[nodiscard]] inline Eigen::VectorXd retimedControls(const Eigen::VectorXd& theta, double from, double to) {
  return theta * (from / to);
}

// Whether `seconds` is a whole number of time steps of `dt` (to 1e-6 of a step per step).
[[nodiscard]] bool isWholeTimeSteps(double seconds, double dt);
// Whole number of time steps in `seconds`, or InputError naming `field`.
int wholeTimeSteps(double seconds, double dt, const char* field);

}  // namespace dloplan
