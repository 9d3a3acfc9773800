#include "support/scene.hpp"

#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <stdexcept>
#include <string>

namespace dloplan::scene {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();
// The upper strand's shadow line on the lower one at a crossing, in rope radii.
constexpr double kShadow = 0.5;
// Below this w a table point is taken to be at (or behind) the horizon.
constexpr double kMinW = 1e-3;

// splitmix64: the same numbers on every platform and standard library (std::*_distribution are
// not), so a seed names the same scene everywhere.
class Random {
 public:
  explicit Random(std::uint64_t seed) : state_(seed) {}
  std::uint64_t next() {
    std::uint64_t z = (state_ += 0x9e3779b97f4a7c15ULL);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    return z ^ (z >> 31);
  }
  double uniform() { return static_cast<double>(next() >> 11) * 0x1.0p-53; }
  double uniform(double a, double b) { return a + (b - a) * uniform(); }
  double sign() { return (next() & 1U) != 0 ? 1.0 : -1.0; }

 private:
  std::uint64_t state_;
};

std::uint64_t mix(std::uint64_t a, std::uint64_t b) {
  Random r(a ^ (b * 0xd1b54a32d192ed03ULL));
  return r.next();
}

// A polynomial sine: the texture needs several per pixel and no accuracy (error < 4e-6).
double fastSin(double x) {
  x -= 2.0 * kPi * std::floor(x / (2.0 * kPi) + 0.5);
  if (x > 0.5 * kPi) {
    x = kPi - x;
  } else if (x < -0.5 * kPi) {
    x = -kPi - x;
  }
  const double x2 = x * x;
  return x * (1.0 + x2 * (-1.0 / 6.0 + x2 * (1.0 / 120.0 + x2 * (-1.0 / 5040.0 + x2 / 362880.0))));
}

double clamp01(double x) {
  return std::clamp(x, 0.0, 1.0);
}

bool hasDistortion(const SceneOptions& o) {
  return std::any_of(o.distortion.begin(), o.distortion.end(), [](double k) { return k != 0.0; });
}

struct Camera {
  explicit Camera(const SceneOptions& o)
      : cx(0.5 * o.width),
        cy(0.5 * o.height),
        mpp(o.metres_per_pixel),
        focal(o.focal_px),
        centre(o.centre_table),
        tilt(o.tilt),
        k(o.distortion),
        distorted(hasDistortion(o)) {}

  // Relative distance from the camera (and inverse image scale) at a table point.
  double w(const Eigen::Vector2d& table) const { return 1.0 + tilt.dot(table - centre); }

  Eigen::Vector2d idealPixel(const Eigen::Vector2d& table) const {
    const Eigen::Vector2d p = table - centre;
    const double ww = 1.0 + tilt.dot(p);
    if (!(ww > kMinW)) return {kNaN, kNaN};
    return {cx + p.x() / (mpp * ww), cy - p.y() / (mpp * ww)};
  }

  // The homography's inverse: p = (a, b) w with w = 1 / (1 − tilt·(a, b)).
  Eigen::Vector2d tableOfIdeal(const Eigen::Vector2d& pixel) const {
    const double a = (pixel.x() - cx) * mpp;
    const double b = -(pixel.y() - cy) * mpp;
    const double den = 1.0 - tilt.x() * a - tilt.y() * b;
    if (!(den > kMinW)) return {kNaN, kNaN};
    return centre + Eigen::Vector2d(a, b) / den;
  }

  // OpenCV's forward model (k1 k2 p1 p2 k3) on normalised coordinates.
  Eigen::Vector2d distort(const Eigen::Vector2d& ideal) const {
    if (!distorted) return ideal;
    const double x = (ideal.x() - cx) / focal;
    const double y = (ideal.y() - cy) / focal;
    const double r2 = x * x + y * y;
    const double radial = 1.0 + r2 * (k[0] + r2 * (k[1] + r2 * k[4]));
    const double xd = x * radial + 2.0 * k[2] * x * y + k[3] * (r2 + 2.0 * x * x);
    const double yd = y * radial + k[2] * (r2 + 2.0 * y * y) + 2.0 * k[3] * x * y;
    return {cx + focal * xd, cy + focal * yd};
  }

  Eigen::Vector2d pixel(const Eigen::Vector2d& table) const { return distort(idealPixel(table)); }

