// The camera pipeline on rendered scenes with known centrelines (tests/support/scene.hpp): the
// accuracy targets at reduced scene counts (bench/perception.cpp measures them in full), the
// camera file's checks, the bad-input messages, and the observation file that replan reads.

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "dloplan/common/error.hpp"
#include "dloplan/io/observation.hpp"
#include "dloplan/model/polyline.hpp"
#include "dloplan/perception/camera.hpp"
#include "dloplan/perception/observe.hpp"
#include "support/scene.hpp"

namespace dloplan::perception {
namespace {

namespace fs = std::filesystem;

const nlohmann::json kRedRope = {{"hsv_low", {170, 120, 60}}, {"hsv_high", {10, 255, 255}}};

std::string errorOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

ImageView viewOf(const cv::Mat& bgr) {
  return {bgr.data, bgr.cols, bgr.rows, static_cast<std::ptrdiff_t>(bgr.step), ImageView::Order::bgr};
}

struct Seen {
  Observation observation;
  scene::CentrelineError error;
};

Seen observeScene(const scene::SceneOptions& options, bool give_colour,
                  const std::optional<Eigen::Matrix2Xd>& previous = {}) {
  const scene::Scene frame = scene::renderScene(options);
  nlohmann::json camera_json = frame.camera;
  if (give_colour) camera_json["rope"] = kRedRope;
  const Camera camera = parseCamera(camera_json.dump());
  ObserveOptions observe_options;
  observe_options.rope_length = arcLength(options.centreline);
  observe_options.previous = previous;
  DepthView depth{};
  if (!frame.depth.empty())
    depth = {frame.depth.ptr<std::uint16_t>(), frame.depth.cols, frame.depth.rows,
             static_cast<std::ptrdiff_t>(frame.depth.step)};
  Seen seen;
  seen.observation =
      observe(camera, viewOf(frame.bgr), frame.depth.empty() ? nullptr : &depth, observe_options);
  seen.error = scene::compareCentrelines(seen.observation.positions, frame.truth, options.rope_width);
  return seen;
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

scene::SceneOptions ropeScene(std::uint64_t seed, int crossings = 0) {
  scene::SceneOptions o;
  o.seed = seed;
  o.centreline = scene::randomRope(crossings == 0 ? 0.38 : 0.6, crossings, {0.27, 0.19}, seed);
  return o;
}

void degrade(scene::SceneOptions& o) {
  o.noise_std = 6.0;
  o.blur_sigma = 1.0;
  o.lighting_gradient = 0.4;
  o.jpeg_quality = 80;
}

TEST(Perception, CleanScenesWithinAMillimetreWithTheColourGivenOrFound) {
  for (const bool given : {true, false}) {
    std::vector<double> errors;
    for (std::uint64_t seed = 1; seed <= 6; ++seed) {
      const Seen seen = observeScene(ropeScene(seed), given);
      errors.push_back(seen.error.mean_mm);
      EXPECT_TRUE(seen.error.order_right) << "seed " << seed;
      EXPECT_NEAR(seen.error.length_ratio, 1.0, 0.02) << "seed " << seed;
      EXPECT_LT(seen.error.endpoint_mm, 4.0) << "seed " << seed;
      EXPECT_EQ(seen.observation.crossings, 0);
      EXPECT_TRUE(seen.observation.occluded.empty());
      EXPECT_NEAR(seen.observation.width_px, 8.0, 1.0);
    }
    EXPECT_LE(median(errors), 1.0) << (given ? "colour given" : "colour found");
  }
}

TEST(Perception, NoiseBlurGradientAndJpegWithinOneAndAHalfMillimetres) {
  std::vector<double> errors;
  for (std::uint64_t seed = 11; seed <= 16; ++seed) {
    scene::SceneOptions o = ropeScene(seed);
    degrade(o);
    const Seen seen = observeScene(o, seed % 2 == 0);
    errors.push_back(seen.error.mean_mm);
    EXPECT_TRUE(seen.error.order_right) << "seed " << seed;
  }
  EXPECT_LE(median(errors), 1.5);
}

TEST(Perception, AGripperOverThirtyPercentIsBridgedWithinThreeMillimetres) {
  std::vector<double> errors;
  for (std::uint64_t seed = 21; seed <= 26; ++seed) {
    scene::SceneOptions o = ropeScene(seed);
    degrade(o);
    o.occluder = scene::Occluder{0.35 + 0.05 * static_cast<double>(seed % 6), 0.3, 0.05};
    const Seen seen = observeScene(o, seed % 2 == 1);
    errors.push_back(seen.error.mean_mm);
    EXPECT_TRUE(seen.error.order_right) << "seed " << seed;
    ASSERT_EQ(seen.observation.occluded.size(), 1U) << "seed " << seed;
    // The bridged span sits where the gripper is, about as long as it hides.
    const auto [a, b] = seen.observation.occluded[0];
    EXPECT_GT(b - a, 0.15 * seen.observation.length);
    EXPECT_LT(b - a, 0.4 * seen.observation.length);
  }
  EXPECT_LE(median(errors), 3.0);
}

TEST(Perception, AHiddenEndIsFilledInFromThePreviousPolyline) {
  for (std::uint64_t seed = 31; seed <= 33; ++seed) {
    scene::SceneOptions o = ropeScene(seed);
    o.occluder = scene::Occluder{seed % 2 == 0 ? 0.0 : 1.0, 0.14, 0.05};
    const Eigen::Matrix2Xd previous = o.centreline.colwise() + Eigen::Vector2d(0.004, -0.003);
    const Seen with = observeScene(o, true, previous);
    EXPECT_NEAR(with.error.length_ratio, 1.0, 0.03) << "seed " << seed;
    EXPECT_LT(with.error.mean_mm, 1.5) << "seed " << seed;
    ASSERT_FALSE(with.observation.occluded.empty());
    // The filled span is at the hidden end.
    const bool at_start = with.observation.occluded.front().first < 1e-9;
    const bool at_end = with.observation.occluded.back().second > with.observation.length - 1e-6;
    EXPECT_TRUE(at_start || at_end) << "seed " << seed;
  }
}

TEST(Perception, OrderRightThroughSelfCrossings) {
  int right = 0, scenes = 0;
  for (std::uint64_t seed = 41; seed <= 50; ++seed) {
    const Seen seen = observeScene(ropeScene(seed, 1), seed % 2 == 0);
    ++scenes;
    right += seen.error.order_right ? 1 : 0;
    EXPECT_EQ(seen.observation.crossings, 1) << "seed " << seed;
    EXPECT_LT(seen.error.mean_mm, 1.0) << "seed " << seed;
  }
  EXPECT_GE(right, scenes);  // ≥ 95 % of 10 scenes is all of them
}

TEST(Perception, EndsFollowThePreviousPolylineInEveryScene) {
  for (std::uint64_t seed = 51; seed <= 58; ++seed) {
    const scene::SceneOptions o = ropeScene(seed, seed % 3 == 0 ? 1 : 0);
    const bool reversed = seed % 2 == 0;
    Eigen::Matrix2Xd previous = o.centreline.colwise() + Eigen::Vector2d(-0.006, 0.005);
    if (reversed) previous = previous.rowwise().reverse().eval();
    const Seen seen = observeScene(o, true, previous);
    EXPECT_EQ(seen.observation.end, EndReference::previous);
    EXPECT_EQ(seen.error.flipped, reversed) << "seed " << seed;
    EXPECT_GT(seen.observation.end_margin, 0.05);
  }
}

TEST(Perception, TapeOfTheRopesColourAndABoxAreRejected) {
  scene::SceneOptions o = ropeScene(61);
  // Away from the rope: the corner regions of the frame the random rope leaves free are not known,
  // so the distractors are placed at points farther than 4 cm from every rope point.
  std::vector<Eigen::Vector2d> spots;
  for (double x = -0.28; x <= 0.2; x += 0.02)
    for (double y = -0.2; y <= 0.14; y += 0.02) {
      bool clear = true;
      for (Eigen::Index i = 0; i < o.centreline.cols() && clear; ++i)
        for (const Eigen::Vector2d& corner :
             {Eigen::Vector2d(x, y), Eigen::Vector2d(x + 0.08, y), Eigen::Vector2d(x, y + 0.06),
              Eigen::Vector2d(x + 0.08, y + 0.06)})
          if ((o.centreline.col(i) - corner).norm() < 0.04) clear = false;
      if (clear) spots.emplace_back(x, y);
    }
  ASSERT_GE(spots.size(), 2U);
  scene::Distractor tape;
  tape.kind = scene::Distractor::Kind::tape;
  tape.start = spots.front();
  tape.end = spots.front() + Eigen::Vector2d(0.08, 0.0);
  tape.width = 0.02;
  scene::Distractor box;
  box.kind = scene::Distractor::Kind::box;
  box.start = spots.back();
  box.end = spots.back() + Eigen::Vector2d(0.06, 0.05);
  o.distractors = {tape, box};
  for (const bool given : {true, false}) {
    const Seen seen = observeScene(o, given);
    EXPECT_LT(seen.error.mean_mm, 1.0) << given;
    EXPECT_TRUE(seen.error.order_right) << given;
  }
}

TEST(Perception, DepthRejectsAFlatTapeOfTheRopesWidthAndColour) {
  scene::SceneOptions o;
  o.seed = 71;
  // A gentle arc across the upper half, the tape straight across the lower half.
  Eigen::Matrix2Xd rope(2, 381);
  for (int i = 0; i <= 380; ++i) {
    const double t = static_cast<double>(i) / 380.0;
    rope.col(i) << -0.19 + 0.38 * t, 0.08 + 0.03 * std::sin(3.0 * t);
  }
  o.centreline = resampleByArcLength(rope, 381);
  o.centreline *= 0.38 / arcLength(o.centreline);
  scene::Distractor tape;
  tape.kind = scene::Distractor::Kind::tape;
  tape.start = {-0.19, -0.1};
  tape.end = {0.19, -0.1};
  tape.width = 0.008;
  o.distractors = {tape};
  // Without depth the tape is a second rope of the same length: refused, not guessed.
  EXPECT_NE(errorOf([&] { (void)observeScene(o, true); }).find("two candidates"), std::string::npos);
  o.depth = true;
  o.depth_noise_std = 0.0005;
  const Seen seen = observeScene(o, true);
  EXPECT_LT(seen.error.mean_mm, 1.0);
}

TEST(Perception, ALensAndATiltedViewAreUndistortedFirst) {
  scene::SceneOptions o = ropeScene(81);
  o.distortion = {-0.12, 0.03, 0.0, 0.0, 0.0};
  o.focal_px = 560.0;
  o.tilt = {0.3, -0.2};
  const scene::Scene frame = scene::renderScene(o);
  const Camera camera = parseCamera(frame.camera.dump());
  ASSERT_TRUE(camera.hasLens());
  // Pixel ↔ table round trip through the lens and the homography.
  const Eigen::Matrix2Xd table = o.centreline.leftCols(50);
  EXPECT_LT((camera.pixelsToTable(camera.tableToPixels(table)) - table).cwiseAbs().maxCoeff(), 1e-6);
  EXPECT_LT(observeScene(o, true).error.mean_mm, 1.0);
}

// The camera file's checks, each naming its field.
TEST(PerceptionCamera, RefusesWhatCannotBeACamera) {
  const std::string size = R"("image_size": [640, 480])";
  const std::string four = R"([{"pixel": [0, 0], "table": [0, 0]}, {"pixel": [640, 0], "table": [0.64, 0]},
                               {"pixel": [0, 480], "table": [0, -0.48]}, {"pixel": [640, 480], "table": [0.64, -0.48]}])";
  EXPECT_NO_THROW(parseCamera("{" + size + R"(, "table_points": )" + four + "}"));
  EXPECT_NE(
      errorOf([&] {
        parseCamera(
            "{" + size +
            R"(, "table_points": [{"pixel": [0, 0], "table": [0, 0]}, {"pixel": [1, 0], "table": [1, 0]},
                                                             {"pixel": [0, 1], "table": [0, 1]}]})");
      }).find("table_points: has 3 points; a homography needs at least 4"),
      std::string::npos);
  EXPECT_NE(
      errorOf([&] {
        parseCamera(
            "{" + size +
            R"(, "table_points": [{"pixel": [0, 0], "table": [0, 0]}, {"pixel": [10, 10], "table": [1, 0]},
                {"pixel": [20, 20], "table": [0, 1]}, {"pixel": [30, 30], "table": [1, 1]}]})");
      }).find("table_points: the pixels lie on one line"),
      std::string::npos);
  EXPECT_NE(errorOf([&] { parseCamera("{" + size + "}"); }).find("table_points: is required"),
            std::string::npos);
  EXPECT_NE(
      errorOf([&] { parseCamera(R"({"table_points": )" + four + "}"); }).find("image_size: is required"),
      std::string::npos);
  EXPECT_NE(errorOf([&] {
              parseCamera("{" + size + R"(, "table_points": )" + four +
                          R"(, "rope": {"hsv_low": [200, 0, 0], "hsv_high": [10, 255, 255]}})");
            }).find("rope.hsv_low[0]"),
            std::string::npos);
  EXPECT_NE(errorOf([&] {
              parseCamera("{" + size + R"(, "table_points": )" + four +
                          R"(, "rope": {"hsv_low": [0, 200, 0], "hsv_high": [10, 100, 255]}})");
            }).find("rope.hsv_low[1]: is above rope.hsv_high"),
            std::string::npos);
  EXPECT_NE(
      errorOf([&] {
        parseCamera("{" + size + R"(, "table_points": )" + four + R"(, "distortion": [0, 0, 0, 0, 0]})");
      }).find("distortion: needs camera_matrix"),
      std::string::npos);
  EXPECT_NE(errorOf([&] {
              parseCamera("{" + size + R"(, "homography": [[1, 0, 0], [0, 1, 0], [0, 0, 0]]})");
            }).find("homography"),
            std::string::npos);
  EXPECT_NE(errorOf([&] {
              parseCamera("{" + size + R"(, "table_points": )" + four + R"(, "colour": 1})");
            }).find("colour"),
            std::string::npos);
  // A hue range that wraps (a red rope) is a range, not an error.
  const Camera red = parseCamera("{" + size + R"(, "table_points": )" + four +
                                 R"(, "rope": {"hsv_low": [170, 100, 50], "hsv_high": [10, 255, 255]}})");
  ASSERT_TRUE(red.rope.has_value());
  EXPECT_TRUE(red.rope->wraps());
  // The homography maps the given pixels onto their table points.
  const Camera plain = parseCamera("{" + size + R"(, "table_points": )" + four + "}");
  Eigen::Matrix2Xd corner(2, 1);
  corner << 640, 480;
  EXPECT_LT((plain.pixelsToTable(corner) - Eigen::Vector2d(0.64, -0.48)).norm(), 1e-7);
}

