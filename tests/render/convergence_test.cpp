// Convergence plots: they decode with the requested size, change with the plan, are the same
// bytes for the same input, and refuse a plan without optimizer records.

#include "dloplan/render/convergence.hpp"

#include <cairo.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "dloplan/common/error.hpp"
#include "dloplan/io/plan.hpp"
#include "dloplan/io/task.hpp"
#include "dloplan/planner/planner.hpp"
#include "support/png.hpp"

namespace dloplan {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

const fs::path kSource = DLOPLAN_SOURCE_DIR;

const char* kSmallTask = R"({
  "rod": {"num_masses": 8},
  "initial": [[0.0, 0.0], [0.14, 0.0]],
  "target": [[0.0, 0.004], [0.14, 0.004]],
  "grasps": {"sequences": [[[0], [6]], [[6], [0]]], "duration": 0.05},
  "robust": {"systems": 2},
  "mppi": {"iterations": 4, "samples": 16},
  "refine": {"max_iterations": 5}
})";

// A plan of the small task, planned here (mppi.iterations 0: refinement from zero only).
Plan smallPlan(int mppi_iterations) {
  json text = json::parse(kSmallTask);
  text["mppi"]["iterations"] = mppi_iterations;
  const Task task = parseTask(text.dump());
  PlannerOptions options;
  options.mppi = task.mppi;
  options.refine = task.refine;
  options.execution.threads = 1;
  const PlanningTask planning = task.planningTask();
  // Through the file format, as the command line sees it.
  return parsePlan(planToJson(makePlan(plan(planning, options), planning, 1)));
}

using test::Decoded;
using test::decodePng;
using test::readBytes;

class Convergence : public testing::Test {
 protected:
  static void SetUpTestSuite() {
    warm_ = new Plan(smallPlan(4));
    zero_ = new Plan(smallPlan(0));
  }
  static void TearDownTestSuite() {
    delete warm_;
    delete zero_;
  }
  void SetUp() override {
    std::string pattern = (fs::temp_directory_path() / "dloplan_convergence_XXXXXX").string();
    ASSERT_NE(::mkdtemp(pattern.data()), nullptr);
    dir_ = pattern;
  }
  void TearDown() override {
    std::error_code ec;
    fs::remove_all(dir_, ec);
  }

  static Plan* warm_;
  static Plan* zero_;
  fs::path dir_;
};
Plan* Convergence::warm_ = nullptr;
Plan* Convergence::zero_ = nullptr;

TEST_F(Convergence, TheSmallPlansHaveTheRecordsDrawn) {
  ASSERT_TRUE(warm_->stats.has_value());
  ASSERT_EQ(warm_->stats->sequences.size(), 2U);
  for (const SequenceStats& s : warm_->stats->sequences) {
    ASSERT_TRUE(s.mppi.has_value());
    EXPECT_EQ(s.mppi->best_cost.size(), 4U);
  }
  ASSERT_TRUE(zero_->stats.has_value());
  for (const SequenceStats& s : zero_->stats->sequences) {
    EXPECT_FALSE(s.mppi.has_value());
    EXPECT_TRUE(s.refine.has_value());
  }
}

TEST_F(Convergence, PngDecodesWithTheRequestedSize) {
  ConvergenceOptions options;
  options.width = 640;
  options.height = 360;
  const ConvergenceSource plan{warm_, "warm.json", ""};
  const ConvergenceSource zero{zero_, "zero.json", ""};
  renderConvergenceToFile(plan, &zero, options, dir_ / "out.png");
  const Decoded d = decodePng(dir_ / "out.png");
  EXPECT_EQ(d.width, 640);
  EXPECT_EQ(d.height, 360);
  EXPECT_EQ(std::distance(fs::directory_iterator(dir_), fs::directory_iterator()), 1);
  // Not a blank page.
  int inked = 0;
  for (std::size_t i = 0; i + 3 < d.pixels.size(); i += 4) inked += d.pixels[i + 1] < 160 ? 1 : 0;
  EXPECT_GT(inked, 1000);
  // Tall, tiny, refinement only, SVG and PDF work too.
  options.width = 500;
  options.height = 900;
  renderConvergenceToFile(zero, nullptr, options, dir_ / "tall.png");
  EXPECT_EQ(decodePng(dir_ / "tall.png").height, 900);
  options.width = options.height = 16;
  renderConvergenceToFile(plan, &zero, options, dir_ / "tiny.png");
  EXPECT_EQ(decodePng(dir_ / "tiny.png").width, 16);
  options = ConvergenceOptions{};
  EXPECT_EQ(renderConvergence(plan, nullptr, options, RenderFormat::kSvg).rfind("<?xml", 0), 0U);
  EXPECT_EQ(renderConvergence(plan, nullptr, options, RenderFormat::kPdf).rfind("%PDF", 0), 0U);
}

