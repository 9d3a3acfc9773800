// Uses the installed library: reads a task and a plan, rolls the plan out on the nominal rope,
// prints how far it ends from the target, and writes the plan's animation.
//
//   consumer TASK.json PLAN.json OUT.html
#include <cmath>
#include <cstdio>
#include <exception>

#include "dloplan/control/rollout.hpp"
#include "dloplan/io/plan.hpp"
#include "dloplan/io/task.hpp"
#include "dloplan/problem/ensemble.hpp"
#include "dloplan/render/animation.hpp"

int main(int argc, char** argv) {
  if (argc != 4) {
    std::fprintf(stderr, "usage: consumer TASK.json PLAN.json OUT.html\n");
    return 2;
  }
  try {
    const dloplan::Task task = dloplan::loadTask(argv[1]);
    const dloplan::Plan plan = dloplan::loadPlan(argv[2]);
    const dloplan::RodSystem rope = dloplan::nominalSystem(task.material, task.rope());
    const dloplan::RolloutResult r =
        dloplan::simulateRollout(task.dynamics(), rope.rod, rope.initial, plan.schedule(task), plan.theta);
    const double rms =
        std::sqrt((r.final_state.x - task.target).squaredNorm() / static_cast<double>(task.num_masses));
    std::printf("dloplan %s: %d masses, %d time steps, diverged %d, final RMS to the target %.6f m\n",
                DLOPLAN_VERSION, task.num_masses, r.steps_taken, r.diverged ? 1 : 0, rms);
    std::printf("final mass 0: %.17g %.17g\n", r.final_state.x(0, 0), r.final_state.x(1, 0));
    dloplan::renderAnimationToFile(task, plan, {}, argv[3]);
    return r.diverged ? 1 : 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "consumer: %s\n", e.what());
    return 1;
  }
}
