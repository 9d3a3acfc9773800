// Stage 1 of observe(): which pixels are the rope.

#include <fmt/format.h>

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>
#include <vector>

#include "stages.hpp"

namespace dloplan::perception::detail {

namespace {

cv::Mat colourMask(const cv::Mat& bgr, const HsvRange& range) {
  cv::Mat hsv;
  cv::cvtColor(bgr, hsv, cv::COLOR_BGR2HSV);
  cv::Mat mask;
  const auto& lo = range.low;
  const auto& hi = range.high;
  if (!range.wraps()) {
    cv::inRange(hsv, cv::Scalar(lo[0], lo[1], lo[2]), cv::Scalar(hi[0], hi[1], hi[2]), mask);
  } else {
    cv::Mat upper;
    cv::inRange(hsv, cv::Scalar(lo[0], lo[1], lo[2]), cv::Scalar(179, hi[1], hi[2]), mask);
    cv::inRange(hsv, cv::Scalar(0, lo[1], lo[2]), cv::Scalar(hi[0], hi[1], hi[2]), upper);
    mask |= upper;
  }
  return mask;
}

// Without a colour: pixels that differ from the table. The table is a smooth field of colour
// (its own colour under a lighting gradient): a quadratic in u and v per channel, fitted at 1/8
// scale by least squares and refitted twice on the pixels it explains, so that the rope, a gripper
// or a box of any size never pulls it (a local median would take on a gripper's colour).
cv::Mat salientMask(const cv::Mat& bgr) {
  cv::Mat small;
  cv::resize(bgr, small, cv::Size(std::max(1, bgr.cols / 8), std::max(1, bgr.rows / 8)), 0, 0,
             cv::INTER_AREA);
  const int n = small.rows * small.cols;
  const auto basis = [&](double u, double v) {
    const double x = 2.0 * u / small.cols - 1.0, y = 2.0 * v / small.rows - 1.0;
    Eigen::Matrix<double, 6, 1> b;
    b << 1.0, x, y, x * x, x * y, y * y;
    return b;
  };
  std::vector<Eigen::Matrix<double, 6, 1>> rows(static_cast<std::size_t>(n));
  Eigen::Matrix<double, Eigen::Dynamic, 3> colour(n, 3);
  for (int v = 0; v < small.rows; ++v)
    for (int u = 0; u < small.cols; ++u) {
      const int i = v * small.cols + u;
      rows[static_cast<std::size_t>(i)] = basis(u + 0.5, v + 0.5);
      const cv::Vec3b c = small.at<cv::Vec3b>(v, u);
      colour.row(i) << c[0], c[1], c[2];
    }
  std::vector<bool> inlier(static_cast<std::size_t>(n), true);
  Eigen::Matrix<double, 6, 3> fit = Eigen::Matrix<double, 6, 3>::Zero();
  double spread = 0.0;
  for (int round = 0; round < 3; ++round) {
    Eigen::Matrix<double, 6, 6> a = Eigen::Matrix<double, 6, 6>::Identity() * 1e-6;
    Eigen::Matrix<double, 6, 3> b = Eigen::Matrix<double, 6, 3>::Zero();
    for (int i = 0; i < n; ++i) {
      if (!inlier[static_cast<std::size_t>(i)]) continue;
      const auto& r = rows[static_cast<std::size_t>(i)];
      a += r * r.transpose();
      b += r * colour.row(i);
    }
    fit = a.ldlt().solve(b);
    std::vector<double> residual(static_cast<std::size_t>(n));
    for (int i = 0; i < n; ++i)
      residual[static_cast<std::size_t>(i)] =
          (colour.row(i) - rows[static_cast<std::size_t>(i)].transpose() * fit).cwiseAbs().maxCoeff();
    std::vector<double> sorted = residual;
    std::nth_element(sorted.begin(), sorted.begin() + n / 2, sorted.end());
    spread = 1.4826 * sorted[static_cast<std::size_t>(n / 2)];
    for (int i = 0; i < n; ++i)
      inlier[static_cast<std::size_t>(i)] =
          residual[static_cast<std::size_t>(i)] <= std::max(4.0, 3.0 * spread);
  }
  // The background at full size from the fit (evaluated on a coarse grid, then interpolated).
  cv::Mat coarse(small.size(), CV_8UC3);
  for (int v = 0; v < small.rows; ++v)
    for (int u = 0; u < small.cols; ++u) {
      const Eigen::RowVector3d c = basis(u + 0.5, v + 0.5).transpose() * fit;
      coarse.at<cv::Vec3b>(v, u) =
          cv::Vec3b(cv::saturate_cast<std::uint8_t>(c(0)), cv::saturate_cast<std::uint8_t>(c(1)),
                    cv::saturate_cast<std::uint8_t>(c(2)));
    }
  cv::Mat background;
  cv::resize(coarse, background, bgr.size(), 0, 0, cv::INTER_LINEAR);
  cv::Mat diff;
  cv::absdiff(bgr, background, diff);
  std::vector<cv::Mat> channels;
  cv::split(diff, channels);
  const cv::Mat strongest = cv::max(cv::max(channels[0], channels[1]), channels[2]);
  // Otsu between table and not-table, but never below the table's own texture and noise.
  cv::Mat binary;
  const double otsu = cv::threshold(strongest, binary, 0, 255, cv::THRESH_BINARY | cv::THRESH_OTSU);
  cv::threshold(strongest, binary, std::max({otsu, 25.0, 5.0 * spread}), 255, cv::THRESH_BINARY);
  return binary;
}

// The table plane fitted to the depth outside the (dilated) colour mask, by least squares with one
// robust reweighting; returns the height above it (m) per pixel, NaN where there is no reading.
cv::Mat heightAboveTable(const cv::Mat& depth, const cv::Mat& mask, double scale) {
  cv::Mat near;
  cv::dilate(mask, near, cv::getStructuringElement(cv::MORPH_RECT, cv::Size(15, 15)));
  std::vector<Eigen::Vector3d> samples;
  const int step = std::max(1, std::min(depth.cols, depth.rows) / 60);
  for (int v = 0; v < depth.rows; v += step) {
    const auto* d = depth.ptr<std::uint16_t>(v);
    const auto* m = near.ptr<std::uint8_t>(v);
    for (int u = 0; u < depth.cols; u += step)
      if (d[u] != 0 && m[u] == 0) samples.emplace_back(u, v, d[u] * scale);
  }
  Eigen::Vector3d plane(0.0, 0.0, 0.0);  // z = a u + b v + c
  std::vector<double> weight(samples.size(), 1.0);
  for (int round = 0; round < 2 && samples.size() >= 3; ++round) {
    Eigen::Matrix3d a = Eigen::Matrix3d::Zero();
    Eigen::Vector3d b = Eigen::Vector3d::Zero();
    for (std::size_t i = 0; i < samples.size(); ++i) {
      const Eigen::Vector3d x(samples[i].x(), samples[i].y(), 1.0);
      a += weight[i] * x * x.transpose();
      b += weight[i] * x * samples[i].z();
    }
    plane = a.ldlt().solve(b);
    std::vector<double> residual(samples.size());
    for (std::size_t i = 0; i < samples.size(); ++i)
      residual[i] =
          std::abs(samples[i].z() - plane.dot(Eigen::Vector3d(samples[i].x(), samples[i].y(), 1.0)));
    std::vector<double> sorted = residual;
    std::nth_element(sorted.begin(), sorted.begin() + static_cast<std::ptrdiff_t>(sorted.size() / 2),
                     sorted.end());
    const double cut = std::max(1e-4, 4.0 * 1.4826 * sorted[sorted.size() / 2]);
    for (std::size_t i = 0; i < samples.size(); ++i) weight[i] = residual[i] <= cut ? 1.0 : 0.0;
  }
  cv::Mat height(depth.size(), CV_32F);
  for (int v = 0; v < depth.rows; ++v) {
    const auto* d = depth.ptr<std::uint16_t>(v);
    auto* h = height.ptr<float>(v);
    for (int u = 0; u < depth.cols; ++u) {
      h[u] = d[u] == 0 ? std::numeric_limits<float>::quiet_NaN()
                       : static_cast<float>(plane.dot(Eigen::Vector3d(u, v, 1.0)) - d[u] * scale);
    }
  }
  return height;
}

}  // namespace

Segmentation segmentRope(const Camera& camera, const cv::Mat& bgr, const cv::Mat* depth) {
  Segmentation out;
  cv::Mat mask;
  if (camera.rope) {
    mask = colourMask(bgr, *camera.rope);
    out.source = "rope.hsv_low/rope.hsv_high";
  } else {
    mask = salientMask(bgr);
    out.source = "image (no rope colour given: found against the table)";
  }
  if (depth != nullptr) {
    const cv::Mat height = heightAboveTable(*depth, mask, camera.depth_scale);
    const auto threshold = static_cast<float>(camera.depth_min_height);
    for (int v = 0; v < mask.rows; ++v) {
      auto* m = mask.ptr<std::uint8_t>(v);
      const auto* h = height.ptr<float>(v);
      // No reading keeps the colour's answer: depth cameras drop pixels at edges.
      for (int u = 0; u < mask.cols; ++u)
        if (m[u] != 0 && !(std::isnan(h[u]) || h[u] > threshold)) m[u] = 0;
    }
    out.source += " and depth_min_height";
  }
  out.matched_share = static_cast<double>(cv::countNonZero(mask)) / static_cast<double>(mask.total());
  // Close pin holes (specular highlights, noise), then drop isolated specks.
  const cv::Mat disk = cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(3, 3));
  cv::morphologyEx(mask, mask, cv::MORPH_CLOSE, disk);
  cv::morphologyEx(mask, mask, cv::MORPH_OPEN, disk);
  out.mask = mask;
  return out;
}

}  // namespace dloplan::perception::detail