TEST(PerceptionBadInput, EachRefusalNamesItsCause) {
  scene::SceneOptions o = ropeScene(91);
  const scene::Scene frame = scene::renderScene(o);
  nlohmann::json camera_json = frame.camera;
  camera_json["rope"] = kRedRope;
  const Camera camera = parseCamera(camera_json.dump());
  ObserveOptions options;
  options.rope_length = 0.38;
  // Another size than the camera's.
  cv::Mat small;
  cv::resize(frame.bgr, small, cv::Size(320, 240));
  EXPECT_NE(errorOf([&] {
              (void)observe(camera, viewOf(small), nullptr, options);
            }).find("image: is 320×240 pixels, the camera file's image_size 640×480"),
            std::string::npos);
  // No rope: a blank table.
  const cv::Mat blank(480, 640, CV_8UC3, cv::Scalar(170, 185, 195));
  const std::string none = errorOf([&] { (void)observe(camera, viewOf(blank), nullptr, options); });
  EXPECT_NE(none.find("rope.hsv_low/rope.hsv_high: no rope found: 0.00 % of pixels matched"),
            std::string::npos)
      << none;
  // A rope of another length than the task's.
  options.rope_length = 0.6;
  EXPECT_NE(
      errorOf([&] { (void)observe(camera, viewOf(frame.bgr), nullptr, options); }).find("more than 10 % off"),
      std::string::npos);
  // Partly outside the frame.
  scene::SceneOptions outside = o;
  scene::Scene cut;
  for (double shift = 0.05; shift < 0.6; shift += 0.01) {
    outside.centre_table = Eigen::Vector2d(shift, 0.0);
    cut = scene::renderScene(outside);
    if (cut.hidden_fraction > 0.2) break;
  }
  ASSERT_GT(cut.hidden_fraction, 0.2);
  ASSERT_LT(cut.hidden_fraction, 0.8);
  nlohmann::json cut_json = cut.camera;
  cut_json["rope"] = kRedRope;
  options.rope_length = 0.38;
  const std::string message =
      errorOf([&] { (void)observe(parseCamera(cut_json.dump()), viewOf(cut.bgr), nullptr, options); });
  EXPECT_NE(message.find("partly outside the frame"), std::string::npos) << message;
}

