#pragma once

#include <atomic>
#include <functional>
#include <string_view>

namespace dloplan {

// Why a termination condition says stop; kNone: it does not. Ordered: processes planning
// together (docs/scaling.md) that see different reasons agree on the largest.
enum class StopReason {
  kNone = 0,
  kIterationLimit = 1,  // TerminationCondition::iterations
  kTimeLimit = 2,
  kInterrupted = 3,
};
const char* toString(StopReason reason);  // "none", "iteration_limit", "time_limit", "interrupted"

// Why a solver or the planner stopped: one type for MPPI, Gauss–Newton, the calibration's fit and
// the planner (Ceres' TerminationType, with the reasons spelled out). Each solver's Summary has
// one, beside a message in words.
enum class Termination {
  kCompleted,          // ran what it was asked to: MPPI's iterations, every stage of a plan
  kGradientTolerance,  // converged: the gradient's norm fell below its tolerance
  kFunctionTolerance,  // converged: the cost stopped falling
  kMaxIterations,      // the solver's own iteration limit
  kNoProgress,         // no step lowers the cost, or steps gain nothing
  kDiverged,           // the starting point's rollout diverged
  kPaused,             // run(k) ended after its k iterations; run() again goes on
  kIterationLimit,     // the termination condition's iteration count
  kTimeLimit,          // the termination condition's time limit
  kInterrupted,        // the termination condition's interrupt flag
};
// "complete", "gradient_tolerance", "function_tolerance", "max_iterations", "no_progress",
// "diverged", "paused", "iteration_limit", "time_limit", "interrupted" (the files' names).
const char* toString(Termination termination);
// The termination that toString writes as `text`; false when there is none.
bool parseTermination(std::string_view text, Termination* termination);
// A condition's stop as a termination (kNone: kCompleted).
Termination terminationOf(StopReason reason);
// Whether a tolerance was met.
constexpr bool converged(Termination t) {
  return t == Termination::kGradientTolerance || t == Termination::kFunctionTolerance;
}
// Whether the termination condition stopped it before it was done.
constexpr bool stoppedByCondition(Termination t) {
  return t == Termination::kIterationLimit || t == Termination::kTimeLimit || t == Termination::kInterrupted;
}

// When a search or a solve has to stop before it is done (OMPL's PlannerTerminationCondition):
// a callable that the solvers ask between iterations, answering with a StopReason. Built from
// a time limit (its clock starts when it is built), an interrupt flag that another thread or a
// signal handler sets, or an iteration count, and combined with ||: the first that says stop
// gives the reason. The default never stops. Copies share their state (clock, count), so one
// condition passed down to several solvers is one budget.
class TerminationCondition {
 public:
  TerminationCondition() = default;
  explicit TerminationCondition(std::function<StopReason()> check) : check_(std::move(check)) {}

  // Stops once `seconds` have passed since this call (infinity: never).
  static TerminationCondition timeLimit(double seconds);
  // Stops once `*flag` is set (null: never).
  static TerminationCondition interrupt(const std::atomic<bool>* flag);
  // Lets `count` checks go on and stops every check after them.
  static TerminationCondition iterations(int count);

  [[nodiscard]] StopReason check() const { return check_ ? check_() : StopReason::kNone; }
  // Whether to stop.
  bool operator()() const { return check() != StopReason::kNone; }

  friend TerminationCondition operator||(TerminationCondition a, TerminationCondition b);

 private:
  std::function<StopReason()> check_;  // empty: never
};

class ProcessGroup;

// How a solver runs, as opposed to what it computes (its Options): on how many threads, over
// which processes and until when. The planner passes its own to every solver it runs; results
// never depend on `threads` or on the processes.
struct Execution {
  int threads = 0;            // 0: OpenMP's default
  TerminationCondition stop;  // never, by default
  // The processes that share the work (mpirun, docs/scaling.md); null or a group of one: this
  // process alone. A function given an Execution with several is a collective call: every
  // process of the group makes it at the same point with the same arguments, or none does.
  const ProcessGroup* processes = nullptr;
};

}  // namespace dloplan
