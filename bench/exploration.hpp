#pragma once

// Exploratory motions for calibration, shared by the calibration and closed-loop benchmarks: a
// rope dragged by one gripper for 1 s (then 0.3 s at rest), recorded by a camera at 30 Hz with
// Gaussian noise, as a trial of the model's rope. The initial shape is the mean of
// kStillFrames frames of the rope at rest.

#include <Eigen/Core>
#include <cmath>
#include <cstdint>
#include <vector>

#include "dloplan/common/random.hpp"
#include "dloplan/control/rollout.hpp"
#include "dloplan/model/dynamics.hpp"
#include "dloplan/model/polyline.hpp"
#include "dloplan/problem/ensemble.hpp"
#include "dloplan/refine/calibration.hpp"

namespace dloplan::bench {

inline constexpr int kStillFrames = 30;  // frames of the resting rope averaged before a motion

struct ExplorationMotion {
  int point;              // the model's grasp point
  Eigen::Vector3d twist;  // constant (vx, vy, ω) for 1 s
};

// An end dragged sideways, the middle with a turn, the other end back and round (20 masses).
inline std::vector<ExplorationMotion> explorationMotions() {
  return {{0, {0.05, 0.12, 0.0}}, {9, {0.0, 0.1, 0.6}}, {18, {-0.08, 0.06, -1.0}}};
}

// Drags `real` (which has `scale` masses per model edge and its own step `real_dt`) and records
// it as the model's rope of `masses` masses and `rest_length` at step `dt`: the initial shape and
// every frame as the camera sees them.
inline CalibrationTrial recordExploration(const RodSystem& real, double real_dt, int scale, int masses,
                                          double rest_length, double dt, const ExplorationMotion& motion,
                                          double noise, std::uint64_t seed, int index) {
  const NormalStream draws(seed, 55, static_cast<std::uint32_t>(index));
  std::uint32_t draw = 0;
  const auto camera = [&](const Eigen::Matrix2Xd& x) {
    Eigen::Matrix2Xd seen = x;
    for (Eigen::Index i = 0; i < seen.size(); ++i) seen.data()[i] += noise * draws.normal(draw++);
    return asPoints(seen, masses);
  };
  ControlSchedule schedule({GraspStep{{motion.point}}}, 1.0, 1, dt, 0.3);
  Eigen::VectorXd theta = Eigen::VectorXd::Zero(schedule.parameterCount());
  for (int c = 0; c < 3; ++c) theta(schedule.offset(0, 0, c, 0)) = motion.twist(c);
  // The rope at rest before the motion, as the mean of a second of frames: its rest shape is what
  // the fit believes the rope relaxes to, so its noise matters far more than a moving frame's.
  Eigen::Matrix2Xd still = Eigen::Matrix2Xd::Zero(2, masses);
  for (int k = 0; k < kStillFrames; ++k) still += camera(real.initial.x) / kStillFrames;
  CalibrationTrial trial{nominalShape(still, rest_length), schedule, theta, {}};
  const ControlSchedule recorded({GraspStep{{motion.point * scale}}}, 1.0, 1, real_dt, 0.3);
  const int every = static_cast<int>(std::lround(1.0 / 30.0 / real_dt));
  (void)simulateRollout(
      Dynamics::make(ModelSettings{}, real_dt), real.rod, real.initial, recorded, theta,
      [&](int t, const RodState& s, std::span<const GripperCommand> /*commands*/) {
        if (t == 0 || t % every != 0) return;
        trial.frames.push_back({static_cast<int>(std::lround(t * real_dt / dt)), camera(s.x)});
      });
  return trial;
}

}  // namespace dloplan::bench