TEST_F(Convergence, DifferentPlansGiveDifferentPixels) {
  ConvergenceOptions options;
  options.width = 400;
  options.height = 300;
  const ConvergenceSource warm{warm_, "warm.json", ""};
  const ConvergenceSource zero{zero_, "zero.json", ""};
  renderConvergenceToFile(warm, nullptr, options, dir_ / "a.png");
  renderConvergenceToFile(zero, nullptr, options, dir_ / "b.png");
  renderConvergenceToFile(warm, &zero, options, dir_ / "c.png");
  const Decoded a = decodePng(dir_ / "a.png");
  const Decoded b = decodePng(dir_ / "b.png");
  const Decoded c = decodePng(dir_ / "c.png");
  ASSERT_EQ(a.pixels.size(), b.pixels.size());
  ASSERT_EQ(a.pixels.size(), c.pixels.size());
  std::size_t ab = 0, ac = 0;
  for (std::size_t i = 0; i < a.pixels.size(); i += 4) {
    ab += std::memcmp(&a.pixels[i], &b.pixels[i], 4) != 0 ? 1 : 0;
    ac += std::memcmp(&a.pixels[i], &c.pixels[i], 4) != 0 ? 1 : 0;
  }
  EXPECT_GT(ab, 500U);
  EXPECT_GT(ac, 100U);
}

TEST_F(Convergence, SameInputGivesTheSameBytes) {
  ConvergenceOptions options;
  options.width = 500;
  options.height = 400;
  const ConvergenceSource warm{warm_, "warm.json", ""};
  const ConvergenceSource zero{zero_, "zero.json", ""};
  for (const char* name : {"out.png", "out.svg", "out.pdf"}) {
    renderConvergenceToFile(warm, &zero, options, dir_ / ("1" + std::string(name)));
    renderConvergenceToFile(warm, &zero, options, dir_ / ("2" + std::string(name)));
    EXPECT_EQ(readBytes(dir_ / ("1" + std::string(name))), readBytes(dir_ / ("2" + std::string(name))))
        << name;
  }
}

TEST_F(Convergence, PlansWithoutRecordsAreInputErrors) {
  const ConvergenceOptions options;
  const Plan hand = loadPlan(kSource / "examples/plans/s_shape_hand.json");  // no stats
  const ConvergenceSource none{&hand, "s_shape_hand.json", "examples/plans/s_shape_hand.json"};
  try {
    (void)renderConvergence(none, nullptr, options, RenderFormat::kPng);
    FAIL() << "no InputError";
  } catch (const InputError& e) {
    EXPECT_EQ(e.field(), "examples/plans/s_shape_hand.json");
    EXPECT_NE(std::string(e.what()).find("stats.sequences"), std::string::npos) << e.what();
  }
  // As a plan to compare with, too.
  const ConvergenceSource warm{warm_, "warm.json", ""};
  EXPECT_THROW((void)renderConvergence(warm, &none, options, RenderFormat::kPng), InputError);

  // An interrupted plan: records without a refinement still draw.
  Plan interrupted = *warm_;
  for (SequenceStats& s : interrupted.stats->sequences) s.refine.reset();
  const ConvergenceSource partial{&interrupted, "partial.json", ""};
  EXPECT_FALSE(renderConvergence(partial, nullptr, options, RenderFormat::kPng).empty());
  // ... but it cannot be the plan compared with.
  EXPECT_THROW((void)renderConvergence(warm, &partial, options, RenderFormat::kPng), InputError);

  ConvergenceOptions small;
  small.width = 8;
  EXPECT_THROW((void)renderConvergence(warm, nullptr, small, RenderFormat::kPng), InputError);
}

}  // namespace
}  // namespace dloplan