  double cx, cy, mpp, focal;
  Eigen::Vector2d centre, tilt;
  std::array<double, 5> k;
  bool distorted;
};

// Newton on OpenCV's forward model from a guess near it: cv::undistortPoints' 5 fixed-point steps
// leave up to a few tenths of a pixel at the corners of a strong lens, and this makes the table
// coordinates of a pixel exact (the forward model maps them back to it to 1e-9 px). NaN where it
// does not converge (outside the lens model's domain).
Eigen::Vector2d polishUndistortion(const Camera& cam, const Eigen::Vector2d& pixel,
                                   const Eigen::Vector2d& guess) {
  const std::array<double, 5>& k = cam.k;
  const Eigen::Vector2d target((pixel.x() - cam.cx) / cam.focal, (pixel.y() - cam.cy) / cam.focal);
  Eigen::Vector2d n((guess.x() - cam.cx) / cam.focal, (guess.y() - cam.cy) / cam.focal);
  if (!n.allFinite()) n = target;
  for (int iteration = 0; iteration < 10; ++iteration) {
    const double x = n.x(), y = n.y();
    const double r2 = x * x + y * y;
    const double radial = 1.0 + r2 * (k[0] + r2 * (k[1] + r2 * k[4]));
    const double dradial = k[0] + r2 * (2.0 * k[1] + 3.0 * r2 * k[4]);  // d radial / d r2
    const Eigen::Vector2d f(x * radial + 2.0 * k[2] * x * y + k[3] * (r2 + 2.0 * x * x) - target.x(),
                            y * radial + k[2] * (r2 + 2.0 * y * y) + 2.0 * k[3] * x * y - target.y());
    if (f.squaredNorm() * cam.focal * cam.focal < 1e-18) break;  // 1e-9 px
    Eigen::Matrix2d jac;
    jac(0, 0) = radial + 2.0 * x * x * dradial + 2.0 * k[2] * y + 6.0 * k[3] * x;
    jac(0, 1) = 2.0 * x * y * dradial + 2.0 * k[2] * x + 2.0 * k[3] * y;
    jac(1, 0) = 2.0 * x * y * dradial + 2.0 * k[2] * x + 2.0 * k[3] * y;
    jac(1, 1) = radial + 2.0 * y * y * dradial + 6.0 * k[2] * y + 2.0 * k[3] * x;
    const double det = jac(0, 0) * jac(1, 1) - jac(0, 1) * jac(1, 0);
    if (!(std::abs(det) > 1e-12)) break;
    n -= Eigen::Vector2d(jac(1, 1) * f.x() - jac(0, 1) * f.y(), -jac(1, 0) * f.x() + jac(0, 0) * f.y()) / det;
  }
  const Eigen::Vector2d undistorted(cam.cx + cam.focal * n.x(), cam.cy + cam.focal * n.y());
  // A lens folds back beyond its domain; such a solution is not the pixel's ray.
  const bool back = undistorted.allFinite() && (cam.distort(undistorted) - pixel).norm() < 1e-6;
  return back ? undistorted : Eigen::Vector2d(kNaN, kNaN);
}

// cv::undistortPoints (P = K, so they stay pixels) on `pixels`, polished.
std::vector<Eigen::Vector2d> undistortPixels(const Camera& cam, const std::vector<Eigen::Vector2d>& pixels) {
  if (!cam.distorted || pixels.empty()) return pixels;
  cv::Mat src(1, static_cast<int>(pixels.size()), CV_64FC2);
  for (std::size_t i = 0; i < pixels.size(); ++i) {
    src.at<cv::Vec2d>(0, static_cast<int>(i)) = cv::Vec2d(pixels[i].x(), pixels[i].y());
  }
  const cv::Matx33d kmat(cam.focal, 0.0, cam.cx, 0.0, cam.focal, cam.cy, 0.0, 0.0, 1.0);
  const cv::Mat dist(1, 5, CV_64F, const_cast<double*>(cam.k.data()));
  cv::Mat dst;
  cv::undistortPoints(src, dst, kmat, dist, cv::noArray(), kmat);
  std::vector<Eigen::Vector2d> out(pixels.size());
  for (std::size_t i = 0; i < pixels.size(); ++i) {
    const cv::Vec2d u = dst.at<cv::Vec2d>(0, static_cast<int>(i));
    out[i] = polishUndistortion(cam, pixels[i], Eigen::Vector2d(u[0], u[1]));
  }
  return out;
}

// The whole grid: cv::undistortPoints every 8th pixel (the map is smooth), interpolated as
// Newton's start for every pixel: 4x faster than undistorting all of them.
std::vector<Eigen::Vector2d> undistortGrid(const Camera& cam, int width, int height) {
  constexpr int kStep = 8;
  const int nu = (width - 1 + kStep - 1) / kStep + 1, nv = (height - 1 + kStep - 1) / kStep + 1;
  const auto node = [](int k, int size) {
    return std::min(k * kStep, size - 1);
  };
  std::vector<Eigen::Vector2d> coarse;
  coarse.reserve(static_cast<std::size_t>(nu) * nv);
  for (int j = 0; j < nv; ++j) {
    for (int i = 0; i < nu; ++i) coarse.emplace_back(double(node(i, width)), double(node(j, height)));
  }
  coarse = undistortPixels(cam, coarse);
  const auto at = [&](int a, int b) {
    return coarse[static_cast<std::size_t>(b) * nu + a];
  };
  std::vector<Eigen::Vector2d> out(static_cast<std::size_t>(width) * height);
  cv::parallel_for_(cv::Range(0, height), [&](const cv::Range& rows) {
    for (int v = rows.start; v < rows.end; ++v) {
      const int j = std::min(v / kStep, nv - 2);
      const double fv =
          double(v - node(j, height)) / double(std::max(1, node(j + 1, height) - node(j, height)));
      for (int u = 0; u < width; ++u) {
        const int i = std::min(u / kStep, nu - 2);
        const double fu =
            double(u - node(i, width)) / double(std::max(1, node(i + 1, width) - node(i, width)));
        // A corner whose node did not converge starts Newton from the pixel itself.
        const Eigen::Vector2d guess = (1.0 - fv) * ((1.0 - fu) * at(i, j) + fu * at(i + 1, j)) +
                                      fv * ((1.0 - fu) * at(i, j + 1) + fu * at(i + 1, j + 1));
        out[static_cast<std::size_t>(v) * width + u] = polishUndistortion(cam, Eigen::Vector2d(u, v), guess);
      }
    }
  });
  return out;
}

// Per pixel: the table point it sees (NaN: none) and the local scale in m per pixel.
struct Grid {
  int width = 0;
  int height = 0;
  std::vector<Eigen::Vector2d> table;
  std::vector<double> scale;
};

Grid buildGrid(const Camera& cam, int width, int height) {
  Grid grid;
  grid.width = width;
  grid.height = height;
  const std::size_t count = static_cast<std::size_t>(width) * static_cast<std::size_t>(height);
  if (cam.distorted) {
    grid.table = undistortGrid(cam, width, height);  // once for the whole grid
  } else {
    grid.table.resize(count);
    for (int v = 0; v < height; ++v) {
      for (int u = 0; u < width; ++u) {
        grid.table[static_cast<std::size_t>(v) * width + u] = Eigen::Vector2d(double(u), double(v));
      }
    }
  }
  for (auto& p : grid.table) p = std::isnan(p.x()) ? p : cam.tableOfIdeal(p);
  // sqrt |det J| by differences to the next pixel right and down (back at the last ones).
  grid.scale.assign(count, cam.mpp);
  for (int v = 0; v < height; ++v) {
    for (int u = 0; u < width; ++u) {
      const std::size_t i = static_cast<std::size_t>(v) * width + u;
      const std::size_t right = u + 1 < width ? i + 1 : i - 1;
      const std::size_t down = v + 1 < height ? i + width : i - width;
      const Eigen::Vector2d dx = grid.table[right] - grid.table[i];
      const Eigen::Vector2d dy = grid.table[down] - grid.table[i];
      const double det = std::abs(dx.x() * dy.y() - dx.y() * dy.x());
      if (std::isfinite(det) && det > 0.0) grid.scale[i] = std::sqrt(det);
    }
  }
  return grid;
}

// Wood: grain stripes across a slowly wandering phase, and a few soft blotches, in table
// coordinates so the texture moves with the table under perspective.
class Wood {
 public:
  Wood(const SceneOptions& o, std::uint64_t seed) {
    Random rng(seed);
    const double angle = rng.uniform(-0.25, 0.25);
    cos_ = std::cos(angle);
    sin_ = std::sin(angle);
    period_ = rng.uniform(0.007, 0.013);
    // The grain wanders slowly along itself and faster across, so the lines' spacing varies; each
    // wave displaces them by at most a fraction of its own wavelength, so they never fold.
    for (auto& wave : warp_) {
      // (One draw per statement: the order of a call's arguments or operands is unspecified, and
      // the same seed must give the same table with every compiler.)
      const double along_sign = rng.sign();
      const double k_along = along_sign * 2.0 * kPi / rng.uniform(0.3, 1.2);
      const double across_length = rng.uniform(0.05, 0.25);
      const double k_across = rng.sign() * 2.0 * kPi / across_length;
      const double shift = rng.uniform(0.1, 0.3) * across_length / (2.0 * kPi);  // m
      wave = {k_along * cos_ - k_across * sin_, k_along * sin_ + k_across * cos_, rng.uniform(0.0, 2.0 * kPi),
              2.0 * kPi * shift / period_};
    }
    harmonic_phase_ = rng.uniform(0.0, 2.0 * kPi);
    const double half_x = 0.5 * o.width * o.metres_per_pixel;
    const double half_y = 0.5 * o.height * o.metres_per_pixel;
    for (auto& b : blotches_) {
      const double bx = rng.uniform(-half_x, half_x);
      const double by = rng.uniform(-half_y, half_y);
      b.centre = o.centre_table + Eigen::Vector2d(bx, by);
      b.radius = rng.uniform(0.03, 0.09);
      const double sign = rng.sign();
      b.amplitude = sign * rng.uniform(0.03, 0.05);
    }
  }

