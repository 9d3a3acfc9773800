// libFuzzer target: the task parser (dloplan::parseTask) on arbitrary bytes.

#include <cstdint>

#include "dloplan/io/task.hpp"
#include "fuzz_common.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace dloplan;
  fuzz::expectOnlyInputErrors([&] {
    const Task task = parseTask(fuzz::asText(data, size));
    // What the parser promises of a task it accepts (the planner relies on it).
    if (task.initial.cols() != task.num_masses || task.nominal.cols() != task.num_masses ||
        task.target.cols() != task.num_masses)
      fuzz::finding("a polyline does not have num_masses points");
    if (!task.initial.allFinite() || !task.nominal.allFinite() || !task.target.allFinite())
      fuzz::finding("a non-finite point in an accepted task");
    if (task.sequences.empty()) fuzz::finding("no grasp sequence in an accepted task");
    if (!(task.stability.max_dt > 0.0) || !(task.schedule_settings.dt <= task.stability.max_dt))
      fuzz::finding("an accepted task with an unstable time step");
    for (const GraspSequence& sequence : task.sequences) (void)task.schedule(sequence);
    (void)task.planningTask();
  });
  return 0;
}
