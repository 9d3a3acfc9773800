#include "dloplan/problem/robust_problem.hpp"

#include <omp.h>

#include <limits>

#include "common/distributed.hpp"
#include "common/threads.hpp"
#include "dloplan/common/error.hpp"
#include "dloplan/control/gripper_path.hpp"

namespace dloplan {

RobustProblem::RobustProblem(std::vector<RodSystem> systems, ControlSchedule schedule, Objective objective,
                             Dynamics integrator, LimitTerms limits)
    : systems_(std::move(systems)),
      schedule_(std::move(schedule)),
      objective_(std::move(objective)),
      integrator_(std::move(integrator)),
      limits_(std::move(limits)) {
  DLOPLAN_ASSERT(!systems_.empty(), "a robust problem needs at least one system");
  DLOPLAN_ASSERT(std::abs(schedule_.dt() - integrator_.dt()) <= 1e-12 * integrator_.dt(),
                 "schedule and integrator disagree on dt");
}

double RobustProblem::SystemResult::cost() const {
  return diverged ? std::numeric_limits<double>::infinity() : terms.total();
}

RobustProblem::SystemResult RobustProblem::evaluateSystem(int system, const Eigen::VectorXd& theta) const {
  DLOPLAN_ASSERT(theta.size() == parameterCount(), "θ does not fit the problem");
  const RodSystem& s = systems_[static_cast<std::size_t>(system)];
  const int n = s.rod.numMasses();
  SystemResult result;
  RodState current = s.initial;
  RodState next(n);
  DynamicsData data(n);
  std::array<GripperCommand, kMaxGrippers> commands{};
  for (int t = 0; t < schedule_.numTimeSteps(); ++t) {
    const int count = schedule_.commands(t, theta, commands);
    const std::span<const GripperCommand> active(commands.data(), static_cast<std::size_t>(count));
    const StepStatus status = integrator_.step(s.rod, current, active, next, data);
    if (status != StepStatus::kOk) {
      result.diverged = true;
      result.status = status;
      break;
    }
    objective_.addRunning(current, next, active, result.terms);
    if (limits_.positionsAt(t) && count > 0) {
      std::array<Eigen::Vector2d, kMaxGrippers> at;
      for (int g = 0; g < count; ++g)
        at[static_cast<std::size_t>(g)] =
            graspFramePosition(next.x, commands[static_cast<std::size_t>(g)].point);
      result.terms.limits += limits_.positionCost(
          schedule_.at(t).step, std::span<const Eigen::Vector2d>(at.data(), static_cast<std::size_t>(count)));
    }
    std::swap(current, next);
  }
  if (!result.diverged) {
    objective_.addTerminal(current, result.terms);
    result.terms.limits += limits_.rateCost(theta);
  }
  result.final_state = std::move(current);
  return result;
}

double RobustProblem::cost(const Eigen::VectorXd& theta, CostTerms* terms, int threads) const {
  Execution alone;
  alone.threads = threads;
  return cost(theta, alone, terms);
}

double RobustProblem::cost(const Eigen::VectorXd& theta, const Execution& execution, CostTerms* terms) const {
  std::vector<SystemResult> results(systems_.size());
  // Under several processes each rolls out its share of the systems (common/distributed.hpp);
  // only the terms travel, and the sum stays in system order.
  const detail::Share share = detail::localShare(numSystems(), execution.processes);
#pragma omp parallel for schedule(static) num_threads(resolveThreads(execution.threads))
  for (int i = share.begin; i < share.end; ++i)
    results[static_cast<std::size_t>(i)] = evaluateSystem(i, theta);
  detail::shareResults(
      execution.processes, results, share,
      [](detail::ByteWriter& out, const SystemResult& r) {
        out.put(r.diverged);
        out.put(r.terms);
      },
      [](detail::ByteReader& in, SystemResult& r) {
        in.get(r.diverged);
        in.get(r.terms);
      });
  CostTerms mean;
  bool diverged = false;
  for (const SystemResult& r : results) {  // fixed order: the sum does not depend on threads
    mean += r.terms;
    diverged = diverged || r.diverged;
  }
  mean *= 1.0 / numSystems();
  if (terms != nullptr) *terms = mean;
  return diverged ? std::numeric_limits<double>::infinity() : mean.total();
}

}  // namespace dloplan