  // Brightness factor, within ±10 %.
  double brightness(const Eigen::Vector2d& p) const {
    const double across = -sin_ * p.x() + cos_ * p.y();
    double phase = 2.0 * kPi * across / period_;
    for (const auto& wave : warp_) phase += wave[3] * fastSin(wave[0] * p.x() + wave[1] * p.y() + wave[2]);
    // Thin dark late-wood lines on lighter bands, and broad bands that drift across them.
    const double ring = 0.5 + 0.5 * fastSin(phase);
    const double line = ring * ring * ring;
    const double band = 0.5 + 0.5 * fastSin(0.31 * phase + harmonic_phase_);
    const double grain = 1.0 - 2.0 * (0.6 * line + 0.4 * band);  // −1..1
    double blotch = 0.0;
    for (const auto& b : blotches_) {
      const double t2 = (p - b.centre).squaredNorm() / (b.radius * b.radius);
      if (t2 < 1.0) blotch += b.amplitude * (1.0 - t2) * (1.0 - t2) * (1.0 - t2);
    }
    return std::clamp(1.0 + 0.05 * grain + blotch, 0.9, 1.1);
  }

 private:
  struct Blotch {
    Eigen::Vector2d centre;
    double radius = 0.0;
    double amplitude = 0.0;
  };
  double cos_ = 1.0;
  double sin_ = 0.0;
  double period_ = 0.01;
  double harmonic_phase_ = 0.0;
  std::array<std::array<double, 4>, 3> warp_{};
  std::array<Blotch, 5> blotches_{};
};

cv::Vec3d toVec(const cv::Vec3b& c) {
  return {double(c[0]), double(c[1]), double(c[2])};
}

cv::Vec3d mixColour(const cv::Vec3d& under, const cv::Vec3d& over, double alpha) {
  return under * (1.0 - alpha) + over * alpha;
}

// The rope as a polyline with arc lengths.
struct Polyline {
  explicit Polyline(const Eigen::Matrix2Xd& points)
      : p(points), s(static_cast<std::size_t>(points.cols()), 0.0) {
    for (Eigen::Index i = 1; i < p.cols(); ++i) {
      s[static_cast<std::size_t>(i)] = s[static_cast<std::size_t>(i - 1)] + (p.col(i) - p.col(i - 1)).norm();
    }
  }
  double length() const { return s.empty() ? 0.0 : s.back(); }
  // Point and unit tangent at arc length t (clamped); the tangent over ±5 mm, so that 1 mm samples
  // do not make it jitter.
  Eigen::Vector2d at(double t) const {
    t = std::clamp(t, 0.0, length());
    const std::size_t upper = static_cast<std::size_t>(std::upper_bound(s.begin(), s.end(), t) - s.begin());
    const std::size_t j = std::min(upper > 0 ? upper - 1 : 0, s.size() - 2);
    const double seg = s[j + 1] - s[j];
    const double f = seg > 0.0 ? (t - s[j]) / seg : 0.0;
    return p.col(static_cast<Eigen::Index>(j)) * (1.0 - f) + p.col(static_cast<Eigen::Index>(j + 1)) * f;
  }
  Eigen::Vector2d tangent(double t) const {
    const double h = 0.005;
    const Eigen::Vector2d d = at(t + h) - at(t - h);
    return d.norm() > 0.0 ? Eigen::Vector2d(d.normalized()) : Eigen::Vector2d(1.0, 0.0);
  }
  Eigen::Matrix2Xd p;
  std::vector<double> s;
};

// The occluder's rectangle in table coordinates.
struct Rect {
  Eigen::Vector2d centre{0.0, 0.0};
  Eigen::Vector2d along{1.0, 0.0};
  double half_length = 0.0;
  double half_width = 0.0;
  // Signed distance inside (positive inside; the corners approximate), and the across coordinate.
  double inside(const Eigen::Vector2d& q, double* across = nullptr) const {
    const Eigen::Vector2d d = q - centre;
    const double a = d.dot(along);
    const double c = -along.y() * d.x() + along.x() * d.y();
    if (across != nullptr) *across = c;
    return std::min(half_length - std::abs(a), half_width - std::abs(c));
  }
};

// One strand's nearest passage at a pixel: its arc length, distance and offset from the centreline.
struct Hit {
  double s = -1.0;
  double d = kInf;
  double ox = 0.0;
  double oy = 0.0;
};
// The z-buffer on arc length keeps the top strand and the one under it (a third is never seen).
struct Hits {
  Hit top;
  Hit low;
};

void insertHit(Hits& h, const Hit& c, double same) {
  const auto keepNearest = [](Hit& into, const Hit& from) {
    if (from.d < into.d) into = from;
  };
  if (h.top.s < 0.0) {
    h.top = c;
  } else if (std::abs(c.s - h.top.s) < same) {
    keepNearest(h.top, c);
  } else if (c.s > h.top.s) {
    h.low = h.top;
    h.top = c;
  } else if (h.low.s < 0.0 || c.s > h.low.s + same) {
    h.low = c;
  } else if (std::abs(c.s - h.low.s) < same) {
    keepNearest(h.low, c);
  }
}

// Pixel box (inclusive, clipped) that holds the segment a→b widened by `reach` metres.
bool pixelBox(const Camera& cam, const Eigen::Vector2d& a, const Eigen::Vector2d& b, double reach, int width,
              int height, int box[4]) {
  const int steps = std::max(1, static_cast<int>(std::ceil((b - a).norm() / 0.005)));
  double lo_u = kInf, lo_v = kInf, hi_u = -kInf, hi_v = -kInf;
  for (int k = 0; k <= steps; ++k) {
    const Eigen::Vector2d q = a + (b - a) * (static_cast<double>(k) / steps);
    const Eigen::Vector2d c = cam.pixel(q);
    if (!c.allFinite()) continue;
    const double mx = (cam.pixel(q + Eigen::Vector2d(reach, 0.0)) - c).norm();
    const double my = (cam.pixel(q + Eigen::Vector2d(0.0, reach)) - c).norm();
    double margin = std::max(mx, my);
    if (!std::isfinite(margin)) margin = reach / cam.mpp;
    margin = 1.5 * margin + 2.0;
    lo_u = std::min(lo_u, c.x() - margin);
    hi_u = std::max(hi_u, c.x() + margin);
    lo_v = std::min(lo_v, c.y() - margin);
    hi_v = std::max(hi_v, c.y() + margin);
  }
  if (!(lo_u <= hi_u)) return false;
  box[0] = static_cast<int>(std::max(0.0, std::floor(lo_u)));
  box[1] = static_cast<int>(std::max(0.0, std::floor(lo_v)));
  box[2] = static_cast<int>(std::min(width - 1.0, std::ceil(hi_u)));
  box[3] = static_cast<int>(std::min(height - 1.0, std::ceil(hi_v)));
  return box[0] <= box[2] && box[1] <= box[3];
}

void validate(const SceneOptions& o) {
  const auto fail = [](const std::string& what) {
    throw std::invalid_argument("renderScene: " + what);
  };
  if (o.width < 2 || o.height < 2) fail("the image must be at least 2 x 2");
  if (!(o.metres_per_pixel > 0.0)) fail("metres_per_pixel must be positive");
  if (!(o.focal_px > 0.0)) fail("focal_px must be positive");
  if (o.centreline.cols() < 2 || !o.centreline.allFinite()) fail("the centreline needs 2 finite points");
  if (!(o.rope_width > 0.0)) fail("rope_width must be positive");
  if (o.jpeg_quality < 0 || o.jpeg_quality > 100) fail("jpeg_quality must be in 0..100");
  if (o.noise_std < 0.0 || o.blur_sigma < 0.0 || o.depth_noise_std < 0.0) fail("negative noise or blur");
  if (o.depth && !(o.depth_scale > 0.0)) fail("depth_scale must be positive");
  if (o.occluder && !(o.occluder->fraction > 0.0 && o.occluder->width > 0.0)) fail("empty occluder");
}

// Rasterises the rope segment by segment into a sparse z-buffer (slot per touched pixel).
void rasteriseRope(const Camera& cam, const Grid& grid, const Polyline& rope, double reach_m,
                   std::vector<int>& slot, std::vector<Hits>& hits) {
  const double same = 3.0 * reach_m + 4.0 * cam.mpp;
  int box[4];
  for (Eigen::Index i = 0; i + 1 < rope.p.cols(); ++i) {
    const Eigen::Vector2d a = rope.p.col(i);
    const Eigen::Vector2d ab = rope.p.col(i + 1) - a;
    const double len2 = ab.squaredNorm();
    if (len2 <= 0.0) continue;
    if (!pixelBox(cam, a, a + ab, reach_m, grid.width, grid.height, box)) continue;
    const double len = std::sqrt(len2);
    const double s0 = rope.s[static_cast<std::size_t>(i)];
    for (int v = box[1]; v <= box[3]; ++v) {
      for (int u = box[0]; u <= box[2]; ++u) {
        const std::size_t idx = static_cast<std::size_t>(v) * grid.width + u;
        const Eigen::Vector2d& q = grid.table[idx];
        if (std::isnan(q.x())) continue;
        const double t = std::clamp((q - a).dot(ab) / len2, 0.0, 1.0);
        const Eigen::Vector2d off = q - (a + t * ab);
        const double d = off.norm();
        if (d >= reach_m + grid.scale[idx]) continue;
        if (slot[idx] < 0) {
          slot[idx] = static_cast<int>(hits.size());
          hits.emplace_back();
        }
        insertHit(hits[static_cast<std::size_t>(slot[idx])], Hit{s0 + t * len, d, off.x(), off.y()}, same);
      }
    }
  }
}

// A lit cylinder: Lambert from above, and a small highlight from a light at the upper left.
cv::Vec3d ropeColour(const cv::Vec3d& base, const Hit& h, double r) {
  const double q = std::min(h.d / r, 1.0);
  const double up = std::sqrt(std::max(0.0, 1.0 - q * q));
  cv::Vec3d c = base * (0.55 + 0.45 * up);
  const double scale = h.d > r ? r / h.d : 1.0;
  const Eigen::Vector3d normal(h.ox * scale / r, h.oy * scale / r, up);
  static const Eigen::Vector3d half =
      (Eigen::Vector3d(-0.35, 0.35, 1.0).normalized() + Eigen::Vector3d(0.0, 0.0, 1.0)).normalized();
  const double spec = 0.3 * std::pow(std::max(0.0, normal.dot(half)), 30.0);
  return c + (cv::Vec3d(255.0, 255.0, 255.0) - c) * spec;
}

double cylinderHeight(double d, double r) {
  return d < r ? r + std::sqrt(r * r - d * d) : 0.0;
}

// Each layer blends into `colour` by its coverage (anti-aliased over a pixel) and raises `height`
// where it covers the pixel's centre.

void paintDistractor(const Distractor& dis, const cv::Vec3d& tape_colour, const Eigen::Vector2d& q, double m,
                     cv::Vec3d& colour, double& height) {
  if (dis.kind == Distractor::Kind::tape) {  // flat, on the table
    const Eigen::Vector2d span = dis.end - dis.start;
    const double len = span.norm();
    const Rect strip{0.5 * (dis.start + dis.end),
                     len > 0.0 ? Eigen::Vector2d(span / len) : Eigen::Vector2d(1.0, 0.0), 0.5 * len,
                     0.5 * dis.width};
    colour = mixColour(colour, tape_colour, clamp01(strip.inside(q) / m + 0.5));
    return;
  }
  const Eigen::Vector2d lo = dis.start.cwiseMin(dis.end);
  const Eigen::Vector2d hi = dis.start.cwiseMax(dis.end);
  const double e = std::min({q.x() - lo.x(), hi.x() - q.x(), q.y() - lo.y(), hi.y() - q.y()});
  const double alpha = clamp01(e / m + 0.5);
  if (alpha <= 0.0) return;
  // A slight bevel at the edges and a gradient away from the light (upper left).
  const Eigen::Vector2d size = (hi - lo).cwiseMax(1e-9);
  const double gradient = 1.0 - 0.06 * ((q.x() - lo.x()) / size.x() + (hi.y() - q.y()) / size.y());
  const double bevel = 0.85 + 0.15 * clamp01(e / 0.003);
  colour = mixColour(colour, toVec(dis.bgr) * (gradient * bevel), alpha);
  if (alpha >= 0.5) height = std::max(height, 0.03);
}

void paintRope(const Hits& hs, const cv::Vec3d& rope_colour, double r, double m, cv::Vec3d& colour,
               double& height) {
  const double shadow = kShadow * r;
  double h_low = 0.0;
  if (hs.low.s >= 0.0) {
    cv::Vec3d c = ropeColour(rope_colour, hs.low, r);
    c *= 1.0 - 0.45 * clamp01(1.0 - (hs.top.d - r) / shadow);  // the upper strand's edge shades it
    colour = mixColour(colour, c, clamp01((r - hs.low.d) / m + 0.5));
    h_low = cylinderHeight(hs.low.d, r);
  }
  colour = mixColour(colour, ropeColour(rope_colour, hs.top, r), clamp01((r - hs.top.d) / m + 0.5));
  const double h_top = cylinderHeight(hs.top.d, r);
  height = std::max({height, h_low, h_top > 0.0 ? h_top + h_low : 0.0});  // the top lies on the lower
}

// Dark grey, rounded across (a finger or a gripper jaw), 5 cm high.
void paintOccluder(const Rect& occluder, const Eigen::Vector2d& q, double m, cv::Vec3d& colour,
                   double& height) {
  double across = 0.0;
  const double alpha = clamp01(occluder.inside(q, &across) / m + 0.5);
  if (alpha <= 0.0) return;
  const double c = std::min(1.0, std::abs(across) / occluder.half_width);
  colour = mixColour(colour, cv::Vec3d(50.0, 50.0, 55.0) * (0.8 + 0.2 * std::sqrt(1.0 - c * c)), alpha);
  if (alpha >= 0.5) height = 0.05;
}

}  // namespace

