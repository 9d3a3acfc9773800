#pragma once

// The camera above the table (docs/perception.md, docs/files.md "Camera file"): how a pixel maps
// to the table plane, and what the rope looks like. Immutable once read; no OpenCV type in it, so
// that a program using it needs no OpenCV headers.

#include <Eigen/Core>

#include <array>
#include <filesystem>
#include <optional>
#include <string_view>

namespace dloplan::perception {

// OpenCV's HSV: hue 0–179, saturation and value 0–255. A hue range that wraps (a red rope)
// has low[0] > high[0].
struct HsvRange {
  std::array<int, 3> low{0, 0, 0};
  std::array<int, 3> high{179, 255, 255};
  [[nodiscard]] bool wraps() const { return low[0] > high[0]; }
};

struct Camera {
  int width = 0;
  int height = 0;
  // Undistorted pixel (u, v, 1) → table (x, y, 1) in m, up to scale.
  Eigen::Matrix3d homography = Eigen::Matrix3d::Identity();
  // The lens, when given: pixels are undistorted (OpenCV's model, 5 coefficients) before the
  // homography.
  std::optional<Eigen::Matrix3d> camera_matrix;
  std::array<double, 5> distortion{0.0, 0.0, 0.0, 0.0, 0.0};
  // The rope's colour; absent: found against the table in each frame.
  std::optional<HsvRange> rope;
  double depth_scale = 0.001;       // m per unit of a 16-bit depth image
  double depth_min_height = 0.002;  // m above the table plane that counts as the rope

  [[nodiscard]] bool hasLens() const { return camera_matrix.has_value(); }
  // Image pixel → table (m); undistorts first when there is a lens.
  [[nodiscard]] Eigen::Matrix2Xd pixelsToTable(const Eigen::Matrix2Xd& pixels) const;
  // Table (m) → image pixel (distorted again when there is a lens).
  [[nodiscard]] Eigen::Matrix2Xd tableToPixels(const Eigen::Matrix2Xd& table) const;
  // The table's metres per pixel near `pixel` (the mean of the two axes' scales).
  [[nodiscard]] double metresPerPixel(const Eigen::Vector2d& pixel) const;
};

// Reads the camera file; InputError naming the field ("table_points[2].pixel", "rope.hsv_low").
// Refuses fewer than 4 table points, points that are (nearly) collinear, and a homography that
// does not map the image to a finite region.
Camera parseCamera(std::string_view json_text);
Camera loadCamera(const std::filesystem::path& path);

}  // namespace dloplan::perception
