// The termination condition: its parts, || and the reason it gives.

#include "dloplan/common/termination.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <limits>

namespace dloplan {
namespace {

TEST(TerminationCondition, TheDefaultNeverStops) {
  const TerminationCondition never;
  EXPECT_EQ(never.check(), StopReason::kNone);
  EXPECT_FALSE(never());
  EXPECT_FALSE(TerminationCondition::interrupt(nullptr)());
  EXPECT_FALSE(TerminationCondition::timeLimit(std::numeric_limits<double>::infinity())());
}

TEST(TerminationCondition, EachPartGivesItsReason) {
  std::atomic<bool> flag{false};
  const TerminationCondition interrupt = TerminationCondition::interrupt(&flag);
  EXPECT_EQ(interrupt.check(), StopReason::kNone);
  flag = true;
  EXPECT_EQ(interrupt.check(), StopReason::kInterrupted);

  EXPECT_EQ(TerminationCondition::timeLimit(1e9).check(), StopReason::kNone);
  EXPECT_EQ(TerminationCondition::timeLimit(0.0).check(), StopReason::kTimeLimit);

  const TerminationCondition twice = TerminationCondition::iterations(2);
  EXPECT_EQ(twice.check(), StopReason::kNone);
  const TerminationCondition copy = twice;  // shares the count
  EXPECT_EQ(copy.check(), StopReason::kNone);
  EXPECT_EQ(twice.check(), StopReason::kIterationLimit);
  EXPECT_EQ(copy.check(), StopReason::kIterationLimit);
}

TEST(TerminationCondition, OrGivesTheFirstReasonThatStops) {
  std::atomic<bool> flag{false};
  const TerminationCondition either =
      TerminationCondition::interrupt(&flag) || TerminationCondition::timeLimit(0.0);
  EXPECT_EQ(either.check(), StopReason::kTimeLimit);
  flag = true;
  EXPECT_EQ(either.check(), StopReason::kInterrupted);
  EXPECT_EQ((TerminationCondition() || TerminationCondition::timeLimit(1e9)).check(), StopReason::kNone);
  EXPECT_STREQ(toString(StopReason::kTimeLimit), "time_limit");
}

}  // namespace
}  // namespace dloplan

namespace dloplan {
namespace {

// One termination type for every solver and the planner: each reads back from the name the
// files write, and the condition's stops map onto their own values.
TEST(Termination, NamesReadBackAndTheConditionsStopsMapOntoTheirOwn) {
  for (const Termination t :
       {Termination::kCompleted, Termination::kGradientTolerance, Termination::kFunctionTolerance,
        Termination::kMaxIterations, Termination::kNoProgress, Termination::kDiverged, Termination::kPaused,
        Termination::kIterationLimit, Termination::kTimeLimit, Termination::kInterrupted}) {
    Termination back = Termination::kCompleted;
    ASSERT_TRUE(parseTermination(toString(t), &back)) << toString(t);
    EXPECT_EQ(back, t);
    EXPECT_EQ(stoppedByCondition(t), t == Termination::kIterationLimit || t == Termination::kTimeLimit ||
                                         t == Termination::kInterrupted);
  }
  Termination unchanged = Termination::kDiverged;
  EXPECT_FALSE(parseTermination("converged", &unchanged));
  EXPECT_EQ(unchanged, Termination::kDiverged);
  EXPECT_EQ(terminationOf(StopReason::kNone), Termination::kCompleted);
  EXPECT_EQ(terminationOf(StopReason::kTimeLimit), Termination::kTimeLimit);
  EXPECT_EQ(terminationOf(StopReason::kInterrupted), Termination::kInterrupted);
  EXPECT_EQ(terminationOf(StopReason::kIterationLimit), Termination::kIterationLimit);
  EXPECT_TRUE(converged(Termination::kFunctionTolerance));
  EXPECT_FALSE(converged(Termination::kMaxIterations));
  EXPECT_STREQ(toString(Termination::kCompleted), "complete");
}

}  // namespace
}  // namespace dloplan
