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

cv::Mat keepRopeColour(const cv::Mat& bgr, const cv::Mat& mask, const std::vector<Eigen::Vector2d>& samples,
                       double width) {
  // Chromaticity (each channel's share of the sum, ×255) and, weighted little, brightness: a
  // shaded rope is darker at its sides, its chromaticity the same. (OpenCV's Lab builds its tables
  // on first use, 140 ms: more than a whole frame.)
  constexpr float kBrightness = 0.15F;
  const auto features = [](const cv::Vec3b& c) {
    const float sum = static_cast<float>(c[0]) + static_cast<float>(c[1]) + static_cast<float>(c[2]) + 1.0F;
    return cv::Vec3f(255.0F * static_cast<float>(c[2]) / sum, 255.0F * static_cast<float>(c[1]) / sum,
                     kBrightness * sum / 3.0F);
  };
  // Every pixel of the first mask within the rope's width of its centreline: the lit top, the
  // shaded sides and a highlight alike, in their proportions.
  cv::Mat band = cv::Mat::zeros(mask.size(), CV_8U);
  std::vector<cv::Point> line;
  for (const Eigen::Vector2d& p : samples)
    line.emplace_back(static_cast<int>(std::lround(p.x())), static_cast<int>(std::lround(p.y())));
  // The inner 60 %: the edge pixels blend with the table's colour.
  cv::polylines(band, line, false, 255, std::max(1, static_cast<int>(std::lround(0.6 * width))));
  band &= mask;
  std::vector<float> r, g, y;
  for (int v = 0; v < band.rows; ++v) {
    const auto* b = band.ptr<std::uint8_t>(v);
    const auto* c = bgr.ptr<cv::Vec3b>(v);
    for (int u = 0; u < band.cols; ++u) {
      if (b[u] == 0) continue;
      const cv::Vec3f f = features(c[u]);
      r.push_back(f[0]);
      g.push_back(f[1]);
      y.push_back(f[2]);
    }
  }
  if (r.size() < 20) return mask;
  const auto median = [](std::vector<float> x) {
    std::nth_element(x.begin(), x.begin() + static_cast<std::ptrdiff_t>(x.size() / 2), x.end());
    return x[x.size() / 2];
  };
  const cv::Vec3f rope(median(r), median(g), median(y));
  std::vector<float> distance(r.size());
  for (std::size_t i = 0; i < r.size(); ++i)
    distance[i] = static_cast<float>(cv::norm(cv::Vec3f(r[i], g[i], y[i]) - rope));
  // The table's colour (a sparse median outside the mask) bounds how far the rope's may reach: a grey
  // gripper on a beige table is nearer the table's chromaticity than a coloured rope's.
  std::vector<float> tr, tg, ty;
  for (int v = 0; v < bgr.rows; v += 8) {
    const auto* m = mask.ptr<std::uint8_t>(v);
    const auto* c = bgr.ptr<cv::Vec3b>(v);
    for (int u = 0; u < bgr.cols; u += 8) {
      if (m[u] != 0) continue;
      const cv::Vec3f f = features(c[u]);
      tr.push_back(f[0]);
      tg.push_back(f[1]);
      ty.push_back(f[2]);
    }
  }
  float tolerance = std::max(20.0F, 4.0F * 1.4826F * median(distance));
  if (!tr.empty()) {
    const cv::Vec3f table(median(tr), median(tg), median(ty));
    tolerance = std::min(tolerance, 0.75F * static_cast<float>(cv::norm(table - rope)));
  }
  cv::Mat kept = mask.clone();
  for (int v = 0; v < kept.rows; ++v) {
    auto* k = kept.ptr<std::uint8_t>(v);
    const auto* c = bgr.ptr<cv::Vec3b>(v);
    for (int u = 0; u < kept.cols; ++u)
      if (k[u] != 0 && cv::norm(features(c[u]) - rope) > static_cast<double>(tolerance)) k[u] = 0;
  }
  // Only what is wide drops out (a gripper, a box): the rope's own edge pixels, blended with the
  // table, and a highlight along it fail the colour too, in slivers an opening removes, and the
  // first mask keeps them (its edges are the accurate ones).
  cv::Mat removed = mask & ~kept;
  const int size = 2 * std::max(1, static_cast<int>(std::lround(0.35 * width))) + 1;
  const cv::Mat failed = removed.clone();
  cv::morphologyEx(removed, removed, cv::MORPH_OPEN,
                   cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(size, size)));
  // Back to the wide part's own edge: what failed the colour beside it goes too.
  cv::dilate(removed, removed, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(size, size)));
  removed &= failed;
  return mask & ~removed;
}

}  // namespace dloplan::perception::detail
