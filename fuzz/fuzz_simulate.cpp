// libFuzzer target: `dloplan simulate` on fuzzed plans. A fixed small valid task (8 masses) and
// the fuzzed bytes as the plan: parse it, fit it to the task, roll it out as simulate does, and
// check that no non-finite number reaches the trajectory (a diverged rollout must say so and
// stop on its last finite frame).

#include <cmath>
#include <cstdint>

#include "dloplan/io/plan.hpp"
#include "dloplan/io/task.hpp"
#include "dloplan/io/trajectory.hpp"
#include "dloplan/problem/ensemble.hpp"
#include "fuzz_common.hpp"

namespace {

// Short enough to keep each run in milliseconds; longer plans are skipped, not failed.
constexpr int kMaxSteps = 3000;

const dloplan::Task& fixedTask() {
  static const dloplan::Task task = dloplan::parseTask(R"({
    "rod": {"num_masses": 8},
    "initial": [[0, 0], [0.02, 0.004], [0.04, 0.006], [0.06, 0.006], [0.08, 0.004], [0.1, 0],
                [0.12, -0.004], [0.14, -0.006]],
    "target": [[0, 0.05], [0.14, 0.05]],
    "dt": 0.001
  })");
  return task;
}

bool finiteFrames(const dloplan::Trajectory& trajectory) {
  for (const dloplan::Trajectory::Frame& frame : trajectory.frames) {
    if (!std::isfinite(frame.time) || !frame.positions.allFinite()) return false;
    for (const dloplan::Trajectory::GripperPose& g : frame.grippers)
      if (!g.position.allFinite() || !std::isfinite(g.angle)) return false;
  }
  return true;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace dloplan;
  const Task& task = fixedTask();
  fuzz::expectOnlyInputErrors([&] {
    const Plan plan = parsePlan(fuzz::asText(data, size));
    const ControlSchedule schedule = plan.schedule(task);
    if (schedule.numTimeSteps() > kMaxSteps) return;
    const RodSystem system = restingSystem(task.material, task.nominal);
    const SymplecticEuler integrator(task.schedule_settings.dt);
    const Trajectory trajectory =
        recordTrajectory(integrator, system.rod, system.initial, schedule, plan.theta, 7);
    if (trajectory.frames.empty()) fuzz::finding("an empty trajectory");
    if (!finiteFrames(trajectory)) fuzz::finding("a non-finite number in the trajectory");
    const double end = schedule.numTimeSteps() * schedule.dt();
    if (!trajectory.diverged && trajectory.frames.back().time != end)
      fuzz::finding("a rollout that did not diverge stopped before the end");
    (void)trajectoryToJson(trajectory);
  });
  return 0;
}
