// The HTML animation: self-contained, the frames expected, the same bytes for the same input,
// different bytes for a different plan. The page itself is tested in Chromium
// (tests/browser/).

#include "dloplan/render/animation.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <string>

#include "dloplan/common/error.hpp"
#include "dloplan/io/plan.hpp"
#include "dloplan/io/task.hpp"
#include "dloplan/io/trajectory.hpp"
#include "dloplan/problem/ensemble.hpp"
#include "support/png.hpp"

namespace dloplan {
namespace {

namespace fs = std::filesystem;

const fs::path kSource = DLOPLAN_SOURCE_DIR;

class AnimationTest : public testing::Test {
 protected:
  const Task task_ = loadTask(kSource / "examples/s_shape.json");
  const Plan plan_ = loadPlan(kSource / "examples/plans/s_shape_hand.json");
};

TEST_F(AnimationTest, FetchesNothing) {
  const std::string html = animationHtml(buildAnimation(task_, plan_));
  EXPECT_EQ(html.rfind("<!DOCTYPE html>", 0), 0U);
  for (const char* banned : {"http://", "https://", "<script src", "<link", "@import", "url("}) {
    EXPECT_EQ(html.find(banned), std::string::npos) << banned;
  }
  // The data sits in one JSON block that a '<' in the description cannot end early.
  EXPECT_NE(html.find("<script type=\"application/json\" id=\"dloplan-data\">"), std::string::npos);
}

TEST_F(AnimationTest, DescriptionCannotCloseTheScript) {
  Task task = task_;
  task.description = "see </script><script>alert(1)</script>";
  const std::string html = animationHtml(buildAnimation(task, plan_));
  EXPECT_EQ(html.find("alert(1)</script>"), std::string::npos);
  EXPECT_NE(html.find("\\u003c/script>\\u003cscript>alert(1)"), std::string::npos);
}

TEST_F(AnimationTest, FramesAtTheRequestedRateWithTheFinalState) {
  const ControlSchedule schedule = plan_.schedule(task_);
  const int last = schedule.numTimeSteps();  // 3 s at 1 ms
  ASSERT_EQ(last, 3000);

  const Animation a = buildAnimation(task_, plan_);  // 50 fps: every 20 steps
  EXPECT_EQ(a.frame_steps, 20);
  ASSERT_EQ(a.steps.size(), 151U);
  EXPECT_EQ(a.steps.front(), 0);
  EXPECT_EQ(a.steps.back(), last);
  EXPECT_DOUBLE_EQ(a.time(75), 1.5);
  ASSERT_EQ(a.systems.size(), static_cast<std::size_t>(task_.ensemble.systems));
  for (std::size_t s = 0; s < a.systems.size(); ++s) {
    EXPECT_FALSE(a.diverged[s]);
    EXPECT_EQ(a.systems[s].size(), a.steps.size());
  }
  // The first frame is the initial state, the nominal rope's last the simulated final state.
  EXPECT_TRUE(a.systems[0].front().isApprox(task_.nominal, 1e-15));
  EXPECT_FALSE(a.systems[0].back().isApprox(task_.nominal, 1e-3));
  EXPECT_FALSE(a.systems[1].front().isApprox(task_.nominal, 1e-3));  // a perturbed copy

  // 30 fps does not divide 1 ms evenly: every 33 steps, and the last frame 30 steps later.
  AnimationOptions options;
  options.fps = 30;
  const Animation b = buildAnimation(task_, plan_, options);
  EXPECT_EQ(b.frame_steps, 33);
  ASSERT_EQ(b.steps.size(), 92U);  // 0, 33, …, 2970 and 3000
  EXPECT_EQ(b.steps[90], 2970);
  EXPECT_EQ(b.steps.back(), 3000);
  EXPECT_TRUE(b.systems[0].back().isApprox(a.systems[0].back(), 1e-15));

  // The page carries the frames' time steps.
  const std::string html = animationHtml(b);
  EXPECT_NE(html.find("\"frame_steps\":[0,33,66,"), std::string::npos);
  EXPECT_NE(html.find(",2970,3000]"), std::string::npos);
}

// Steps of their own durations: the page's timeline knows where each step starts, and the
// frames run to the end of the longer plan.
TEST_F(AnimationTest, StepsOfTheirOwnDurationsStartWhereTheScheduleSays) {
  Plan plan = plan_;
  plan.durations = {0.5, 1.5, 1.0};
  const Animation a = buildAnimation(task_, plan);
  EXPECT_EQ(a.step_starts, (std::vector<int>{0, 500, 2000, 3000}));
  EXPECT_EQ(a.steps.back(), 3000);
  const std::string html = animationHtml(a);
  EXPECT_NE(html.find("\"step_starts\":[0,500,2000,3000]"), std::string::npos);
  EXPECT_NE(html.find("\"durations\":[0.5,1.5,1.0]"), std::string::npos);
  // The page picks the step from the starts, not from one step length.
  EXPECT_NE(html.find("S[k + 1]"), std::string::npos);
}

// The frames are the task's own model rolled out: the abstracted model's, not the full one's.
TEST_F(AnimationTest, RollsOutTheTasksModel) {
  Task task = task_;
  task.model.kind = ModelKind::kAbstracted;
  task.ensemble.systems = 1;  // the nominal rope alone
  const Animation a = buildAnimation(task, plan_);
  ASSERT_FALSE(a.diverged[0]);
  const RodSystem nominal = nominalSystem(task.material, task.rope());
  const ControlSchedule schedule = plan_.schedule(task);
  const Trajectory expected =
      recordTrajectory(task.dynamics(), nominal.rod, nominal.initial, schedule, plan_.theta, 1);
  const Trajectory full =
      recordTrajectory(task_.dynamics(), nominal.rod, nominal.initial, schedule, plan_.theta, 1);
  ASSERT_FALSE(expected.diverged);
  EXPECT_TRUE(a.systems[0].back().isApprox(expected.frames.back().positions, 1e-12));
  EXPECT_FALSE(a.systems[0].back().isApprox(full.frames.back().positions, 1e-6));
}

TEST_F(AnimationTest, RefusesAnFpsOutOfRange) {
  for (const double fps : {0.0, -5.0, 1001.0, std::nan("")}) {
    AnimationOptions options;
    options.fps = fps;
    try {
      buildAnimation(task_, plan_, options);
      ADD_FAILURE() << "accepted fps " << fps;
    } catch (const InputError& e) {
      EXPECT_EQ(e.field(), "--fps");
    }
  }
}

TEST_F(AnimationTest, SameBytesForTheSameInputAndOthersForAnotherPlan) {
  const std::string first = animationHtml(buildAnimation(task_, plan_));
  const std::string second = animationHtml(buildAnimation(task_, plan_));
  EXPECT_EQ(first, second);

  Plan other = plan_;
  other.theta[0] += 0.02;  // step 1's vx
  const std::string changed = animationHtml(buildAnimation(task_, other));
  EXPECT_NE(first, changed);
  // The same layout with other positions.
  EXPECT_NEAR(static_cast<double>(changed.size()), static_cast<double>(first.size()), 0.1 * first.size());
}

TEST_F(AnimationTest, IsSmall) {
  // 8 systems × 151 frames × 20 masses, delta-coded in 0.1 mm.
  const std::string html = animationHtml(buildAnimation(task_, plan_));
  EXPECT_LT(html.size(), 400'000U);
}

TEST_F(AnimationTest, LayersSetWhichOverlaysStartOn) {
  AnimationOptions options;
  options.layers = kLayerFinal | kLayerTarget;
  const std::string html = animationHtml(buildAnimation(task_, plan_, options));
  EXPECT_NE(html.find("\"show\":{\"ensemble\":false,\"grippers\":false,\"initial\":false,\"legend\":false,"
                      "\"scale\":false,\"target\":true}"),
            std::string::npos);
}

TEST_F(AnimationTest, ObservationsAndLabelsAreWrittenOnlyWhenGiven) {
  Animation a = buildAnimation(task_, plan_);
  const std::string plain = animationHtml(a);
  EXPECT_EQ(plain.find("\"observations\":"), std::string::npos);
  EXPECT_EQ(plain.find("\"labels\":"), std::string::npos);

  Eigen::Matrix2Xd seen(2, 3);
  seen << 0.1, 0.12346, -0.2, 0.0, 0.01, -0.00004;
  a.observations.push_back({1000, seen});
  a.rope_label = "real rope";
  a.others_label = "open loop";
  const std::string html = animationHtml(a);
  // Absolute positions in units of 0.1 mm, rounded.
  EXPECT_NE(html.find("\"observations\":[{\"points\":3,\"step\":1000,\"x\":[1000,0,1235,100,-2000,0]}]"),
            std::string::npos);
  EXPECT_NE(html.find("\"labels\":{\"others\":\"open loop\",\"rope\":\"real rope\"}"), std::string::npos);
}

TEST_F(AnimationTest, LimitsAreWrittenOnlyForATaskWithLimits) {
  const std::string plain = animationHtml(buildAnimation(task_, plan_));
  EXPECT_EQ(plain.find("\"limits\":"), std::string::npos);

  const Task robot = loadTask(kSource / "examples/yumi_s_shape.json");
  const Animation a = buildAnimation(robot, plan_);
  ASSERT_EQ(a.arms.size(), 2U);
  EXPECT_EQ(a.workspace.size(), 4U);
  // The hand plan grasps points 0, 18 and 6 (s_shape_hand.json): the rope's right end (18) only
  // the left arm reaches.
  ASSERT_EQ(a.step_arms.size(), 3U);
  EXPECT_EQ(a.step_arms[1], std::vector<std::string>{"left"});
  const std::string html = animationHtml(a);
  EXPECT_NE(html.find("\"limits\":{\"arms\":[{\"base\":"), std::string::npos);
  EXPECT_NE(html.find("\"step_arms\":[[\""), std::string::npos);
  EXPECT_NE(html.find("\"limits\":true"), std::string::npos);
  // The workspace's corners in units of 0.1 mm, counter-clockwise from (xmin, ymin).
  EXPECT_NE(html.find("\"workspace\":[-4500,-2500,3500,-2500,3500,3000,-4500,3000]"), std::string::npos);

  AnimationOptions off;
  off.layers = kAllLayers & ~kLayerLimits;
  EXPECT_NE(animationHtml(buildAnimation(robot, plan_, off)).find("\"limits\":false"), std::string::npos);
}

TEST(AnimationPath, KnowsHtml) {
  EXPECT_TRUE(isAnimationPath("a/b.html"));
  EXPECT_TRUE(isAnimationPath("B.HTM"));
  EXPECT_FALSE(isAnimationPath("b.png"));
  EXPECT_FALSE(isAnimationPath("html"));
}

TEST_F(AnimationTest, FileIsWrittenAtomically) {
  std::string pattern = (fs::temp_directory_path() / "dloplan_anim_XXXXXX").string();
  ASSERT_NE(::mkdtemp(pattern.data()), nullptr);
  const fs::path dir = pattern;
  renderAnimationToFile(task_, plan_, {}, dir / "a.html");
  EXPECT_EQ(test::readBytes(dir / "a.html"), animationHtml(buildAnimation(task_, plan_)));
  EXPECT_EQ(std::distance(fs::directory_iterator(dir), fs::directory_iterator()), 1);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace dloplan
