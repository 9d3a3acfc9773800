#pragma once

// Synthetic top-down camera frames of a rope on a table, with the centreline known exactly, for
// the perception tests and benchmarks (never the CLI). Every pixel is rendered by mapping it back
// to the table (undistortion, then the inverse of the camera's homography), so perspective and
// lens distortion are exact; the rope is a shaded cylinder of `rope_width`, later arc length on
// top at a self-crossing.

#include <Eigen/Core>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include <array>
#include <cstdint>
#include <optional>
#include <vector>

namespace dloplan::scene {

// Something that is not the rope: tape of the rope's hue but another width (flat: no height in
// the depth image), or a box of another colour.
struct Distractor {
  enum class Kind { tape, box };
  Kind kind = Kind::tape;
  Eigen::Vector2d start{0.0, 0.0};  // table (m): the strip's centreline, or the box's corners
  Eigen::Vector2d end{0.0, 0.0};
  double width = 0.02;         // m, tape only
  cv::Vec3b bgr{30, 30, 200};  // box colour (tape takes the rope's)
};

// A gripper (or a hand) over the rope: a dark rectangle centred on the rope at arc-length
// fraction `at`, aligned with the rope there, covering `fraction` of its length. `at` 0 or 1
// with half the fraction hanging over the end is the tip case.
struct Occluder {
  double at = 0.5;
  double fraction = 0.1;
  double width = 0.05;  // m across the rope
};

struct SceneOptions {
  int width = 640;
  int height = 480;
  // The camera: table point (m) → pixel is a homography: `metres_per_pixel` at the image centre,
  // the table's origin at `centre_table`, and a perspective `tilt` (the homography's last row
  // entries, per m; 0: looking straight down). Precisely, with p = table − centre_table and
  // w = 1 + tilt·p: ideal pixel u = cx + p.x / (mpp w), v = cy − p.y / (mpp w) (the table's y axis
  // points up in the image), (cx, cy) = (width / 2, height / 2). w is also the point's distance
  // from the camera relative to the centre's, so tilt.x > 0 puts the table's +x side farther away
  // (smaller in the image).
  double metres_per_pixel = 0.001;
  Eigen::Vector2d centre_table{0.0, 0.0};
  Eigen::Vector2d tilt{0.0, 0.0};
  // Optional lens: OpenCV's 5 coefficients (k1 k2 p1 p2 k3) with fx = fy = `focal_px`, the
  // principal point at the image centre. All zero: no distortion (and no camera_matrix written).
  // The lens acts after the homography: on (ideal pixel − centre) / focal_px.
  std::array<double, 5> distortion{0.0, 0.0, 0.0, 0.0, 0.0};
  double focal_px = 600.0;

  Eigen::Matrix2Xd centreline;         // table (m), ordered; the rope's true centreline
  double rope_width = 0.008;           // m
  cv::Vec3b rope_bgr{40, 40, 210};     // a red rope by default (hue near 0/180: wraps)
  cv::Vec3b table_bgr{170, 185, 195};  // a light wooden table
  bool table_texture = true;           // wood-like grain and blotches
  double lighting_gradient = 0.0;      // 0: even light; 0.4: brightness falls 40 % across the frame
  // Applied in the camera's order: light ramp, blur (optics), noise (sensor), JPEG.
  double noise_std = 0.0;   // grey levels, Gaussian per pixel and channel
  double blur_sigma = 0.0;  // px, Gaussian
  int jpeg_quality = 0;     // 0: none; else encode and decode at this quality
  std::vector<Distractor> distractors;
  std::optional<Occluder> occluder;
  // Depth image (16-bit, `depth_scale` m per unit): the table plane at `table_depth` m from the
  // camera (tilted with the homography's tilt), the rope `rope_width` high, boxes 3 cm, tape 0.
  // (At a crossing the upper strand lies on the lower one, up to twice rope_width; the occluder is
  // 5 cm high; pixels that see no table are 0.)
  bool depth = false;
  double table_depth = 0.6;
  double depth_scale = 0.001;
  double depth_noise_std = 0.0;  // m
  std::uint64_t seed = 1;        // texture, noise
};

struct Scene {
  cv::Mat bgr;    // CV_8UC3, height × width
  cv::Mat depth;  // CV_16UC1 when options.depth, else empty
  // The camera file (docs/files.md) that describes this frame: image_size, table_points (the
  // 4 image corners and the centre, mapped to the table), camera_matrix and distortion when the
  // lens has any, depth_scale when depth is on. No "rope" colour: tests add it when they want it.
  nlohmann::json camera;
  Eigen::Matrix2Xd truth;  // the centreline (m), as given
  // The truth in pixels (distorted, as in the image), for overlays and pixel-space checks.
  Eigen::Matrix2Xd truth_pixels;
  double hidden_fraction = 0.0;  // share of the rope's length under the occluder or outside the frame
};

// Throws std::invalid_argument on bad options, or when an image corner sees no table point (the
// horizon, or a lens stronger than its model's domain, in the frame).
Scene renderScene(const SceneOptions& options);

// Table (m) → pixel for a scene's camera (homography, then the lens), and back. NaN beyond the
// horizon (w ≤ 0).
Eigen::Vector2d tableToPixel(const SceneOptions& options, const Eigen::Vector2d& table);
Eigen::Vector2d pixelToTable(const SceneOptions& options, const Eigen::Vector2d& pixel);

// Random smooth ropes of `length` (m) inside a `box` (half sizes, m, about centre_table 0),
// densely sampled (1 mm): `crossings` 0 gives a simple curve (never crossing itself, checked),
// 1 or 2 a curve with exactly that many self-crossings (a loop each, of radius 3-5 cm, checked),
// at 30° or more, other parts kept 16 mm apart. Curvature radius ≥ 2.2 cm. Deterministic in `seed`
// (the same with every compiler). Throws std::invalid_argument when `length` cannot hold the
// loops (about 0.35 m for one, 0.65 m for two), std::runtime_error when no draw fits the box.
Eigen::Matrix2Xd randomRope(double length, int crossings, Eigen::Vector2d box, std::uint64_t seed);

// TrackDLO's frame error and the rest of the metrics, estimated against true.
struct CentrelineError {
  double mean_mm = 0.0;       // symmetric mean distance: (mean est→true + mean true→est) / 2, mm
  double endpoint_mm = 0.0;   // mean over both ends of |est end − true end|, the est oriented to true
  double length_ratio = 0.0;  // est length / true length
  bool order_right = false;   // est arc length monotone in true arc length (projection), no shortcut
  bool flipped = false;       // est listed from the other end than true
};
// Distances are to the polylines (point to segment), averaged over both densified to 1 mm, so
// sparse estimates are not favoured. order_right: every point of the oriented, densified estimate
// lies within 10 mm of the truth, and its projection's true arc length, tracked with continuity
// (where strands within 3 mm + rope_width of it compete, the one nearest the last arc length),
// never falls more than 5 mm below its maximum so far nor jumps ahead more than 30 mm in one step.
CentrelineError compareCentrelines(const Eigen::Matrix2Xd& estimated, const Eigen::Matrix2Xd& truth,
                                   double rope_width = 0.008);

}  // namespace dloplan::scene