Eigen::Vector2d tableToPixel(const SceneOptions& options, const Eigen::Vector2d& table) {
  return Camera(options).pixel(table);
}

Eigen::Vector2d pixelToTable(const SceneOptions& options, const Eigen::Vector2d& pixel) {
  const Camera cam(options);
  const Eigen::Vector2d ideal = undistortPixels(cam, {pixel})[0];
  return std::isnan(ideal.x()) ? ideal : cam.tableOfIdeal(ideal);
}

Scene renderScene(const SceneOptions& o) {
  validate(o);
  const Camera cam(o);
  const int width = o.width;
  const int height = o.height;
  const Grid grid = buildGrid(cam, width, height);
  const Polyline rope(o.centreline);
  const double r = 0.5 * o.rope_width;

  std::vector<int> slot(grid.table.size(), -1);
  std::vector<Hits> hits;
  rasteriseRope(cam, grid, rope, r * (1.0 + kShadow), slot, hits);

  std::optional<Rect> occluder;
  if (o.occluder) {
    const double centre_s = std::clamp(o.occluder->at, 0.0, 1.0) * rope.length();
    occluder = Rect{rope.at(centre_s), rope.tangent(centre_s), 0.5 * o.occluder->fraction * rope.length(),
                    0.5 * o.occluder->width};
  }

  const Wood wood(o, mix(o.seed, 1));
  const cv::Vec3d table_colour = toVec(o.table_bgr);
  const cv::Vec3d rope_colour = toVec(o.rope_bgr);
  const cv::Vec3d tape_colour = rope_colour + (cv::Vec3d(255.0, 255.0, 255.0) - rope_colour) * 0.15;

  cv::Mat_<cv::Vec3d> image(height, width);
  cv::Mat_<double> depth_m;
  if (o.depth) depth_m.create(height, width);
  // Every pixel on its own, the layers bottom up: table, distractors, rope, occluder.
  cv::parallel_for_(cv::Range(0, height), [&](const cv::Range& rows) {
    for (int v = rows.start; v < rows.end; ++v) {
      for (int u = 0; u < width; ++u) {
        const std::size_t idx = static_cast<std::size_t>(v) * width + u;
        const Eigen::Vector2d& q = grid.table[idx];
        if (std::isnan(q.x())) {  // no table here: black, no depth
          image(v, u) = cv::Vec3d(0.0, 0.0, 0.0);
          if (o.depth) depth_m(v, u) = 0.0;
          continue;
        }
        const double m = grid.scale[idx];
        cv::Vec3d colour = o.table_texture ? table_colour * wood.brightness(q) : table_colour;
        double h = 0.0;
        for (const Distractor& dis : o.distractors) paintDistractor(dis, tape_colour, q, m, colour, h);
        if (slot[idx] >= 0)
          paintRope(hits[static_cast<std::size_t>(slot[idx])], rope_colour, r, m, colour, h);
        if (occluder) paintOccluder(*occluder, q, m, colour, h);
        const double ramp =
            1.0 - o.lighting_gradient * 0.5 *
                      (static_cast<double>(u) / (width - 1) + static_cast<double>(v) / (height - 1));
        image(v, u) = colour * ramp;
        if (o.depth) depth_m(v, u) = o.table_depth * cam.w(q) - h;
      }
    }
  });

  if (o.blur_sigma > 0.0) cv::GaussianBlur(image, image, cv::Size(0, 0), o.blur_sigma);
  if (o.noise_std > 0.0) {
    cv::RNG rng(mix(o.seed, 2));
    cv::Mat noise(image.size(), CV_64FC3);
    rng.fill(noise, cv::RNG::NORMAL, 0.0, o.noise_std);
    image += noise;
  }
  Scene scene;
  image.convertTo(scene.bgr, CV_8UC3);  // rounds and clamps to 0..255
  if (o.jpeg_quality > 0) {
    std::vector<std::uint8_t> buffer;
    cv::imencode(".jpg", scene.bgr, buffer, {cv::IMWRITE_JPEG_QUALITY, o.jpeg_quality});
    scene.bgr = cv::imdecode(buffer, cv::IMREAD_COLOR);
  }

  if (o.depth) {
    cv::RNG rng(mix(o.seed, 3));
    cv::Mat noise(depth_m.size(), CV_64F, cv::Scalar(0.0));
    if (o.depth_noise_std > 0.0) rng.fill(noise, cv::RNG::NORMAL, 0.0, o.depth_noise_std);
    scene.depth.create(height, width, CV_16UC1);
    for (int v = 0; v < height; ++v) {
      for (int u = 0; u < width; ++u) {
        const double z = depth_m(v, u);
        const double units = z > 0.0 ? std::round((z + noise.at<double>(v, u)) / o.depth_scale) : 0.0;
        scene.depth.at<std::uint16_t>(v, u) = static_cast<std::uint16_t>(std::clamp(units, 0.0, 65535.0));
      }
    }
  }

  // The share of rope length under the occluder or out of the frame, by segment midpoints. In the
  // frame means the pixel it maps to sees it: a strong lens folds points far outside back in.
  double hidden = 0.0;
  for (Eigen::Index i = 0; i + 1 < rope.p.cols(); ++i) {
    const Eigen::Vector2d mid = 0.5 * (rope.p.col(i) + rope.p.col(i + 1));
    const Eigen::Vector2d px = cam.pixel(mid);
    bool outside = !(px.x() >= 0.0 && px.x() <= width - 1.0 && px.y() >= 0.0 && px.y() <= height - 1.0);
    if (!outside) {
      const std::size_t idx = static_cast<std::size_t>(std::lround(px.y())) * width +
                              static_cast<std::size_t>(std::lround(px.x()));
      outside = !((grid.table[idx] - mid).norm() < 2.0 * grid.scale[idx]);
    }
    if (outside || (occluder && occluder->inside(mid) >= 0.0)) {
      hidden += rope.s[static_cast<std::size_t>(i + 1)] - rope.s[static_cast<std::size_t>(i)];
    }
  }
  scene.hidden_fraction = rope.length() > 0.0 ? hidden / rope.length() : 0.0;

  nlohmann::json camera;
  camera["image_size"] = nlohmann::json::array({width, height});
  nlohmann::json points = nlohmann::json::array();
  const std::array<Eigen::Vector2d, 5> pixels{Eigen::Vector2d(0.0, 0.0), Eigen::Vector2d(width - 1.0, 0.0),
                                              Eigen::Vector2d(width - 1.0, height - 1.0),
                                              Eigen::Vector2d(0.0, height - 1.0),
                                              Eigen::Vector2d(cam.cx, cam.cy)};
  for (const Eigen::Vector2d& px : pixels) {
    const Eigen::Vector2d t = pixelToTable(o, px);
    if (!t.allFinite()) throw std::invalid_argument("renderScene: an image corner sees no table point");
    nlohmann::json point = nlohmann::json::object();
    point["pixel"] = nlohmann::json::array({px.x(), px.y()});
    point["table"] = nlohmann::json::array({t.x(), t.y()});
    points.push_back(point);
  }
  camera["table_points"] = points;
  if (cam.distorted) {
    camera["camera_matrix"] = nlohmann::json::array({nlohmann::json::array({cam.focal, 0.0, cam.cx}),
                                                     nlohmann::json::array({0.0, cam.focal, cam.cy}),
                                                     nlohmann::json::array({0.0, 0.0, 1.0})});
    camera["distortion"] = nlohmann::json::array({cam.k[0], cam.k[1], cam.k[2], cam.k[3], cam.k[4]});
  }
  if (o.depth) camera["depth_scale"] = o.depth_scale;
  scene.camera = camera;

  scene.truth = o.centreline;
  scene.truth_pixels.resize(2, o.centreline.cols());
  for (Eigen::Index i = 0; i < o.centreline.cols(); ++i)
    scene.truth_pixels.col(i) = cam.pixel(o.centreline.col(i));
  return scene;
}

