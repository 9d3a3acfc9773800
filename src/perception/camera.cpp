#include "dloplan/perception/camera.hpp"

#include <fmt/format.h>

#include <Eigen/Geometry>
#include <Eigen/SVD>
#include <cmath>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <vector>

#include "dloplan/common/error.hpp"
#include "dloplan/io/atomic_file.hpp"
#include "io/json_reader.hpp"

namespace dloplan::perception {

namespace {

using detail::json;

Eigen::Vector2d readPair(const json& value, const std::string& field) {
  if (!value.is_array() || value.size() != 2)
    throw InputError(field, "must be a pair [a, b], got " + detail::describe(value));
  return {detail::toNumber(value[0], field + "[0]"), detail::toNumber(value[1], field + "[1]")};
}

Eigen::Matrix3d readMatrix3(const json& value, const std::string& field) {
  if (!value.is_array() || value.size() != 3)
    throw InputError(
        field, "must be a 3×3 matrix [[a, b, c], [d, e, f], [g, h, i]], got " + detail::describe(value));
  Eigen::Matrix3d m;
  for (int r = 0; r < 3; ++r) {
    const json& row = value[static_cast<std::size_t>(r)];
    const std::string name = fmt::format("{}[{}]", field, r);
    if (!row.is_array() || row.size() != 3)
      throw InputError(name, "must be a row of 3 numbers, got " + detail::describe(row));
    for (int c = 0; c < 3; ++c)
      m(r, c) = detail::toNumber(row[static_cast<std::size_t>(c)], fmt::format("{}[{}]", name, c));
  }
  return m;
}

std::array<int, 3> readHsv(const json* value, const std::string& field) {
  if (value == nullptr) throw InputError(field, "is required: [h, s, v] (OpenCV: h 0–179, s and v 0–255)");
  if (!value->is_array() || value->size() != 3)
    throw InputError(field,
                     "must be [h, s, v] (OpenCV: h 0–179, s and v 0–255), got " + detail::describe(*value));
  std::array<int, 3> out{};
  const int max[3] = {179, 255, 255};
  for (int i = 0; i < 3; ++i) {
    const std::string f = fmt::format("{}[{}]", field, i);
    out[static_cast<std::size_t>(i)] = detail::toInteger((*value)[static_cast<std::size_t>(i)], f, 0, max[i]);
  }
  return out;
}

// The smallest over the largest singular value of the centred points: 0 for points on a line.
double spread(const std::vector<Eigen::Vector2d>& points) {
  Eigen::Vector2d mean = Eigen::Vector2d::Zero();
  for (const auto& p : points) mean += p;
  mean /= static_cast<double>(points.size());
  Eigen::Matrix2d scatter = Eigen::Matrix2d::Zero();
  for (const auto& p : points) scatter += (p - mean) * (p - mean).transpose();
  const Eigen::JacobiSVD<Eigen::Matrix2d> svd(scatter);
  const double largest = svd.singularValues()(0);
  return largest > 0.0 ? std::sqrt(svd.singularValues()(1) / largest) : 0.0;
}

// No three of four points on (nearly) one line: a homography from them is unique.
bool generalPosition(const std::vector<Eigen::Vector2d>& p, double scale) {
  for (std::size_t i = 0; i < p.size(); ++i)
    for (std::size_t j = i + 1; j < p.size(); ++j)
      for (std::size_t k = j + 1; k < p.size(); ++k) {
        const Eigen::Vector2d a = p[j] - p[i];
        const Eigen::Vector2d b = p[k] - p[i];
        if (std::abs(a.x() * b.y() - a.y() * b.x()) > 1e-3 * scale * scale) return true;
      }
  return false;
}

Eigen::Vector2d apply(const Eigen::Matrix3d& h, const Eigen::Vector2d& p) {
  const Eigen::Vector3d q = h * p.homogeneous();
  return q.hnormalized();
}

}  // namespace

Camera parseCamera(std::string_view json_text) {
  const json root = detail::parseJson(json_text);
  detail::ObjectReader top(root, "");
  Camera camera;

  const json* size = top.find("image_size");
  if (size == nullptr) throw InputError("image_size", "is required: [width, height] in pixels");
  if (!size->is_array() || size->size() != 2)
    throw InputError("image_size", "must be [width, height] in pixels, got " + detail::describe(*size));
  camera.width = detail::toInteger((*size)[0], "image_size[0]", 8, 16384);
  camera.height = detail::toInteger((*size)[1], "image_size[1]", 8, 16384);

  if (const json* k = top.find("camera_matrix")) {
    const Eigen::Matrix3d m = readMatrix3(*k, "camera_matrix");
    if (!(m(0, 0) > 0.0) || !(m(1, 1) > 0.0) || m(2, 0) != 0.0 || m(2, 1) != 0.0 || m(2, 2) != 1.0)
      throw InputError("camera_matrix", "must be [[fx, 0, cx], [0, fy, cy], [0, 0, 1]] with fx, fy > 0");
    camera.camera_matrix = m;
  }
  if (const json* d = top.find("distortion")) {
    if (!camera.camera_matrix) throw InputError("distortion", "needs camera_matrix as well");
    if (!d->is_array() || d->size() != 5)
      throw InputError("distortion",
                       "must be OpenCV's 5 coefficients [k1, k2, p1, p2, k3], got " + detail::describe(*d));
    for (std::size_t i = 0; i < 5; ++i) {
      const double c = detail::toNumber((*d)[i], fmt::format("distortion[{}]", i));
      if (std::abs(c) > 100.0)
        throw InputError(fmt::format("distortion[{}]", i), fmt::format("{:g} is not a lens", c));
      camera.distortion[i] = c;
    }
  }

  const json* points = top.find("table_points");
  const json* homography = top.find("homography");
  if (points != nullptr && homography != nullptr)
    throw InputError("homography", "give either table_points or homography, not both");
  if (points == nullptr && homography == nullptr)
    throw InputError("table_points",
                     "is required (or \"homography\"): at least 4 {\"pixel\": [u, v], \"table\": [x, y]}");
  if (homography != nullptr) {
    camera.homography = readMatrix3(*homography, "homography");
    if (!(std::abs(camera.homography.determinant()) > 0.0))
      throw InputError("homography", "is singular: it maps the image onto a line");
  } else {
    if (!points->is_array())
      throw InputError("table_points", "must be a list of {\"pixel\": [u, v], \"table\": [x, y]}, got " +
                                           detail::describe(*points));
    if (points->size() < 4)
      throw InputError("table_points",
                       fmt::format("has {} points; a homography needs at least 4", points->size()));
    std::vector<Eigen::Vector2d> pixel;
    std::vector<Eigen::Vector2d> table;
    for (std::size_t i = 0; i < points->size(); ++i) {
      const std::string name = fmt::format("table_points[{}]", i);
      detail::ObjectReader point((*points)[i], name);
      const json* px = point.find("pixel");
      const json* tb = point.find("table");
      if (px == nullptr) throw InputError(name + ".pixel", "is required: [u, v] in the image");
      if (tb == nullptr) throw InputError(name + ".table", "is required: [x, y] on the table (m)");
      pixel.push_back(readPair(*px, name + ".pixel"));
      table.push_back(readPair(*tb, name + ".table"));
      point.finish();
    }
    const double image_scale = std::max(camera.width, camera.height);
    double table_scale = 0.0;
    for (const auto& t : table) table_scale = std::max(table_scale, (t - table.front()).norm());
    if (spread(pixel) < 1e-3 || !generalPosition(pixel, image_scale))
      throw InputError("table_points",
                       "the pixels lie on one line: a homography needs 4 points with no 3 in a line");
    if (!(table_scale > 0.0) || spread(table) < 1e-3 || !generalPosition(table, table_scale))
      throw InputError("table_points",
                       "the table points lie on one line: a homography needs 4 points with no 3 in a line");
    // The pixels undistorted with the lens just read: pixelsToTable with the identity homography.
    Camera lens = camera;
    lens.homography.setIdentity();
    Eigen::Matrix2Xd raw(2, static_cast<Eigen::Index>(pixel.size()));
    for (std::size_t i = 0; i < pixel.size(); ++i) raw.col(static_cast<Eigen::Index>(i)) = pixel[i];
    const Eigen::Matrix2Xd undistorted = lens.pixelsToTable(raw);
    std::vector<cv::Point2d> from;
    std::vector<cv::Point2d> to;
    for (std::size_t i = 0; i < pixel.size(); ++i) {
      from.emplace_back(undistorted(0, static_cast<Eigen::Index>(i)),
                        undistorted(1, static_cast<Eigen::Index>(i)));
      to.emplace_back(table[i].x(), table[i].y());
    }
    const cv::Mat h = cv::findHomography(from, to, 0);
    if (h.empty()) throw InputError("table_points", "no homography fits these points");
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) camera.homography(r, c) = h.at<double>(r, c);
    double worst = 0.0;
    for (std::size_t i = 0; i < from.size(); ++i)
      worst = std::max(worst, (apply(camera.homography, {from[i].x, from[i].y}) - table[i]).norm());
    if (!(worst <= 0.05 * table_scale)) {
      throw InputError("table_points",
                       fmt::format("do not fit one plane: a point is {:.3g} m off the homography "
                                   "(a pixel or a table point is wrong)",
                                   worst));
    }
  }
  if (!camera.homography.allFinite()) throw InputError("homography", "must hold finite numbers");
  // The image must lie on one side of the horizon, so that every pixel is a table point.
  double sign = 0.0;
  for (const Eigen::Vector2d& corner :
       {Eigen::Vector2d(0, 0), Eigen::Vector2d(camera.width, 0), Eigen::Vector2d(0, camera.height),
        Eigen::Vector2d(camera.width, camera.height)}) {
    const double w = (camera.homography * corner.homogeneous())(2);
    if (!(std::abs(w) > 1e-12) || (sign != 0.0 && (w > 0.0) != (sign > 0.0)))
      throw InputError(homography != nullptr ? "homography" : "table_points",
                       "maps part of the image beyond the horizon: the table must fill the view");
    sign = w;
  }

