#include "dloplan/control/random_controls.hpp"

#include <random>

namespace dloplan {

Eigen::MatrixXf randomSmoothControls(const ControlSchedule& schedule, int count, unsigned seed, float scale) {
  std::mt19937 rng(seed);
  std::normal_distribution<float> normal;
  Eigen::MatrixXf thetas(schedule.parameterCount(), count);
  for (int k = 0; k < count; ++k) {
    for (int step = 0; step < schedule.numSteps(); ++step) {
      for (int g = 0; g < schedule.numGrippers(step); ++g) {
        for (int c = 0; c < ControlSchedule::kChannels; ++c) {
          const float size = c < 2 ? scale : 6.0F * scale;
          for (int j = 0; j < schedule.pieces(); ++j) {
            for (int a = 0; a < ControlSchedule::kCoefficients; ++a) {
              thetas(schedule.offset(step, g, c, j) + a, k) =
                  size * normal(rng) / (1.0F + static_cast<float>(a));
            }
          }
        }
      }
    }
  }
  return thetas;
}

}  // namespace dloplan