// ---------------------------------------------------------------------------------------------
// Random ropes

namespace {

constexpr double kMaxCurvature = 45.0;  // 1/m: radius ≥ 2.2 cm, realistic for an 8 mm rope

double cross2(const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
  return a.x() * b.y() - a.y() * b.x();
}

// Proper crossings of non-adjacent segments, with the crossing points.
std::vector<Eigen::Vector2d> selfCrossings(const Eigen::Matrix2Xd& p) {
  std::vector<Eigen::Vector2d> found;
  const Eigen::Index n = p.cols() - 1;
  for (Eigen::Index i = 0; i < n; ++i) {
    const Eigen::Vector2d a = p.col(i), b = p.col(i + 1);
    const Eigen::Vector2d lo = a.cwiseMin(b), hi = a.cwiseMax(b);
    for (Eigen::Index j = i + 2; j < n; ++j) {
      const Eigen::Vector2d c = p.col(j), d = p.col(j + 1);
      if (std::max(c.x(), d.x()) < lo.x() || std::min(c.x(), d.x()) > hi.x() ||
          std::max(c.y(), d.y()) < lo.y() || std::min(c.y(), d.y()) > hi.y()) {
        continue;
      }
      const double d1 = cross2(b - a, c - a), d2 = cross2(b - a, d - a);
      const double d3 = cross2(d - c, a - c), d4 = cross2(d - c, b - c);
      // Touching (a zero) counts too, so that "no crossing" is strict.
      if (d1 * d2 <= 0.0 && d3 * d4 <= 0.0) {
        const double den = d1 - d2;
        found.push_back(den != 0.0 ? Eigen::Vector2d(c + (d - c) * (d1 / den)) : Eigen::Vector2d(c));
      }
    }
  }
  return found;
}

// Parts far apart along the rope stay two rope widths apart, except next to a crossing.
bool clearOfItself(const Eigen::Matrix2Xd& p, double ds, const std::vector<Eigen::Vector2d>& crossings) {
  const Eigen::Index step = std::max<Eigen::Index>(1, static_cast<Eigen::Index>(std::lround(0.002 / ds)));
  const Eigen::Index far = static_cast<Eigen::Index>(std::ceil(0.05 / ds));
  constexpr double kClear = 0.016;
  constexpr double kNearCrossing = 0.03;
  for (Eigen::Index i = 0; i < p.cols(); i += step) {
    for (Eigen::Index j = i + far; j < p.cols(); j += step) {
      if ((p.col(i) - p.col(j)).squaredNorm() >= kClear * kClear) continue;
      const bool excused = std::any_of(crossings.begin(), crossings.end(), [&](const Eigen::Vector2d& c) {
        return (p.col(i) - c).norm() < kNearCrossing && (p.col(j) - c).norm() < kNearCrossing;
      });
      if (!excused) return false;
    }
  }
  return true;
}

// A raised-cosine bump of unit integral over [start, start + span], added to kappa times `area`.
void addBump(std::vector<double>& kappa, double ds, double start, double span, double area, double ramp) {
  std::vector<double> shape(kappa.size(), 0.0);
  double integral = 0.0;
  for (std::size_t i = 0; i < kappa.size(); ++i) {
    const double s = (static_cast<double>(i) + 0.5) * ds - start;
    if (s < 0.0 || s > span) continue;
    const double edge = std::min(s, span - s);
    shape[i] = edge >= ramp ? 1.0 : 0.5 - 0.5 * std::cos(kPi * edge / ramp);
    integral += shape[i] * ds;
  }
  if (integral <= 0.0) return;
  for (std::size_t i = 0; i < kappa.size(); ++i) kappa[i] += area * shape[i] / integral;
}

}  // namespace

