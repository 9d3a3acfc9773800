// libFuzzer target: what the camera saw, on arbitrary bytes. The same bytes are read as an
// observation (dloplan replan --observed) and as a calibration trial (dloplan calibrate) of a
// fixed small task; an accepted observation is then turned into the model's rope.

#include <cmath>
#include <cstdint>

#include "dloplan/io/observation.hpp"
#include "dloplan/io/task.hpp"
#include "fuzz_common.hpp"

namespace {

const dloplan::Task& smallTask() {
  static const dloplan::Task task = dloplan::parseTask(R"({
    "rod": {"num_masses": 8},
    "initial": [[0.0, 0.0], [0.14, 0.0]],
    "target": [[0.0, 0.01], [0.14, 0.01]],
    "grasps": {"points": [0, 6], "sequence_length": 2, "duration": 0.05}
  })");
  return task;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace dloplan;
  const Task& task = smallTask();
  const double rope_length = task.rest_length * (task.num_masses - 1);
  fuzz::expectOnlyInputErrors([&] {
    const RopeObservation observation = parseObservation(fuzz::asText(data, size), rope_length);
    const ObservedRope observed = observeRope(observation, task.nominal, task.nominal, task.rest_length);
    if (observed.rope.shape.cols() != task.num_masses) fuzz::finding("an observed rope without N masses");
    if (!observed.rope.shape.allFinite() || !std::isfinite(observed.rms_to_expected))
      fuzz::finding("a non-finite observed rope");
    if (observation.previous && !observed.rope.velocity.allFinite())
      fuzz::finding("non-finite velocities from an accepted earlier frame");
  });
  fuzz::expectOnlyInputErrors([&] {
    const TrialFile file = parseTrial(fuzz::asText(data, size), task);
    for (const CalibrationTrial::Frame& frame : file.trial.frames) {
      if (frame.positions.cols() != task.num_masses || !frame.positions.allFinite())
        fuzz::finding("a trial frame without N finite masses");
      if (frame.time_step < 0 || frame.time_step > file.trial.schedule.numTimeSteps())
        fuzz::finding("a trial frame outside its plan");
    }
  });
  return 0;
}