  if (const json* rope = top.find("rope")) {
    detail::ObjectReader r(*rope, "rope");
    HsvRange range;
    range.low = readHsv(r.find("hsv_low"), "rope.hsv_low");
    range.high = readHsv(r.find("hsv_high"), "rope.hsv_high");
    for (int i = 1; i < 3; ++i) {
      if (range.low[static_cast<std::size_t>(i)] > range.high[static_cast<std::size_t>(i)])
        throw InputError(fmt::format("rope.hsv_low[{}]", i),
                         "is above rope.hsv_high: only the hue (index 0) may wrap around");
    }
    r.finish();
    camera.rope = range;
  }
  camera.depth_scale = top.number("depth_scale", camera.depth_scale, 0.0, 1.0);
  if (!(camera.depth_scale > 0.0)) throw InputError("depth_scale", "must be a positive number of m per unit");
  camera.depth_min_height = top.number("depth_min_height", camera.depth_min_height, 0.0, 0.1);
  top.finish();
  return camera;
}

Camera loadCamera(const std::filesystem::path& path) {
  const std::string text = readFile(path, path.string());
  try {
    return parseCamera(text);
  } catch (const InputError& e) {
    // Name the file too: a CLI run reads several.
    throw InputError(path.string() + (e.field().empty() ? "" : ": " + e.field()),
                     std::string(e.what()).substr(e.field().empty() ? 0 : e.field().size() + 2));
  }
}

