#include "dloplan/perception/observe.hpp"

#include <fmt/format.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "dloplan/common/error.hpp"
#include "dloplan/io/atomic_file.hpp"
#include "dloplan/model/polyline.hpp"
#include "io/json_reader.hpp"
#include "stages.hpp"

namespace dloplan::perception {

namespace {

using Clock = std::chrono::steady_clock;
double since(Clock::time_point t) {
  return std::chrono::duration<double>(Clock::now() - t).count();
}

constexpr double kSameRope = 0.1;  // as the observation file's check: lengths further apart are another rope

Eigen::Matrix2Xd toMatrix(const std::vector<Eigen::Vector2d>& points) {
  Eigen::Matrix2Xd m(2, static_cast<Eigen::Index>(points.size()));
  for (std::size_t i = 0; i < points.size(); ++i) m.col(static_cast<Eigen::Index>(i)) = points[i];
  return m;
}

// Pixel points 1 px apart along the polyline, then smoothed along it by a Gaussian of `sigma`
// samples; each end is reflected through itself so that it keeps its place and direction.
Eigen::Matrix2Xd smoothAlong(const std::vector<Eigen::Vector2d>& points, double sigma) {
  const Eigen::Matrix2Xd raw = toMatrix(points);
  const double total = arcLength(raw);
  const int n = std::max(2, static_cast<int>(std::ceil(total)) + 1);
  Eigen::Matrix2Xd even = resampleByArcLength(raw, n);
  const int half = static_cast<int>(std::ceil(3.0 * sigma));
  if (half < 1 || n < 3) return even;
  std::vector<double> kernel(2 * static_cast<std::size_t>(half) + 1);
  double sum = 0.0;
  for (std::size_t j = 0; j < kernel.size(); ++j) {
    const double k = static_cast<double>(j) - half;
    sum += kernel[j] = std::exp(-0.5 * k * k / (sigma * sigma));
  }
  for (double& k : kernel) k /= sum;
  const auto at = [&](int i) -> Eigen::Vector2d {
    if (i < 0) return 2.0 * even.col(0) - even.col(std::min(-i, n - 1));
    if (i >= n) return 2.0 * even.col(n - 1) - even.col(std::max(2 * (n - 1) - i, 0));
    return even.col(i);
  };
  Eigen::Matrix2Xd smooth(2, n);
  for (int i = 0; i < n; ++i) {
    Eigen::Vector2d p = Eigen::Vector2d::Zero();
    for (std::size_t j = 0; j < kernel.size(); ++j) p += kernel[j] * at(i + static_cast<int>(j) - half);
    smooth.col(i) = p;
  }
  return smooth;
}

cv::Mat asBgr(const ImageView& image) {
  const std::ptrdiff_t stride =
      image.stride != 0 ? image.stride : static_cast<std::ptrdiff_t>(image.width) * 3;
  // OpenCV does not write through this header: the data stays the caller's.
  cv::Mat view(image.height, image.width, CV_8UC3, const_cast<std::uint8_t*>(image.data),  // NOLINT
               static_cast<std::size_t>(stride));
  if (image.order == ImageView::Order::bgr) return view;
  cv::Mat bgr;
  cv::cvtColor(view, bgr, cv::COLOR_RGB2BGR);
  return bgr;
}

}  // namespace

namespace {

// The file decoded by OpenCV (`flags`: colour or unchanged), or InputError naming `field`.
cv::Mat decodeImage(const std::filesystem::path& path, const std::string& field, int flags) {
  const std::string bytes = readFile(path, field);
  if (bytes.empty()) throw InputError(field, fmt::format("{} is empty", path.string()));
  const std::vector<std::uint8_t> buffer(bytes.begin(), bytes.end());
  cv::Mat decoded = cv::imdecode(buffer, flags);
  if (decoded.empty())
    throw InputError(field,
                     fmt::format("{} is not an image OpenCV can read (PNG, JPEG, ...)", path.string()));
  return decoded;
}

}  // namespace

Image loadImage(const std::filesystem::path& path, const std::string& field) {
  const cv::Mat decoded = decodeImage(path, field, cv::IMREAD_COLOR);
  Image image;
  image.width = decoded.cols;
  image.height = decoded.rows;
  image.bgr.resize(decoded.total() * 3);
  decoded.copyTo(cv::Mat(decoded.rows, decoded.cols, CV_8UC3, image.bgr.data()));
  return image;
}

Image loadDepthImage(const std::filesystem::path& path, const std::string& field) {
  const cv::Mat decoded = decodeImage(path, field, cv::IMREAD_UNCHANGED);
  if (decoded.type() != CV_16UC1) {
    throw InputError(
        field,
        fmt::format("{} must be a 16-bit single-channel PNG (depth in units of depth_scale)", path.string()));
  }
  Image image;
  image.width = decoded.cols;
  image.height = decoded.rows;
  image.depth.resize(decoded.total());
  decoded.copyTo(cv::Mat(decoded.rows, decoded.cols, CV_16UC1, image.depth.data()));
  return image;
}

Observation observe(const Camera& camera, const ImageView& image, const DepthView* depth,
                    const ObserveOptions& options) {
  const Clock::time_point start = Clock::now();
  if (image.data == nullptr || image.width <= 0 || image.height <= 0) throw InputError("image", "is empty");
  if (image.width != camera.width || image.height != camera.height) {
    throw InputError("image", fmt::format("is {}×{} pixels, the camera file's image_size {}×{}", image.width,
                                          image.height, camera.width, camera.height));
  }
  if (options.rope_length && !(*options.rope_length > 0.0))
    throw InputError("rope_length", "must be positive");
  if (!(options.spacing > 0.0) || !(options.spacing <= 0.1))
    throw InputError("spacing", "must be in (0, 0.1] m");
  const cv::Mat bgr = asBgr(image);
  cv::Mat depth_mat;
  if (depth != nullptr) {
    if (depth->data == nullptr || depth->width != camera.width || depth->height != camera.height) {
      throw InputError("depth", fmt::format("is {}×{} pixels, the camera file's image_size {}×{}",
                                            depth->width, depth->height, camera.width, camera.height));
    }
    const std::ptrdiff_t stride =
        depth->stride != 0 ? depth->stride : static_cast<std::ptrdiff_t>(depth->width) * 2;
    depth_mat =
        cv::Mat(depth->height, depth->width, CV_16UC1, const_cast<std::uint16_t*>(depth->data),  // NOLINT
                static_cast<std::size_t>(stride));
  }

  Observation out;
  Clock::time_point stage = Clock::now();
  const detail::Segmentation segmentation =
      detail::segmentRope(camera, bgr, depth != nullptr ? &depth_mat : nullptr);
  out.matched_share = segmentation.matched_share;
  out.seconds.segment = since(stage);
  const int rope_pixels = cv::countNonZero(segmentation.mask);
  const auto no_rope = [&]() {
    return InputError(
        camera.rope ? "rope.hsv_low/rope.hsv_high" : "image",
        fmt::format("no rope found: {:.2f} % of pixels matched {}", 100.0 * out.matched_share,
                    camera.rope ? fmt::format("the colour [{}, {}, {}]–[{}, {}, {}]", camera.rope->low[0],
                                              camera.rope->low[1], camera.rope->low[2], camera.rope->high[0],
                                              camera.rope->high[1], camera.rope->high[2])
                                : std::string("as differing from the table")));
  };
  if (rope_pixels < 40) throw no_rope();

  std::vector<Eigen::Vector2d> previous_pixels;
  if (options.previous) {
    const Eigen::Matrix2Xd p = camera.tableToPixels(resampleByArcLength(*options.previous, 200));
    for (Eigen::Index i = 0; i < p.cols(); ++i) previous_pixels.emplace_back(p.col(i));
  }
  const auto look = [&](const cv::Mat& rope_mask) {
    const Clock::time_point thinning = Clock::now();
    detail::SkeletonGraph graph = detail::buildSkeletonGraph(rope_mask);
    out.seconds.skeleton += since(thinning);
    if (graph.paths.empty()) throw no_rope();
    const Clock::time_point ordering = Clock::now();
    detail::OrderedRope rope =
        detail::orderRope(graph, camera, options.rope_length, options.previous ? &previous_pixels : nullptr);
    out.seconds.graph += since(ordering);
    return std::make_pair(std::move(graph), std::move(rope));
  };
  auto [graph, rope] = look(segmentation.mask);
  cv::Mat mask = segmentation.mask;
  if (!camera.rope) {
    // Found against the table, the mask also holds whatever else is not the table; a second look
    // in the rope's own colour, read off the first centreline, drops a gripper lying over it.
    stage = Clock::now();
    std::vector<Eigen::Vector2d> seen;
    std::size_t bridge = 0;
    for (std::size_t i = 0; i < rope.pixels.size(); ++i) {
      while (bridge < rope.bridged.size() && rope.bridged[bridge].second < i) ++bridge;
      if (bridge < rope.bridged.size() && i >= rope.bridged[bridge].first) continue;
      seen.push_back(rope.pixels[i]);
    }
    cv::Mat coloured = detail::keepRopeColour(bgr, segmentation.mask, seen, graph.width);
    out.seconds.segment += since(stage);
    if (cv::countNonZero(coloured) != cv::countNonZero(segmentation.mask)) {
      try {
        auto second = look(coloured);
        graph = std::move(second.first);
        rope = std::move(second.second);
        mask = coloured;
      } catch (const InputError&) {
        // The first look stands: the colour was read off a wrong chain, or split the rope.
      }
    }
  }
  out.width_px = graph.width;
  out.crossings = graph.crossings;

  stage = Clock::now();
  // Arc length of every pixel point on the table, for the hidden spans.
  const Eigen::Matrix2Xd raw_table = camera.pixelsToTable(toMatrix(rope.pixels));
  std::vector<double> raw_s(rope.pixels.size(), 0.0);
  for (std::size_t i = 1; i < rope.pixels.size(); ++i)
    raw_s[i] = raw_s[i - 1] +
               (raw_table.col(static_cast<Eigen::Index>(i)) - raw_table.col(static_cast<Eigen::Index>(i - 1)))
                   .norm();
  const Eigen::Matrix2Xd smooth_pixels = smoothAlong(rope.pixels, 0.4 * graph.width);
  const Eigen::Matrix2Xd smooth_table = camera.pixelsToTable(smooth_pixels);
  const double length = arcLength(smooth_table);
  const double scale = raw_s.back() > 0.0 ? length / raw_s.back() : 1.0;
  for (const auto& [a, b] : rope.bridged) {
    const double s0 = raw_s[std::min(a, raw_s.size() - 1)] * scale;
    const double s1 = raw_s[std::min(b, raw_s.size() - 1)] * scale;
    if (s1 > s0) out.occluded.emplace_back(s0, s1);
  }
  std::sort(out.occluded.begin(), out.occluded.end());

  // A rope is long and thin; a wide part that is long enough (a gripper or a hand over most of the
  // rope, picked up with it against the table) is not one.
  const double width_m = graph.width * camera.metresPerPixel(smooth_pixels.col(smooth_pixels.cols() / 2));
  if (length < 12.0 * width_m) {
    throw InputError("image",
                     fmt::format("no rope found: the longest part seen is {:.3f} m long and {:.3f} m wide, "
                                 "not a rope (a gripper or hand over most of it?)",
                                 length, width_m));
  }
  if (options.rope_length) {
    const double off = length / *options.rope_length - 1.0;
    if (std::abs(off) > kSameRope) {
      const char* why = off < 0.0 ? (rope.touches_border ? "partly outside the frame"
                                                         : "part of it hidden, or another object")
                                  : "another object joined to it";
      throw InputError(
          "image", fmt::format("the rope seen is {:.3f} m long, the task's rope {:.3f} m ({:+.0f} %, {}): "
                               "more than {:.0f} % off",
                               length, *options.rope_length, 100.0 * off, why, 100.0 * kSameRope));
    }
  }

  // A camera file whose table points or distortion map the frame onto an absurd table (a fuzzed
  // or mistyped one) would give millions of points: refused, with what to check.
  constexpr double kLongestRope = 100.0;  // m
  constexpr double kMostPoints = 100000.0;
  if (!(length <= kLongestRope)) {
    throw InputError("camera",
                     fmt::format("maps the rope seen onto {:.3g} m of table, more than {:g} m: check "
                                 "its table_points and distortion",
                                 length, kLongestRope));
  }
  if (length / options.spacing > kMostPoints) {
    throw InputError("spacing", fmt::format("{:g} m along a rope of {:.3g} m is more than {:g} points",
                                            options.spacing, length, kMostPoints));
  }
  const int count = std::max(5, static_cast<int>(std::lround(length / options.spacing)) + 1);
  Eigen::Matrix2Xd positions = resampleByArcLength(smooth_table, count);
  // Which end first: the previous observation's, else the end nearer the image's top-left.
  bool flip = false;
  if (options.previous) {
    const Eigen::Matrix2Xd& p = *options.previous;
    const double same =
        (positions.col(0) - p.col(0)).norm() + (positions.col(count - 1) - p.col(p.cols() - 1)).norm();
    const double other =
        (positions.col(0) - p.col(p.cols() - 1)).norm() + (positions.col(count - 1) - p.col(0)).norm();
    flip = other < same;
    out.end = EndReference::previous;
    out.end_margin = 0.5 * std::abs(other - same);
  } else {
    const Eigen::Vector2d a = smooth_pixels.col(0), b = smooth_pixels.col(smooth_pixels.cols() - 1);
    flip = (b.x() + b.y()) < (a.x() + a.y());
    out.end = EndReference::image;
  }
  if (flip) {
    positions = positions.rowwise().reverse().eval();
    for (auto& [a, b] : out.occluded) {
      const double s0 = length - b, s1 = length - a;
      a = s0;
      b = s1;
    }
    std::sort(out.occluded.begin(), out.occluded.end());
  }
  out.positions = positions;
  out.pixels = camera.tableToPixels(positions);
  out.length = length;
  out.seconds.order = since(stage);
  out.seconds.total = since(start);

  if (options.keep_debug) {
    Observation::Debug debug;
    debug.width = camera.width;
    debug.height = camera.height;
    debug.mask.assign(mask.datastart, mask.dataend);
    debug.skeleton.assign(graph.skeleton.datastart, graph.skeleton.dataend);
    debug.crossing_pixels = graph.junctions;
    debug.bridges = rope.bridges;
    out.debug = std::move(debug);
  }
  return out;
}

Eigen::Matrix2Xd parseRopePolyline(std::string_view json_text, const std::string& field) {
  const dloplan::detail::json root = [&] {
    try {
      return dloplan::detail::parseJson(json_text);
    } catch (const InputError& e) {
      throw InputError(field, e.what());
    }
  }();
  const dloplan::detail::json* points = &root;
  std::string name = field;
  if (root.is_object()) {
    if (root.contains("positions")) {
      points = &root["positions"];
      name += ": positions";
    } else if (root.contains("initial")) {
      points = &root["initial"];
      name += ": initial";
    } else {
      throw InputError(field,
                       "must be an observation file (\"positions\"), a task file (\"initial\") or a list "
                       "of points [[x, y], ...]");
    }
  }
  Eigen::Matrix2Xd polyline = dloplan::detail::readPolyline(points, name);
  if (!std::isfinite(arcLength(polyline))) throw InputError(name, "is too long: its length overflows");
  return polyline;
}

Eigen::Matrix2Xd loadRopePolyline(const std::filesystem::path& path, const std::string& field) {
  return parseRopePolyline(readFile(path, field), field);
}

std::string observationToJson(const Observation& observation) {
  // Points one to a line; m to the µm, pixels to 1/1000.
  const auto number = [](double value, double per_unit) {
    return fmt::format("{}", std::round(value * per_unit) / per_unit);
  };
  const auto points = [&](const Eigen::Matrix2Xd& m, double per_unit) {
    std::string out = "[";
    for (Eigen::Index i = 0; i < m.cols(); ++i)
      out += fmt::format("{}\n  [{}, {}]", i > 0 ? "," : "", number(m(0, i), per_unit),
                         number(m(1, i), per_unit));
    return out + "]";
  };
  std::string occluded = "[";
  for (std::size_t i = 0; i < observation.occluded.size(); ++i)
    occluded += fmt::format("{}[{}, {}]", i > 0 ? ", " : "", number(observation.occluded[i].first, 1e6),
                            number(observation.occluded[i].second, 1e6));
  occluded += "]";
  return fmt::format(
      "{{\n \"positions\": {},\n \"pixels\": {},\n \"length\": {},\n \"occluded\": {},\n \"crossings\": {},\n"
      " \"end\": \"{}\",\n \"end_margin\": {},\n \"width_px\": {}\n}}\n",
      points(observation.positions, 1e6), points(observation.pixels, 1e3), number(observation.length, 1e6),
      occluded, observation.crossings, observation.end == EndReference::previous ? "previous" : "image",
      number(observation.end_margin, 1e6), number(observation.width_px, 1e2));
}

namespace {

// Liang–Barsky: clips the segment a–b to `box`; false when no part of it is inside.
bool clipSegment(const Eigen::AlignedBox2d& box, Eigen::Vector2d& a, Eigen::Vector2d& b) {
  if (!a.allFinite() || !b.allFinite()) return false;
  const Eigen::Vector2d d = b - a;
  double t0 = 0.0;
  double t1 = 1.0;
  for (int axis = 0; axis < 2; ++axis) {
    for (const double side : {-1.0, 1.0}) {
      const double p = side * d(axis);
      const double q = side > 0 ? box.max()(axis) - a(axis) : a(axis) - box.min()(axis);
      if (p == 0.0) {
        if (q < 0.0) return false;
        continue;
      }
      const double t = q / p;
      if (p < 0.0) {
        t0 = std::max(t0, t);
      } else {
        t1 = std::min(t1, t);
      }
      if (t0 > t1) return false;
    }
  }
  const Eigen::Vector2d start = a;
  a = start + t0 * d;
  b = start + t1 * d;
  return true;
}

}  // namespace

std::string overlayPng(const ImageView& image, const Observation& observation) {
  DLOPLAN_ASSERT(observation.debug.has_value(), "the overlay needs an observation made with keep_debug");
  const Observation::Debug& debug = *observation.debug;
  cv::Mat canvas = asBgr(image).clone();
  const cv::Mat mask(debug.height, debug.width, CV_8U,
                     const_cast<std::uint8_t*>(debug.mask.data()));  // NOLINT
  const cv::Mat skeleton(debug.height, debug.width, CV_8U,
                         const_cast<std::uint8_t*>(debug.skeleton.data()));  // NOLINT
  cv::Mat tint = canvas.clone();
  tint.setTo(cv::Scalar(255, 200, 0), mask);
  cv::addWeighted(canvas, 0.6, tint, 0.4, 0.0, canvas);
  canvas.setTo(cv::Scalar(255, 255, 255), skeleton);
  // What is drawn lies in the frame and a margin of one frame around it: parts of the rope that
  // the camera model maps far outside (a wild distortion) are clipped, so that no drawing call
  // meets a coordinate of millions of pixels (cv::polylines then rasterizes for seconds).
  const Eigen::AlignedBox2d drawn(Eigen::Vector2d(-debug.width, -debug.height),
                                  Eigen::Vector2d(2.0 * debug.width, 2.0 * debug.height));
  const auto point = [](const Eigen::Vector2d& p) {
    return cv::Point(static_cast<int>(std::lround(p.x() * 16)), static_cast<int>(std::lround(p.y() * 16)));
  };
  const auto segment = [&](Eigen::Vector2d a, Eigen::Vector2d b, const cv::Scalar& colour, int thickness) {
    if (!clipSegment(drawn, a, b)) return;
    cv::line(canvas, point(a), point(b), colour, thickness, cv::LINE_AA, 4);
  };
  for (const auto& [a, b] : debug.bridges) segment(a, b, cv::Scalar(0, 200, 255), 1);
  const Eigen::Matrix2Xd& pixels = observation.pixels;
  for (Eigen::Index i = 0; i + 1 < pixels.cols(); ++i)
    segment(pixels.col(i), pixels.col(i + 1), cv::Scalar(0, 220, 0), 2);
  for (Eigen::Index i = 0; i < pixels.cols(); ++i) {
    if (drawn.contains(pixels.col(i)))
      cv::circle(canvas, point(pixels.col(i)), 2 * 16, cv::Scalar(0, 120, 0), cv::FILLED, cv::LINE_AA, 4);
  }
  for (const auto& c : debug.crossing_pixels) {
    if (drawn.contains(c)) cv::circle(canvas, point(c), 9 * 16, cv::Scalar(255, 0, 255), 2, cv::LINE_AA, 4);
  }
  if (pixels.cols() > 0 && drawn.contains(pixels.col(0))) {
    const cv::Point first = point(pixels.col(0));
    cv::circle(canvas, first, 6 * 16, cv::Scalar(0, 0, 255), cv::FILLED, cv::LINE_AA, 4);
    cv::putText(canvas, "first", first / 16 + cv::Point(8, -8), cv::FONT_HERSHEY_SIMPLEX, 0.5,
                cv::Scalar(0, 0, 255), 1, cv::LINE_AA);
  }
  std::vector<std::uint8_t> png;
  cv::imencode(".png", canvas, png);
  return {png.begin(), png.end()};
}

}  // namespace dloplan::perception
