#pragma once

#include <filesystem>
#include <string_view>

#include <string>
#include <vector>

#include "dloplan/planner/replan.hpp"
#include "dloplan/refine/calibration.hpp"

namespace dloplan {

// An observation file (docs/files.md): where the camera saw the rope,
//   {"positions": [[x, y], ...], "previous": {"positions": [...], "seconds_before": 0.033}},
// "previous" optional (an earlier frame, for the rope's velocity). Any number of points (at
// least kMinObservedPoints), listed from either end. Refused, naming the field, when it cannot
// be this rope: its length more than 10 % off `rope_length` (m).
inline constexpr int kMinObservedPoints = 5;
RopeObservation parseObservation(std::string_view json_text, double rope_length);
RopeObservation loadObservation(const std::filesystem::path& path, double rope_length);
// The same checks for points from elsewhere (an array from Python): InputError naming `field`.
void checkObservedPoints(const Eigen::Matrix2Xd& points, double rope_length, const std::string& field);

struct Task;
// The observed rope after `after` grasp steps of the plan (θ under `schedule`): its direction
// told by the task's nominal rollout up to then; at `after` 0 the rope is at rest, so the
// observed shape is its rest shape too (an earlier frame is refused, naming `after_field`).
ObservedRope observeAfterSteps(const Task& task, const ControlSchedule& schedule,
                               const Eigen::VectorXd& theta, int after, const RopeObservation& observation,
                               const std::string& after_field);

// A calibration trial file (docs/files.md): what the robot did and what the camera saw,
//   {"initial": [[x, y], ...], "plan": {a plan object}, "observed": [{"time": t, "positions": [...]}, ...]},
// read for the task's rope: the initial shape rebuilt with its rest length (the rope rests
// there), the plan run at the task's Δt, each frame at a whole time step inside the plan and
// resampled to the rope's masses, turned the way the previous frame (or the initial shape)
// lies. `flipped` counts the frames that were listed from the other end.
struct TrialFile {
  CalibrationTrial trial;
  int flipped = 0;
};
TrialFile parseTrial(std::string_view json_text, const Task& task);
TrialFile loadTrial(const std::filesystem::path& path, const Task& task);

// The fit file of `dloplan calibrate` (docs/files.md): `rod` (the task's rod with the fitted
// values, ready to paste), `std`, `identifiable`, `correlation`, `residual_rms`, ...
std::string calibrationToJson(const CalibrationSummary& summary, const std::vector<std::string>& trial_names);

}  // namespace dloplan