TEST(PerceptionFile, TheObservationFileIsWhatReplanReads) {
  const scene::SceneOptions o = ropeScene(95);
  const Seen seen = observeScene(o, true);
  const std::string text = observationToJson(seen.observation);
  const RopeObservation read = parseObservation(text, 0.38);
  ASSERT_EQ(read.points.cols(), seen.observation.positions.cols());
  EXPECT_LT((read.points - seen.observation.positions).cwiseAbs().maxCoeff(), 1e-6);
  const nlohmann::json json = nlohmann::json::parse(text);
  for (const char* key :
       {"positions", "pixels", "length", "occluded", "crossings", "end", "end_margin", "width_px"})
    EXPECT_TRUE(json.contains(key)) << key;
  EXPECT_EQ(json["pixels"].size(), json["positions"].size());
  // A previous polyline from an observation file, a task file or a bare list.
  EXPECT_EQ(parseRopePolyline(text, "prev").cols(), read.points.cols());
  EXPECT_EQ(parseRopePolyline(R"({"initial": [[0, 0], [1, 0]], "target": [[0, 0], [1, 0]]})", "prev").cols(),
            2);
  EXPECT_EQ(parseRopePolyline("[[0, 0], [0.5, 0], [1, 0]]", "prev").cols(), 3);
  EXPECT_NE(
      errorOf([] { (void)parseRopePolyline(R"({"shape": []})", "prev.json"); }).find("prev.json: must be"),
      std::string::npos);
}

