// Smoke program for the synthetic scenes: renders a few to /tmp/scene_*.png to look at, times them,
// and prints the centreline metrics on cases whose answer is obvious.

#include "support/scene.hpp"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <string>
#include <utility>
#include <vector>

namespace {

using dloplan::scene::CentrelineError;
using dloplan::scene::compareCentrelines;
using dloplan::scene::Distractor;
using dloplan::scene::Occluder;
using dloplan::scene::randomRope;
using dloplan::scene::renderScene;
using dloplan::scene::Scene;
using dloplan::scene::SceneOptions;

double cpuMs() {
  timespec t{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return 1e3 * static_cast<double>(t.tv_sec) + 1e-6 * static_cast<double>(t.tv_nsec);
}

// Fastest of a few renders, so that a cold cache does not count: wall time, and the CPU time of
// all threads (steadier on a busy machine).
std::pair<double, double> renderMs(const SceneOptions& o) {
  double wall = 1e9, cpu = 1e9;
  for (int k = 0; k < 7; ++k) {
    const auto t0 = std::chrono::steady_clock::now();
    const double c0 = cpuMs();
    const Scene s = renderScene(o);
    cpu = std::min(cpu, cpuMs() - c0);
    wall = std::min(wall,
                    std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
  }
  return {wall, cpu};
}

// Share of the visible, unoccluded truth pixels where the image is reddish (the rope is there).
double ropeAtTruth(const Scene& s, const SceneOptions& o) {
  int seen = 0, red = 0;
  for (Eigen::Index i = 0; i < s.truth_pixels.cols(); i += 5) {
    const Eigen::Vector2d px = s.truth_pixels.col(i);
    const int u = static_cast<int>(std::lround(px.x())), v = static_cast<int>(std::lround(px.y()));
    if (u < 0 || v < 0 || u >= o.width || v >= o.height) continue;
    const cv::Vec3b c = s.bgr.at<cv::Vec3b>(v, u);
    if (c[0] < 70 && c[1] < 70 && c[2] < 70) continue;  // under the occluder
    ++seen;
    if (c[2] > c[1] + 40 && c[2] > c[0] + 40) ++red;
  }
  return seen > 0 ? static_cast<double>(red) / seen : 0.0;
}

void show(const std::string& name, const SceneOptions& o) {
  const Scene s = renderScene(o);
  cv::imwrite("/tmp/scene_" + name + ".png", s.bgr);
  if (!s.depth.empty()) {
    cv::Mat vis;
    double lo = 0.0, hi = 0.0;
    cv::minMaxLoc(s.depth, &lo, &hi);
    s.depth.convertTo(vis, CV_8U, 255.0 / std::max(1.0, hi - lo), -lo * 255.0 / std::max(1.0, hi - lo));
    cv::imwrite("/tmp/scene_" + name + "_depth.png", vis);
  }
  // The truth drawn over the frame, to check that the lens and perspective agree with it.
  cv::Mat overlay = s.bgr.clone();
  for (Eigen::Index i = 0; i < s.truth_pixels.cols(); i += 8) {
    const Eigen::Vector2d px = s.truth_pixels.col(i);
    if (px.allFinite())
      cv::circle(overlay, cv::Point(int(std::lround(px.x())), int(std::lround(px.y()))), 0,
                 cv::Scalar(0, 255, 0), -1);
  }
  cv::imwrite("/tmp/scene_" + name + "_truth.png", overlay);
  const auto [wall, cpu] = renderMs(o);
  std::printf("%-10s %6.1f ms (cpu %6.1f ms)  hidden %.3f  rope at truth %.3f\n", name.c_str(), wall, cpu,
              s.hidden_fraction, ropeAtTruth(s, o));
}

void report(const char* what, const CentrelineError& e) {
  std::printf("%-26s mean %7.3f mm  ends %7.3f mm  length %.3f  order %-5s flipped %s\n", what, e.mean_mm,
              e.endpoint_mm, e.length_ratio, e.order_right ? "true" : "false", e.flipped ? "true" : "false");
}

}  // namespace

int main() {
  const Eigen::Vector2d box(0.22, 0.16);
  SceneOptions clean;
  clean.centreline = randomRope(0.5, 0, box, 1);

  show("clean", clean);

  SceneOptions noisy = clean;
  noisy.noise_std = 6.0;
  noisy.blur_sigma = 1.2;
  noisy.jpeg_quality = 60;
  noisy.lighting_gradient = 0.4;
  show("noisy", noisy);

  SceneOptions crossing = clean;
  crossing.centreline = randomRope(0.6, 1, box, 2);
  show("crossing", crossing);
  SceneOptions crossing2 = clean;
  crossing2.centreline = randomRope(0.8, 2, box, 3);
  show("crossing2", crossing2);

  SceneOptions occluded = clean;
  occluded.occluder = Occluder{0.3, 0.12, 0.05};
  show("occluded", occluded);
  SceneOptions tip = clean;
  tip.occluder = Occluder{1.0, 0.12, 0.05};
  show("tip", tip);

  SceneOptions distract = clean;
  distract.distractors.push_back({Distractor::Kind::tape, {-0.25, -0.12}, {0.2, 0.1}, 0.018, {}});
  distract.distractors.push_back({Distractor::Kind::box, {0.12, -0.2}, {0.25, -0.08}, 0.0, {160, 90, 30}});
  distract.depth = true;
  show("distract", distract);

  SceneOptions lens = crossing;
  lens.distortion = {-0.28, 0.09, 0.001, -0.0015, 0.0};
  lens.tilt = Eigen::Vector2d(0.8, -0.5);
  lens.depth = true;
  lens.depth_noise_std = 0.001;
  show("lens", lens);

  SceneOptions outside = clean;
  outside.centre_table = Eigen::Vector2d(0.15, 0.05);
  show("outside", outside);

  // The lens round trip, pixel → table → pixel, over the frame.
  double worst = 0.0;
  for (int v = 0; v < lens.height; v += 40) {
    for (int u = 0; u < lens.width; u += 40) {
      const Eigen::Vector2d px(u, v);
      const Eigen::Vector2d back = dloplan::scene::tableToPixel(lens, dloplan::scene::pixelToTable(lens, px));
      worst = std::max(worst, (back - px).norm());
    }
  }
  std::printf("lens round trip: worst %.2e px\ncamera: %s\n", worst, renderScene(lens).camera.dump().c_str());

  // Metrics on cases whose answer is obvious.
  const Eigen::Matrix2Xd truth = crossing.centreline;
  report("truth vs itself", compareCentrelines(truth, truth));
  report("reversed", compareCentrelines(truth.rowwise().reverse(), truth));
  Eigen::Matrix2Xd shifted = truth;
  shifted.row(1).array() += 0.001;
  report("shifted 1 mm in y", compareCentrelines(shifted, truth));
  Eigen::Matrix2Xd offset = truth;  // 1 mm along the normal: 1 mm from the truth everywhere
  for (Eigen::Index i = 0; i < truth.cols(); ++i) {
    const Eigen::Vector2d t =
        truth.col(std::min(i + 1, truth.cols() - 1)) - truth.col(std::max<Eigen::Index>(i - 1, 0));
    offset.col(i) += 0.001 * Eigen::Vector2d(-t.y(), t.x()).normalized();
  }
  report("offset 1 mm (normal)", compareCentrelines(offset, truth));
  Eigen::Matrix2Xd sparse(2, (truth.cols() - 1) / 25 + 1);
  for (Eigen::Index i = 0; i < sparse.cols(); ++i) sparse.col(i) = truth.col(i * 25);
  report("sparse (25 mm)", compareCentrelines(sparse, truth));
  // The shortcut: along the truth to the crossing, then straight on along the later strand.
  Eigen::Index first = -1, second = -1;
  for (Eigen::Index i = 0; i + 1 < truth.cols() && first < 0; ++i) {
    for (Eigen::Index j = i + 2; j + 1 < truth.cols(); ++j) {
      const Eigen::Vector2d a = truth.col(i), b = truth.col(i + 1), c = truth.col(j), d = truth.col(j + 1);
      const auto side = [](const Eigen::Vector2d& p, const Eigen::Vector2d& q, const Eigen::Vector2d& r) {
        return (q - p).x() * (r - p).y() - (q - p).y() * (r - p).x();
      };
      if (side(a, b, c) * side(a, b, d) <= 0.0 && side(c, d, a) * side(c, d, b) <= 0.0) {
        first = i;
        second = j;
        break;
      }
    }
  }
  if (first >= 0) {
    Eigen::Matrix2Xd shortcut(2, first + 1 + truth.cols() - second - 1);
    shortcut << truth.leftCols(first + 1), truth.rightCols(truth.cols() - second - 1);
    report("shortcut across the loop", compareCentrelines(shortcut, truth));
  }
  // A fold back: to the far end, then half of it again backwards.
  const Eigen::Index half = truth.cols() / 2;
  Eigen::Matrix2Xd folded(2, truth.cols() + half);
  folded << truth, truth.rightCols(half).rowwise().reverse();
  report("folded back", compareCentrelines(folded, truth));
  return 0;
}