Eigen::Matrix2Xd randomRope(double length, int crossings, Eigen::Vector2d box, std::uint64_t seed) {
  if (!(length > 0.02)) throw std::invalid_argument("randomRope: length must exceed 2 cm");
  if (crossings < 0 || crossings > 2) throw std::invalid_argument("randomRope: crossings must be 0, 1 or 2");
  if (!(box.x() > 0.0 && box.y() > 0.0)) throw std::invalid_argument("randomRope: the box must be positive");
  const Eigen::Index n =
      std::max<Eigen::Index>(2, static_cast<Eigen::Index>(std::lround(length / 0.001)) + 1);
  const double ds = length / static_cast<double>(n - 1);
  constexpr double kArm = 0.04;  // the bends before and after a loop that open its crossing angle
  constexpr double kEnd = 0.03;  // no loop nearer an end
  constexpr int kAttempts = 4000;
  if (2.0 * kEnd + crossings * ((2.0 * kPi + 0.8) * 0.03 + 2.0 * kArm) > length) {
    throw std::invalid_argument("randomRope: too short for the loops");
  }

  for (int attempt = 0; attempt < kAttempts; ++attempt) {
    Random rng(mix(seed, static_cast<std::uint64_t>(attempt) + 17));
    std::vector<double> kappa(static_cast<std::size_t>(n - 1), 0.0);
    // Smooth base bending: a few long waves, stronger and shorter as attempts fail (a long rope in
    // a small box has to meander).
    const double compaction = 1.0 + attempt / 150.0;
    const double amplitude = rng.uniform(4.0, 18.0) * compaction;
    for (int k = 0; k < 3; ++k) {
      const double wave = 2.0 * kPi * std::sqrt(compaction) / rng.uniform(0.12, 0.6);
      const double phase = rng.uniform(0.0, 2.0 * kPi);
      const double weight = rng.uniform(0.2, 1.0);
      const double a = amplitude * weight * rng.sign() / 2.0;
      for (std::size_t i = 0; i < kappa.size(); ++i) {
        kappa[i] += a * std::sin(wave * (static_cast<double>(i) + 0.5) * ds + phase);
      }
    }
    // Loops: turn 2π + φ on radius R (an α loop), with −φ/2 bends on either side.
    double need = 2.0 * kEnd;
    std::array<double, 2> radius{}, extra{}, span{};
    for (int k = 0; k < crossings; ++k) {
      radius[k] = rng.uniform(0.03, 0.05);
      extra[k] = rng.uniform(0.8, 1.4);
      span[k] = (2.0 * kPi + extra[k]) * radius[k];
      need += span[k] + 2.0 * kArm;
    }
    if (need > length) continue;  // these radii do not fit: draw others
    double cursor = kEnd + rng.uniform(0.0, length - need);
    double slack = length - need - (cursor - kEnd);
    for (int k = 0; k < crossings; ++k) {
      const double turn = rng.sign();
      const double start = cursor + kArm;
      addBump(kappa, ds, cursor, kArm, -turn * 0.5 * extra[k], 0.02);
      addBump(kappa, ds, start, span[k], turn * (2.0 * kPi + extra[k]), 0.012);
      addBump(kappa, ds, start + span[k], kArm, -turn * 0.5 * extra[k], 0.02);
      const double gap = rng.uniform(0.0, slack);
      slack -= gap;
      cursor = start + span[k] + kArm + gap;
    }
    for (double& k : kappa) k = std::clamp(k, -kMaxCurvature, kMaxCurvature);

    Eigen::Matrix2Xd p(2, n);
    p.col(0).setZero();
    double heading = 0.0;
    for (Eigen::Index i = 0; i + 1 < n; ++i) {
      const double turn = kappa[static_cast<std::size_t>(i)] * ds;
      const double mid = heading + 0.5 * turn;
      p.col(i + 1) = p.col(i) + ds * Eigen::Vector2d(std::cos(mid), std::sin(mid));
      heading += turn;
    }
    // Turn it so that it fits the box (the cheap test first): from a random angle, 36 of them.
    const double angle0 = rng.uniform(0.0, 2.0 * kPi);
    Eigen::Matrix2Xd placed;
    for (int k = 0; k < 36 && placed.cols() == 0; ++k) {
      const double angle = angle0 + 2.0 * kPi * k / 36.0;
      Eigen::Matrix2d rot;
      rot << std::cos(angle), -std::sin(angle), std::sin(angle), std::cos(angle);
      Eigen::Matrix2Xd q = rot * p;
      const Eigen::Vector2d lo = q.rowwise().minCoeff(), hi = q.rowwise().maxCoeff();
      const Eigen::Vector2d room = 2.0 * box - (hi - lo);
      if (room.x() < 0.0 || room.y() < 0.0) continue;
      // Anywhere it fits: lo lands in [−box, −box + room].
      const double tx = -box.x() + rng.uniform(0.0, room.x());
      const double ty = -box.y() + rng.uniform(0.0, room.y());
      const Eigen::Vector2d target(tx, ty);
      q.colwise() += target - lo;
      placed = q;
    }
    if (placed.cols() == 0) continue;
    const std::vector<Eigen::Vector2d> found = selfCrossings(placed);
    if (static_cast<int>(found.size()) != crossings) continue;
    if (!clearOfItself(placed, ds, found)) continue;
    return placed;
  }
  throw std::runtime_error("randomRope: no rope found that fits the box with the crossings asked for");
}