// A gripper over most of the rope (trackdlo #81 crashed there): a refusal, never the gripper's
// own centreline taken for the rope, whether the colour is given or found against the table.
TEST(PerceptionBadInput, AHandOverMostOfTheRopeIsARefusal) {
  for (const double hidden : {0.6, 0.9, 1.2}) {
    for (const bool given : {true, false}) {
      scene::SceneOptions o = ropeScene(99);
      o.occluder = scene::Occluder{0.5, hidden, 0.05};
      const std::string message = errorOf([&] { (void)observeScene(o, given); });
      EXPECT_TRUE(message.find("no rope found") != std::string::npos ||
                  message.find("more than 10 % off") != std::string::npos)
          << hidden << " " << given << ": " << message;
    }
  }
}

// `dloplan observe` end to end: the file, the overlay, and nothing written on bad input.
TEST(PerceptionCli, ObserveWritesTheFileAndTheOverlayOrNothing) {
  std::string pattern = (fs::temp_directory_path() / "dloplan_observe_XXXXXX").string();
  ASSERT_NE(::mkdtemp(pattern.data()), nullptr);
  const fs::path dir = pattern;
  scene::SceneOptions o = ropeScene(97);
  degrade(o);
  const scene::Scene frame = scene::renderScene(o);
  cv::imwrite((dir / "frame.png").string(), frame.bgr);
  std::ofstream(dir / "camera.json") << frame.camera.dump();
  const auto run = [&](const std::string& args) {
    const std::string command =
        "cd '" + dir.string() + "' && '" + DLOPLAN_CLI + "' observe " + args + " 2>stderr.txt";
    const int status = std::system(command.c_str());
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  };
  const auto stderr_text = [&] {
    std::ifstream in(dir / "stderr.txt");
    std::stringstream s;
    s << in.rdbuf();
    return s.str();
  };
  ASSERT_EQ(run("frame.png --camera camera.json -o obs.json --overlay overlay.png --task '" +
                std::string(DLOPLAN_SOURCE_DIR) + "/examples/s_shape.json'"),
            0)
      << stderr_text();
  const RopeObservation read = loadObservation(dir / "obs.json", 0.38);
  EXPECT_LT(scene::compareCentrelines(read.points, frame.truth).mean_mm, 1.5);
  const cv::Mat overlay = cv::imread((dir / "overlay.png").string());
  EXPECT_EQ(overlay.cols, 640);
  EXPECT_EQ(overlay.rows, 480);

  // Bad input: exit 2, one line naming the cause, no file.
  cv::imwrite((dir / "small.png").string(), cv::Mat(240, 320, CV_8UC3, cv::Scalar(170, 185, 195)));
  std::ofstream(dir / "empty.png") << "";
  for (const auto& [args, names] : std::vector<std::pair<std::string, std::string>>{
           {"small.png --camera camera.json -o bad.json", "image_size 640×480"},
           {"empty.png --camera camera.json -o bad.json", "empty.png is empty"},
           {"camera.json --camera camera.json -o bad.json", "not an image"},
           {"frame.png --camera frame.png -o bad.json", "frame.png"},
           {"frame.png --camera camera.json -o bad.json --overlay bad.jpg", "--overlay"},
           {"frame.png --camera camera.json -o frame.png", "is an input"}}) {
    EXPECT_EQ(run(args), 2) << args;
    const std::string err = stderr_text();
    EXPECT_EQ(std::count(err.begin(), err.end(), '\n'), 1) << err;
    EXPECT_NE(err.find(names), std::string::npos) << args << ": " << err;
    EXPECT_FALSE(fs::exists(dir / "bad.json")) << args;
    EXPECT_FALSE(fs::exists(dir / "bad.jpg")) << args;
  }
  EXPECT_EQ(cv::imread((dir / "frame.png").string()).cols, 640);  // the input is still there

  // `dloplan observe` is dloplan-observe beside dloplan: without it, one line that says so.
  fs::copy_file(DLOPLAN_CLI, dir / "dloplan");
  const int alone = std::system(("cd '" + dir.string() +
                                 "' && ./dloplan observe frame.png --camera camera.json -o "
                                 "bad.json 2>stderr.txt")
                                    .c_str());
  EXPECT_EQ(WIFEXITED(alone) ? WEXITSTATUS(alone) : -1, 2);
  EXPECT_NE(stderr_text().find("dloplan-observe cannot be run"), std::string::npos) << stderr_text();
  EXPECT_FALSE(fs::exists(dir / "bad.json"));
  EXPECT_EQ(run("--help >/dev/null"), 0);
  std::error_code ec;
  fs::remove_all(dir, ec);
}

}  // namespace
}  // namespace dloplan::perception
