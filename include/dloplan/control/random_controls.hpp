#pragma once

#include <Eigen/Core>

#include "dloplan/control/schedule.hpp"

namespace dloplan {

// `count` random smooth controls (columns) for `schedule`, for checks of the rollouts: gripper
// speeds of about `scale` m/s and turning rates of about 6 × scale rad/s, with the s^a
// coefficient of each cubic piece scaled by 1 / (1 + a). The same seed gives the same controls.
Eigen::MatrixXf randomSmoothControls(const ControlSchedule& schedule, int count, unsigned seed, float scale);

}  // namespace dloplan