// ---------------------------------------------------------------------------------------------
// Metrics

namespace {

Eigen::Matrix2Xd densify(const Eigen::Matrix2Xd& p, double step) {
  if (p.cols() < 2) return p;
  std::vector<Eigen::Vector2d> out;
  out.reserve(static_cast<std::size_t>(p.cols()));
  out.emplace_back(p.col(0));
  for (Eigen::Index i = 0; i + 1 < p.cols(); ++i) {
    const Eigen::Vector2d a = p.col(i), b = p.col(i + 1);
    const int pieces = std::max(1, static_cast<int>(std::ceil((b - a).norm() / step - 1e-9)));
    for (int k = 1; k <= pieces; ++k) out.emplace_back(a + (b - a) * (static_cast<double>(k) / pieces));
  }
  Eigen::Matrix2Xd q(2, static_cast<Eigen::Index>(out.size()));
  for (std::size_t i = 0; i < out.size(); ++i) q.col(static_cast<Eigen::Index>(i)) = out[i];
  return q;
}

double polylineLength(const Eigen::Matrix2Xd& p) {
  double total = 0.0;
  for (Eigen::Index i = 0; i + 1 < p.cols(); ++i) total += (p.col(i + 1) - p.col(i)).norm();
  return total;
}

// Parameter (0..1) and distance of q's projection on segment a→b.
std::pair<double, double> project(const Eigen::Vector2d& q, const Eigen::Vector2d& a,
                                  const Eigen::Vector2d& b) {
  const Eigen::Vector2d ab = b - a;
  const double len2 = ab.squaredNorm();
  const double t = len2 > 0.0 ? std::clamp((q - a).dot(ab) / len2, 0.0, 1.0) : 0.0;
  return {t, (q - (a + t * ab)).norm()};
}

double distanceToPolyline(const Eigen::Vector2d& q, const Eigen::Matrix2Xd& p) {
  if (p.cols() == 1) return (q - p.col(0)).norm();
  double best = kInf;
  for (Eigen::Index j = 0; j + 1 < p.cols(); ++j)
    best = std::min(best, project(q, p.col(j), p.col(j + 1)).second);
  return best;
}

double meanDistance(const Eigen::Matrix2Xd& from, const Eigen::Matrix2Xd& to) {
  double total = 0.0;
  for (Eigen::Index i = 0; i < from.cols(); ++i) total += distanceToPolyline(from.col(i), to);
  return total / static_cast<double>(from.cols());
}

bool orderRight(const Eigen::Matrix2Xd& est, const Eigen::Matrix2Xd& truth, double rope_width) {
  const Polyline line(truth);
  const double window = 0.003 + rope_width;
  const auto segments = truth.cols() - 1;
  double previous = 0.0, highest = -kInf;
  for (Eigen::Index i = 0; i < est.cols(); ++i) {
    const Eigen::Vector2d q = est.col(i);
    // Per strand (a run of segments within the window), its nearest projection.
    double nearest_d = kInf, nearest_s = 0.0, chosen = kNaN;
    double run_d = kInf, run_s = 0.0;
    bool in_run = false;
    const auto closeRun = [&] {
      if (in_run && (std::isnan(chosen) || std::abs(run_s - previous) < std::abs(chosen - previous)))
        chosen = run_s;
      in_run = false;
      run_d = kInf;
    };
    for (Eigen::Index j = 0; j < segments; ++j) {
      const auto [t, d] = project(q, truth.col(j), truth.col(j + 1));
      const std::size_t js = static_cast<std::size_t>(j);
      const double s = line.s[js] + t * (line.s[js + 1] - line.s[js]);
      if (d < nearest_d) {
        nearest_d = d;
        nearest_s = s;
      }
      if (d <= window) {
        in_run = true;
        if (d < run_d) {
          run_d = d;
          run_s = s;
        }
      } else {
        closeRun();
      }
    }
    closeRun();
    if (nearest_d > 0.010) return false;
    const double s = (i == 0 || std::isnan(chosen)) ? nearest_s : chosen;
    if (i > 0 && (s < highest - 0.005 || s > previous + 0.030)) return false;
    previous = s;
    highest = std::max(highest, s);
  }
  return true;
}

}  // namespace

