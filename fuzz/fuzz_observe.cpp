// libFuzzer target: the camera pipeline (dloplan observe) on arbitrary bytes. Up to the first 0
// byte they are a camera file (parseCamera); the rest makes a frame of the camera's image_size
// (at most 64 × 64, larger cameras are skipped to keep each run fast) and the options:
//   [flags] [rope length] [spacing] [3 previous points: u, v] [pixels...]
// flags: 1 rope_length, 2 previous, 4 a depth frame, 8 RGB order, 16 one bit per pixel (rope or
// table colour, so that rope-like shapes are easy to reach) instead of raw BGR bytes, 32 the
// overlay. Missing bytes are 0; the pixel bytes repeat to fill the frame.

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "dloplan/model/polyline.hpp"
#include "dloplan/perception/camera.hpp"
#include "dloplan/perception/observe.hpp"
#include "fuzz_common.hpp"

namespace {

constexpr int kMaxSide = 64;
constexpr std::size_t kHeader = 9;  // flags, rope length, spacing, 3 × (u, v)

// The checks on what observe() accepted: what replan and the observation file rely on.
void checkObservation(const dloplan::perception::Observation& o,
                      const dloplan::perception::ObserveOptions& options) {
  using dloplan::fuzz::finding;
  if (o.positions.cols() < 2 || o.pixels.cols() != o.positions.cols())
    finding("an observation without a polyline");
  if (!o.positions.allFinite() || !o.pixels.allFinite()) finding("a non-finite point in an observation");
  if (!std::isfinite(o.length) || !(o.length > 0.0))
    finding("an observation without a positive finite length");
  if (options.rope_length && std::abs(o.length / *options.rope_length - 1.0) > 0.1 + 1e-9)
    finding("an observation more than 10 % off the rope's length");
  if (o.crossings < 0 || !std::isfinite(o.end_margin) || !std::isfinite(o.width_px))
    finding("an observation with a bad crossing count, end margin or width");
  for (const auto& [a, b] : o.occluded) {
    if (!(a >= 0.0 && a < b && b <= o.length * (1.0 + 1e-9))) finding("a hidden span outside the rope");
  }
  // The file it makes reads back as a polyline (replan --observed, observe --previous).
  const Eigen::Matrix2Xd back =
      dloplan::perception::parseRopePolyline(dloplan::perception::observationToJson(o), "observation");
  if (back.cols() != o.positions.cols()) finding("the observation file does not read back");
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace dloplan;
  using namespace dloplan::perception;
  const std::uint8_t* split = std::find(data, data + size, std::uint8_t{0});
  std::optional<Camera> camera;
  fuzz::expectOnlyInputErrors(
      [&] { camera = parseCamera(fuzz::asText(data, static_cast<std::size_t>(split - data))); });
  if (!camera || camera->width > kMaxSide || camera->height > kMaxSide) return 0;
  const std::uint8_t* rest = split == data + size ? split : split + 1;
  const auto rest_size = static_cast<std::size_t>(data + size - rest);
  const auto byte = [&](std::size_t i) -> std::uint8_t {
    return i < rest_size ? rest[i] : 0;
  };
  const std::uint8_t flags = byte(0);
  const int w = camera->width, h = camera->height;

  // The frame: raw bytes, or one bit per pixel choosing the rope's colour or the table's.
  const std::uint8_t* pixels = rest + std::min(kHeader, rest_size);
  const std::size_t pixel_bytes = rest_size - std::min(kHeader, rest_size);
  const auto pixel_byte = [&](std::size_t i) -> std::uint8_t {
    return pixel_bytes == 0 ? 0 : pixels[i % pixel_bytes];
  };
  const bool bits = (flags & 16) != 0;
  const auto count = static_cast<std::size_t>(w) * static_cast<std::size_t>(h);
  const auto rope_at = [&](std::size_t p) {
    return ((pixel_byte(p / 8) >> (p % 8)) & 1) != 0;
  };
  Image frame;
  frame.width = w;
  frame.height = h;
  frame.bgr.resize(count * 3);
  for (std::size_t p = 0; p < count; ++p) {
    for (std::size_t c = 0; c < 3; ++c) {
      static constexpr std::uint8_t kRope[3] = {40, 40, 210}, kTable[3] = {170, 185, 195};  // BGR
      frame.bgr[3 * p + c] = bits ? (rope_at(p) ? kRope[c] : kTable[c]) : pixel_byte(3 * p + c);
    }
  }
  ImageView view = frame.view();
  if ((flags & 8) != 0) view.order = ImageView::Order::rgb;

  // Depth: the rope 8 units above a table 600 away in the bit mode, else the bytes in pairs.
  std::vector<std::uint16_t> depth;
  if ((flags & 4) != 0) {
    depth.resize(count);
    for (std::size_t p = 0; p < count; ++p) {
      depth[p] = bits ? static_cast<std::uint16_t>(rope_at(p) ? 592 : 600)
                      : static_cast<std::uint16_t>(pixel_byte(2 * p) | (pixel_byte(2 * p + 1) << 8));
    }
  }
  const DepthView depth_view{depth.data(), w, h, 0};

  ObserveOptions options;
  if ((flags & 1) != 0) options.rope_length = 0.005 * (1 + byte(1));  // 5 mm to 1.28 m
  options.spacing = 0.0005 * (1 + byte(2) % 40);                      // 0.5 to 20 mm
  options.keep_debug = (flags & 32) != 0;
  if ((flags & 2) != 0) {
    // Three pixels on the table, as the CLI's --previous file would be: a polyline that
    // parseRopePolyline accepts (at least 2 points, a positive finite length).
    Eigen::Matrix2Xd corners(2, 3);
    for (Eigen::Index i = 0; i < 3; ++i) {
      corners(0, i) = byte(3 + 2 * static_cast<std::size_t>(i)) % (w + 1);
      corners(1, i) = byte(4 + 2 * static_cast<std::size_t>(i)) % (h + 1);
    }
    const Eigen::Matrix2Xd previous = camera->pixelsToTable(corners);
    const double length = arcLength(previous);
    if (!(previous.allFinite() && length > 0.0 && std::isfinite(length))) return 0;
    options.previous = previous;
  }

  fuzz::expectOnlyInputErrors([&] {
    const Observation observation = observe(*camera, view, depth.empty() ? nullptr : &depth_view, options);
    checkObservation(observation, options);
    if (options.keep_debug && overlayPng(view, observation).empty()) fuzz::finding("an empty overlay");
  });
  return 0;
}
