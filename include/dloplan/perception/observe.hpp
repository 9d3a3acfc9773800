#pragma once

// The rope's centreline from one top-down camera frame (docs/perception.md): segmentation,
// thinning, a skeleton graph, crossings paired by least bending, gaps bridged, ordered, resampled
// and mapped to the table. The result is an observation file that `replan --observed` and
// calibration trials read.

#include <Eigen/Core>

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "dloplan/perception/camera.hpp"

namespace dloplan::perception {

// A colour frame, 8 bits per channel, rows `stride` bytes apart. Not owned.
struct ImageView {
  enum class Order { rgb, bgr };
  const std::uint8_t* data = nullptr;
  int width = 0;
  int height = 0;
  std::ptrdiff_t stride = 0;  // bytes; 0: width * 3
  Order order = Order::bgr;
};
// A 16-bit depth frame (units of Camera::depth_scale; 0: no reading). Not owned.
struct DepthView {
  const std::uint16_t* data = nullptr;
  int width = 0;
  int height = 0;
  std::ptrdiff_t stride = 0;  // bytes; 0: width * 2
};

// An image in memory (what loadImage reads): BGR rows, or 16-bit depth.
struct Image {
  int width = 0;
  int height = 0;
  std::vector<std::uint8_t> bgr;     // width * height * 3
  std::vector<std::uint16_t> depth;  // width * height
  [[nodiscard]] ImageView view() const {
    return {bgr.data(), width, height, static_cast<std::ptrdiff_t>(width) * 3, ImageView::Order::bgr};
  }
  [[nodiscard]] DepthView depthView() const {
    return {depth.data(), width, height, static_cast<std::ptrdiff_t>(width) * 2};
  }
};
// PNG, JPEG, ... (colour), or a 16-bit PNG (depth); InputError naming `field` when the file is
// unreadable, empty or not of that kind.
Image loadImage(const std::filesystem::path& path, const std::string& field);
Image loadDepthImage(const std::filesystem::path& path, const std::string& field);

struct ObserveOptions {
  // The rope's length (m), from the task: candidates of another length are rejected, a visible
  // length more than 10 % off is an error.
  std::optional<double> rope_length;
  // An earlier polyline of the same rope (m): which end comes first, and a prior for bridging
  // what is hidden (a gripper over an end is filled in from it).
  std::optional<Eigen::Matrix2Xd> previous;
  // Spacing of the written polyline (m).
  double spacing = 0.004;
  // Keep the mask, the skeleton and the graph for an overlay (Observation::debug).
  bool keep_debug = false;
};

// What decided which end is listed first.
enum class EndReference { previous, image };

struct Observation {
  Eigen::Matrix2Xd positions;  // table (m), ordered along the rope, `spacing` apart
  Eigen::Matrix2Xd pixels;     // the same points in the image (distorted pixels)
  double length = 0.0;         // m
  // Arc-length intervals (m from positions' first point) that were not seen but bridged: under a
  // gripper or hand, at a crossing's centre not, only where the rope was hidden.
  std::vector<std::pair<double, double>> occluded;
  int crossings = 0;
  EndReference end = EndReference::image;
  // How clearly the reference decided the end: the other orientation's mean end distance minus
  // this one's (m; image: 0).
  double end_margin = 0.0;
  double width_px = 0.0;       // the rope's width found in the image
  double matched_share = 0.0;  // share of the frame's pixels segmented as rope

  struct Timings {
    double segment = 0.0, skeleton = 0.0, graph = 0.0, order = 0.0, total = 0.0;  // s
  } seconds;

  // With keep_debug: for an overlay.
  struct Debug {
    std::vector<std::uint8_t> mask;      // width × height, 255 = rope
    std::vector<std::uint8_t> skeleton;  // width × height, 255 = skeleton after pruning
    std::vector<Eigen::Vector2d> crossing_pixels;
    std::vector<std::pair<Eigen::Vector2d, Eigen::Vector2d>> bridges;  // pixel ends of each bridge
    int width = 0, height = 0;
  };
  std::optional<Debug> debug;
};

// InputError naming the field or the problem: the image's size differs from the camera's, no
// rope is found ("rope.hsv_low/hsv_high: ... 0.0 % of pixels matched"), a visible length more than
// 10 % off `rope_length`, two candidates that both fit.
Observation observe(const Camera& camera, const ImageView& image, const DepthView* depth,
                    const ObserveOptions& options);

// A polyline of the rope for ObserveOptions::previous, from a JSON text: an observation file (its
// "positions"), a task file (its "initial") or a bare list of points [[x, y], ...] (m).
// InputError naming `field`.
Eigen::Matrix2Xd parseRopePolyline(std::string_view json_text, const std::string& field);
Eigen::Matrix2Xd loadRopePolyline(const std::filesystem::path& path, const std::string& field);

// The observation file: {"positions", "pixels", "length", "occluded", "crossings", "end",
// "end_margin", "width_px"} (docs/files.md).
std::string observationToJson(const Observation& observation);

// The frame with the mask tinted, the skeleton, crossings, bridges and the result drawn over it,
// as PNG bytes. Needs an observation made with keep_debug.
std::string overlayPng(const ImageView& image, const Observation& observation);

}  // namespace dloplan::perception