CentrelineError compareCentrelines(const Eigen::Matrix2Xd& estimated, const Eigen::Matrix2Xd& truth,
                                   double rope_width) {
  if (estimated.cols() < 1 || truth.cols() < 2) {
    throw std::invalid_argument("compareCentrelines: needs an estimate and a truth of 2 points or more");
  }
  CentrelineError e;
  const Eigen::Index last = estimated.cols() - 1;
  const Eigen::Vector2d t0 = truth.col(0), t1 = truth.col(truth.cols() - 1);
  const double same = (estimated.col(0) - t0).norm() + (estimated.col(last) - t1).norm();
  const double other = (estimated.col(0) - t1).norm() + (estimated.col(last) - t0).norm();
  e.flipped = other < same;
  e.endpoint_mm = 1000.0 * 0.5 * std::min(same, other);
  const Eigen::Matrix2Xd oriented = e.flipped ? Eigen::Matrix2Xd(estimated.rowwise().reverse()) : estimated;
  const Eigen::Matrix2Xd est = densify(oriented, 0.001);
  const Eigen::Matrix2Xd tru = densify(truth, 0.001);
  e.mean_mm = 1000.0 * 0.5 * (meanDistance(est, truth) + meanDistance(tru, oriented));
  e.length_ratio = polylineLength(estimated) / polylineLength(truth);
  e.order_right = orderRight(est, truth, rope_width);
  return e;
}

}  // namespace dloplan::scene