Eigen::Matrix2Xd Camera::pixelsToTable(const Eigen::Matrix2Xd& pixels) const {
  Eigen::Matrix2Xd undistorted = pixels;
  if (hasLens() && pixels.cols() > 0) {
    std::vector<cv::Point2d> in(static_cast<std::size_t>(pixels.cols()));
    for (Eigen::Index i = 0; i < pixels.cols(); ++i)
      in[static_cast<std::size_t>(i)] = {pixels(0, i), pixels(1, i)};
    cv::Matx33d k;
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) k(r, c) = (*camera_matrix)(r, c);
    const cv::Matx<double, 1, 5> d(distortion[0], distortion[1], distortion[2], distortion[3], distortion[4]);
    std::vector<cv::Point2d> out;
    cv::undistortPoints(in, out, k, d, cv::noArray(), k);
    for (Eigen::Index i = 0; i < pixels.cols(); ++i)
      undistorted.col(i) << out[static_cast<std::size_t>(i)].x, out[static_cast<std::size_t>(i)].y;
  }
  Eigen::Matrix2Xd table(2, pixels.cols());
  for (Eigen::Index i = 0; i < pixels.cols(); ++i) table.col(i) = apply(homography, undistorted.col(i));
  return table;
}

Eigen::Matrix2Xd Camera::tableToPixels(const Eigen::Matrix2Xd& table) const {
  const Eigen::Matrix3d inverse = homography.inverse();
  Eigen::Matrix2Xd pixels(2, table.cols());
  for (Eigen::Index i = 0; i < table.cols(); ++i) {
    Eigen::Vector2d p = apply(inverse, table.col(i));
    if (hasLens()) {
      const Eigen::Matrix3d& k = *camera_matrix;
      const double x = (p.x() - k(0, 2)) / k(0, 0);
      const double y = (p.y() - k(1, 2)) / k(1, 1);
      const double r2 = x * x + y * y;
      const auto& [k1, k2, p1, p2, k3] = distortion;
      const double radial = 1.0 + k1 * r2 + k2 * r2 * r2 + k3 * r2 * r2 * r2;
      const double xd = x * radial + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x);
      const double yd = y * radial + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y;
      p << k(0, 0) * xd + k(0, 2), k(1, 1) * yd + k(1, 2);
    }
    pixels.col(i) = p;
  }
  return pixels;
}

double Camera::metresPerPixel(const Eigen::Vector2d& pixel) const {
  Eigen::Matrix2Xd p(2, 3);
  p.col(0) = pixel;
  p.col(1) = pixel + Eigen::Vector2d(1.0, 0.0);
  p.col(2) = pixel + Eigen::Vector2d(0.0, 1.0);
  const Eigen::Matrix2Xd t = pixelsToTable(p);
  return 0.5 * ((t.col(1) - t.col(0)).norm() + (t.col(2) - t.col(0)).norm());
}

}  // namespace dloplan::perception
