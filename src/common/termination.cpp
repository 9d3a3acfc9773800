#include "dloplan/common/termination.hpp"

#include <cmath>
#include <memory>

#include "dloplan/common/stopwatch.hpp"

namespace dloplan {

const char* toString(StopReason reason) {
  switch (reason) {
    case StopReason::kNone:
      return "none";
    case StopReason::kIterationLimit:
      return "iteration_limit";
    case StopReason::kTimeLimit:
      return "time_limit";
    case StopReason::kInterrupted:
      return "interrupted";
  }
  return "unknown";
}

namespace {
constexpr Termination kTerminations[] = {
    Termination::kCompleted,     Termination::kGradientTolerance, Termination::kFunctionTolerance,
    Termination::kMaxIterations, Termination::kNoProgress,        Termination::kDiverged,
    Termination::kPaused,        Termination::kIterationLimit,    Termination::kTimeLimit,
    Termination::kInterrupted};
}  // namespace

const char* toString(Termination termination) {
  switch (termination) {
    case Termination::kCompleted:
      return "complete";
    case Termination::kGradientTolerance:
      return "gradient_tolerance";
    case Termination::kFunctionTolerance:
      return "function_tolerance";
    case Termination::kMaxIterations:
      return "max_iterations";
    case Termination::kNoProgress:
      return "no_progress";
    case Termination::kDiverged:
      return "diverged";
    case Termination::kPaused:
      return "paused";
    case Termination::kIterationLimit:
      return "iteration_limit";
    case Termination::kTimeLimit:
      return "time_limit";
    case Termination::kInterrupted:
      return "interrupted";
  }
  return "unknown";
}

bool parseTermination(std::string_view text, Termination* termination) {
  for (const Termination t : kTerminations) {
    if (text == toString(t)) {
      *termination = t;
      return true;
    }
  }
  return false;
}

Termination terminationOf(StopReason reason) {
  switch (reason) {
    case StopReason::kNone:
      return Termination::kCompleted;
    case StopReason::kIterationLimit:
      return Termination::kIterationLimit;
    case StopReason::kTimeLimit:
      return Termination::kTimeLimit;
    case StopReason::kInterrupted:
      return Termination::kInterrupted;
  }
  return Termination::kCompleted;
}

TerminationCondition TerminationCondition::timeLimit(double seconds) {
  if (std::isinf(seconds) && seconds > 0.0) return {};
  const Stopwatch clock;
  return TerminationCondition(
      [clock, seconds] { return clock.seconds() > seconds ? StopReason::kTimeLimit : StopReason::kNone; });
}

TerminationCondition TerminationCondition::interrupt(const std::atomic<bool>* flag) {
  if (flag == nullptr) return {};
  return TerminationCondition([flag] { return flag->load() ? StopReason::kInterrupted : StopReason::kNone; });
}

TerminationCondition TerminationCondition::iterations(int count) {
  auto checks = std::make_shared<std::atomic<long long>>(0);
  return TerminationCondition([checks, count] {
    return checks->fetch_add(1) >= count ? StopReason::kIterationLimit : StopReason::kNone;
  });
}

TerminationCondition operator||(TerminationCondition a, TerminationCondition b) {
  if (!a.check_) return b;
  if (!b.check_) return a;
  return TerminationCondition([a = std::move(a), b = std::move(b)] {
    const StopReason first = a.check();
    return first != StopReason::kNone ? first : b.check();
  });
}

}  // namespace dloplan
