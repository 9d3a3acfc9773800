// The camera pipeline on rendered scenes with known centrelines (docs/perception.md): for each kind
// of scene, the median and 90th percentile of the frame error (symmetric mean distance between the
// estimated and true centrelines, mm), the endpoint error, the length ratio, the share of scenes
// observed in the right order, the share with the first end as --previous's, and the time per
// frame on one core.
//
//   dloplan_bench_perception [--scenes 40] [--seed 1] [--kinds clean,degraded,...] [--colour given|auto]
//                            [--save DIR]   (every frame, its camera file and the overlay, into DIR)
//
// Kinds: clean; degraded (noise 6 grey levels, blur σ 1 px, a 40 % lighting gradient, JPEG 80);
// hidden30 (degraded, a gripper over 30 % of the rope); tip (degraded, a gripper over one end,
// 7 % hidden, --previous given); crossing1 and crossing2 (one or two self-crossings, 0.6 m ropes);
// distractors (a tape of the rope's colour 2 cm wide and a box); lens (radial distortion and a
// tilted view); depth (a tape of the rope's hue, rejected by the depth image). Every scene is
// 640×480 at about 1 mm per pixel with an 8 mm rope, its previous polyline the truth shifted by up
// to 1 cm and listed from a random end.

#include <fmt/format.h>
#include <fmt/ranges.h>
#include <opencv2/core/utility.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <random>
#include <string>
#include <vector>

#include "bench_support.hpp"
#include "dloplan/common/error.hpp"
#include "dloplan/model/polyline.hpp"
#include "dloplan/perception/observe.hpp"
#include "support/scene.hpp"

namespace {

using namespace dloplan;

struct Row {
  std::vector<double> error, endpoint, ratio, seconds;
  int order_right = 0, ends_right = 0, failures = 0, scenes = 0;
  std::string first_failure;
  std::vector<int> wrong_order;
};

double quantile(std::vector<double> v, double q) {
  if (v.empty()) return std::nan("");
  std::sort(v.begin(), v.end());
  return v[static_cast<std::size_t>(std::lround(q * static_cast<double>(v.size() - 1)))];
}

scene::SceneOptions sceneFor(const std::string& kind, std::uint64_t seed) {
  std::mt19937_64 random(seed * 7919 + 13);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  scene::SceneOptions o;
  o.seed = seed;
  const int crossings = kind == "crossing1" ? 1 : kind == "crossing2" ? 2 : 0;
  const double length = crossings == 2 ? 0.8 : crossings == 1 ? 0.6 : 0.38;
  o.centreline = scene::randomRope(length, crossings, {0.27, 0.19}, seed);
  const bool degraded = kind == "degraded" || kind == "hidden30" || kind == "tip";
  if (degraded) {
    o.noise_std = 6.0;
    o.blur_sigma = 1.0;
    o.lighting_gradient = 0.4;
    o.jpeg_quality = 80;
  }
  if (kind == "hidden30") o.occluder = scene::Occluder{0.3 + 0.4 * unit(random), 0.3, 0.05};
  if (kind == "tip") o.occluder = scene::Occluder{unit(random) < 0.5 ? 0.0 : 1.0, 0.14, 0.05};
  if (kind == "distractors" || kind == "depth") {
    // Where the rope is not: a tape strip and a box, placed away from the centreline.
    const auto clear = [&](const Eigen::Vector2d& p) {
      for (Eigen::Index i = 0; i < o.centreline.cols(); ++i)
        if ((o.centreline.col(i) - p).norm() < 0.04) return false;
      return true;
    };
    for (int tries = 0; tries < 200 && o.distractors.size() < (kind == "depth" ? 1U : 2U); ++tries) {
      const Eigen::Vector2d a(-0.28 + 0.56 * unit(random), -0.2 + 0.4 * unit(random));
      const double angle = 6.283 * unit(random);
      const Eigen::Vector2d b = a + 0.1 * Eigen::Vector2d(std::cos(angle), std::sin(angle));
      if (!clear(a) || !clear(b) || !clear(0.5 * (a + b)) || std::abs(b.x()) > 0.3 || std::abs(b.y()) > 0.22)
        continue;
      scene::Distractor d;
      // The depth scene's tape is the rope's own width: only its height tells it apart.
      d.kind = o.distractors.empty() ? scene::Distractor::Kind::tape : scene::Distractor::Kind::box;
      d.width = kind == "depth" ? 0.008 : 0.02;
      d.start = a;
      d.end = d.kind == scene::Distractor::Kind::box ? Eigen::Vector2d(a + Eigen::Vector2d(0.05, 0.04)) : b;
      o.distractors.push_back(d);
    }
    o.depth = kind == "depth";
    o.depth_noise_std = 0.0005;
  }
  if (kind == "lens") {
    o.distortion = {-0.12, 0.03, 0.0, 0.0, 0.0};
    o.focal_px = 560.0;
    o.tilt = {0.3, -0.2};
  }
  return o;
}

}  // namespace

