// Pictures of a plan: they decode, have the requested size, change with the plan and are the
// same bytes for the same input.

#include <cairo.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "dloplan/common/error.hpp"
#include "dloplan/io/plan.hpp"
#include "dloplan/io/task.hpp"
#include "dloplan/render/render.hpp"
#include "support/png.hpp"

namespace dloplan {
namespace {

namespace fs = std::filesystem;

const fs::path kSource = DLOPLAN_SOURCE_DIR;

using test::Decoded;
using test::decodePng;
using test::readBytes;

class Render : public testing::Test {
 protected:
  void SetUp() override {
    std::string pattern = (fs::temp_directory_path() / "dloplan_render_XXXXXX").string();
    ASSERT_NE(::mkdtemp(pattern.data()), nullptr);
    dir_ = pattern;
  }
  void TearDown() override {
    std::error_code ec;
    fs::remove_all(dir_, ec);
  }

  const Task task_ = loadTask(kSource / "examples/s_shape.json");
  const Plan plan_ = loadPlan(kSource / "examples/plans/s_shape_hand.json");
  fs::path dir_;
};

TEST_F(Render, PngDecodesWithTheRequestedSize) {
  RenderOptions options;
  options.width = 640;
  options.height = 360;
  renderPlanToFile(task_, plan_, options, dir_ / "out.png");
  const Decoded d = decodePng(dir_ / "out.png");
  EXPECT_EQ(d.width, 640);
  EXPECT_EQ(d.height, 360);
  // Nothing but the picture in the folder: the temporary file was renamed.
  EXPECT_EQ(std::distance(fs::directory_iterator(dir_), fs::directory_iterator()), 1);
  // Not a blank page: some pixels are dark.
  int dark = 0;
  for (std::size_t i = 0; i + 3 < d.pixels.size(); i += 4) dark += d.pixels[i + 1] < 64 ? 1 : 0;
  EXPECT_GT(dark, 200);
}

TEST_F(Render, TallPictureAndTinyPictureWork) {
  RenderOptions options;
  options.width = 500;
  options.height = 900;
  renderPlanToFile(task_, plan_, options, dir_ / "tall.png");
  const Decoded tall = decodePng(dir_ / "tall.png");
  EXPECT_EQ(tall.width, 500);
  EXPECT_EQ(tall.height, 900);
  options.width = 16;
  options.height = 16;
  renderPlanToFile(task_, plan_, options, dir_ / "tiny.png");
  EXPECT_EQ(decodePng(dir_ / "tiny.png").width, 16);
}

TEST_F(Render, DifferentPlansGiveDifferentPixels) {
  RenderOptions options;
  options.width = 400;
  options.height = 300;
  Plan other = plan_;
  other.theta *= 0.5;
  renderPlanToFile(task_, plan_, options, dir_ / "a.png");
  renderPlanToFile(task_, other, options, dir_ / "b.png");
  const Decoded a = decodePng(dir_ / "a.png");
  const Decoded b = decodePng(dir_ / "b.png");
  ASSERT_EQ(a.pixels.size(), b.pixels.size());
  std::size_t differ = 0;
  for (std::size_t i = 0; i < a.pixels.size(); i += 4) {
    differ += std::memcmp(&a.pixels[i], &b.pixels[i], 4) != 0 ? 1 : 0;
  }
  EXPECT_GT(differ, 500U);
}

TEST_F(Render, LayersChangeThePicture) {
  RenderOptions all;
  all.width = 400;
  all.height = 300;
  RenderOptions some = all;
  some.layers = parseRenderLayers("initial,target,final");
  EXPECT_NE(renderPlan(task_, plan_, all, RenderFormat::kPng),
            renderPlan(task_, plan_, some, RenderFormat::kPng));
}

TEST_F(Render, SameInputGivesTheSameBytes) {
  RenderOptions options;
  options.width = 500;
  options.height = 400;
  for (const char* name : {"out.png", "out.svg", "out.pdf"}) {
    renderPlanToFile(task_, plan_, options, dir_ / ("1" + std::string(name)));
    renderPlanToFile(task_, plan_, options, dir_ / ("2" + std::string(name)));
    const std::string first = readBytes(dir_ / ("1" + std::string(name)));
    EXPECT_GT(first.size(), 1000U) << name;
    EXPECT_EQ(first, readBytes(dir_ / ("2" + std::string(name)))) << name;
  }
  const std::string svg = readBytes(dir_ / "1out.svg");
  EXPECT_NE(svg.find("<svg"), std::string::npos);
  EXPECT_NE(svg.find("width=\"500"), std::string::npos);
  const std::string pdf = readBytes(dir_ / "1out.pdf");
  EXPECT_EQ(pdf.rfind("%PDF", 0), 0U);
  EXPECT_EQ(pdf.find("CreationDate"), std::string::npos);
}

TEST_F(Render, BadLayerNameIsAnInputErrorNamingLayers) {
  EXPECT_EQ(parseRenderLayers("all"), kAllLayers);
  EXPECT_EQ(parseRenderLayers(" target , legend"), kLayerTarget | kLayerLegend);
  for (const char* bad : {"initial,bogus", "", "initial,,final", "Final"}) {
    try {
      parseRenderLayers(bad);
      ADD_FAILURE() << "accepted \"" << bad << "\"";
    } catch (const InputError& e) {
      EXPECT_EQ(e.field(), "--layers") << bad;
      EXPECT_NE(std::string(e.what()).find("known: initial"), std::string::npos) << e.what();
    }
  }
}

TEST_F(Render, BadExtensionIsAnInputErrorNamingTheOutput) {
  EXPECT_EQ(renderFormatFor("a.PNG"), RenderFormat::kPng);
  EXPECT_EQ(renderFormatFor("a/b.svg"), RenderFormat::kSvg);
  EXPECT_EQ(renderFormatFor("c.pdf"), RenderFormat::kPdf);
  for (const char* bad : {"out.txt", "out", "out.png.bak"}) {
    try {
      renderPlanToFile(task_, plan_, RenderOptions{}, dir_ / bad);
      ADD_FAILURE() << "accepted " << bad;
    } catch (const InputError& e) {
      EXPECT_EQ(e.field(), "-o") << bad;
    }
  }
  EXPECT_TRUE(fs::is_empty(dir_));
}

TEST_F(Render, SizeOutOfRangeIsAnInputError) {
  RenderOptions options;
  options.width = 0;
  try {
    renderPlan(task_, plan_, options, RenderFormat::kPng);
    ADD_FAILURE() << "accepted width 0";
  } catch (const InputError& e) {
    EXPECT_EQ(e.field(), "--width");
  }
  options.width = 100;
  options.height = 100000;
  try {
    renderPlan(task_, plan_, options, RenderFormat::kPng);
    ADD_FAILURE() << "accepted height 100000";
  } catch (const InputError& e) {
    EXPECT_EQ(e.field(), "--height");
  }
}

TEST_F(Render, PlanThatDoesNotFitTheTaskIsAnInputError) {
  Plan bad = plan_;
  bad.sequence[0].points[0] = 19;  // outside a rope of 20 masses (grasp points 0 … 18)
  EXPECT_THROW(renderPlan(task_, bad, RenderOptions{}, RenderFormat::kPng), InputError);
}

// Pixels in the violations' red (rings at 90 % over white, and their anti-aliased edges), apart
// from the steps' vermilion, whose green and blue differ.
std::size_t violationRedPixels(const Decoded& d) {
  std::size_t n = 0;
  for (std::size_t i = 0; i < d.pixels.size(); i += 4) {
    const int b = d.pixels[i], g = d.pixels[i + 1], r = d.pixels[i + 2];  // cairo: BGRA
    n += (r > 190 && r - g > 90 && std::abs(g - b) < 20) ? 1 : 0;
  }
  return n;
}

TEST_F(Render, LimitsLayerDrawsTheWorkspaceTheArmsAndWhereThePlanBreaksThem) {
  Task robot = loadTask(kSource / "examples/yumi_s_shape.json");
  ASSERT_EQ(robot.limits.arms.size(), 2U);
  robot.limits.max_speed = 0.05;  // slower than the hand-made plan moves
  RenderOptions all;
  all.width = 600;
  all.height = 400;
  RenderOptions without = all;
  without.layers = kAllLayers & ~kLayerLimits;
  renderPlanToFile(robot, plan_, all, dir_ / "limits.png");
  renderPlanToFile(robot, plan_, without, dir_ / "without.png");
  const Decoded with_limits = decodePng(dir_ / "limits.png");
  const Decoded plain = decodePng(dir_ / "without.png");
  std::size_t differ = 0;
  for (std::size_t i = 0; i < plain.pixels.size(); i += 4)
    differ += std::memcmp(&plain.pixels[i], &with_limits.pixels[i], 4) != 0 ? 1 : 0;
  EXPECT_GT(differ, 600U * 400U / 4) << "the reach and the workspace's outside are tinted";
  // Rings where the plan breaks the limits.
  EXPECT_EQ(violationRedPixels(plain), 0U);
  EXPECT_GT(violationRedPixels(with_limits), 50U);

  // The same limits, none of them binding: everything drawn, no ring.
  Task loose = robot;
  loose.limits.max_speed = 10.0;
  loose.limits.max_angular_speed.reset();
  loose.limits.max_acceleration.reset();
  loose.limits.workspace = boxPolygon({-1.0, -1.0}, {1.0, 1.0});
  for (Arm& arm : loose.limits.arms) {
    arm.min_reach = 0.0;
    arm.max_reach = 2.0;
    arm.sector.reset();
  }
  renderPlanToFile(loose, plan_, all, dir_ / "loose.png");
  EXPECT_EQ(violationRedPixels(decodePng(dir_ / "loose.png")), 0U);

  // A task without limits: the layer draws nothing.
  EXPECT_EQ(renderPlan(task_, plan_, all, RenderFormat::kPng),
            renderPlan(task_, plan_, without, RenderFormat::kPng));
  EXPECT_EQ(parseRenderLayers("limits"), kLayerLimits);
}

}  // namespace
}  // namespace dloplan