int main(int argc, char** argv) {
  int scenes = 40;
  std::uint64_t seed = 1;
  std::vector<std::string> kinds = {"clean",     "degraded",    "hidden30", "tip",  "crossing1",
                                    "crossing2", "distractors", "lens",     "depth"};
  std::string colour = "given";
  std::string save;  // a folder: every scene's frame, camera file and overlay, for a person to look at
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string flag = argv[i];
    if (flag == "--scenes")
      scenes = std::stoi(argv[i + 1]);
    else if (flag == "--seed")
      seed = std::stoull(argv[i + 1]);
    else if (flag == "--kinds")
      kinds = bench::splitList(argv[i + 1]);
    else if (flag == "--colour")
      colour = argv[i + 1];
    else if (flag == "--save")
      save = argv[i + 1];
    else {
      fmt::print(stderr, "unknown option {}\n", flag);
      return 2;
    }
  }
  cv::setNumThreads(1);  // one core, as the target says
  fmt::print(
      "dloplan_bench_perception: {} scenes per kind, seed {}, rope colour {}, one thread (OpenCV {})\n",
      scenes, seed, colour == "given" ? "given (rope.hsv_low/high)" : "found automatically", CV_VERSION);
  fmt::print("machine: {}\n\n", bench::cpuModel());
  fmt::print("{:<12} {:>9} {:>9} {:>9} {:>9} {:>8} {:>8} {:>8} {:>9} {:>8}\n", "kind", "err med", "err p90",
             "end med", "len med", "order", "ends", "failed", "ms/frame", "fps");
  for (const std::string& kind : kinds) {
    Row row;
    for (int k = 0; k < scenes; ++k) {
      const std::uint64_t scene_seed = seed * 100000 + static_cast<std::uint64_t>(k);
      const scene::SceneOptions options = sceneFor(kind, scene_seed);
      const scene::Scene frame = scene::renderScene(options);
      nlohmann::json camera_json = frame.camera;
      // A red rope: hue wraps around 0/180.
      if (colour == "given")
        camera_json["rope"] = {{"hsv_low", {170, 120, 60}}, {"hsv_high", {10, 255, 255}}};
      const perception::Camera camera = perception::parseCamera(camera_json.dump());
      perception::ObserveOptions observe;
      observe.rope_length = arcLength(options.centreline);
      // The previous frame: the truth shifted by up to 1 cm, listed from a random end.
      std::mt19937_64 random(scene_seed);
      std::uniform_real_distribution<double> unit(-1.0, 1.0);
      Eigen::Matrix2Xd previous =
          options.centreline.colwise() + Eigen::Vector2d(0.007 * unit(random), 0.007 * unit(random));
      const bool reversed = unit(random) < 0.0;
      if (reversed) previous = previous.rowwise().reverse().eval();
      observe.previous = previous;
      ++row.scenes;
      try {
        perception::ImageView view{frame.bgr.data, frame.bgr.cols, frame.bgr.rows,
                                   static_cast<std::ptrdiff_t>(frame.bgr.step),
                                   perception::ImageView::Order::bgr};
        perception::DepthView depth{};
        if (!frame.depth.empty())
          depth = {frame.depth.ptr<std::uint16_t>(), frame.depth.cols, frame.depth.rows,
                   static_cast<std::ptrdiff_t>(frame.depth.step)};
        const auto start = std::chrono::steady_clock::now();
        if (!save.empty()) {
          const std::string name = fmt::format("{}/{}_{}", save, kind, k);
          cv::imwrite(name + ".png", frame.bgr);
          std::ofstream(name + "_camera.json") << camera_json.dump(1);
        }
        perception::ObserveOptions with_debug = observe;
        with_debug.keep_debug = !save.empty();
        const perception::Observation seen =
            perception::observe(camera, view, frame.depth.empty() ? nullptr : &depth, with_debug);
        if (!save.empty())
          std::ofstream(fmt::format("{}/{}_{}_overlay.png", save, kind, k), std::ios::binary)
              << perception::overlayPng(view, seen);
        row.seconds.push_back(
            std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
        const scene::CentrelineError error =
            scene::compareCentrelines(seen.positions, frame.truth, options.rope_width);
        row.error.push_back(error.mean_mm);
        row.endpoint.push_back(error.endpoint_mm);
        row.ratio.push_back(error.length_ratio);
        row.order_right += error.order_right ? 1 : 0;
        if (!error.order_right) row.wrong_order.push_back(k);
        // Listed from previous's first end: flipped against the truth exactly when previous is.
        row.ends_right += error.flipped == reversed ? 1 : 0;
      } catch (const InputError& e) {
        ++row.failures;
        if (row.first_failure.empty()) row.first_failure = fmt::format("scene {}: {}", k, e.what());
      }
    }
    const double ms = 1e3 * quantile(row.seconds, 0.5);
    fmt::print("{:<12} {:>9.3f} {:>9.3f} {:>9.2f} {:>9.4f} {:>5}/{:<2} {:>5}/{:<2} {:>8} {:>9.2f} {:>8.0f}\n",
               kind, quantile(row.error, 0.5), quantile(row.error, 0.9), quantile(row.endpoint, 0.5),
               quantile(row.ratio, 0.5), row.order_right, row.scenes, row.ends_right, row.scenes,
               row.failures, ms, 1e3 / ms);
    if (!row.first_failure.empty()) fmt::print("  first failure: {}\n", row.first_failure);
    if (!row.wrong_order.empty())
      fmt::print("  order wrong in scenes {}\n", fmt::join(row.wrong_order, ", "));
  }
  fmt::print(
      "\nerr: symmetric mean distance to the true centreline (mm); end: mean of both ends' errors (mm); len: "
      "length ratio; order: estimated arc length monotone in the true one; ends: first end as --previous's; "
      "failed: observe refused the frame (counted as wrong in order and ends)\n");
  return 0;
}
