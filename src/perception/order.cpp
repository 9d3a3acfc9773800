// Stage 4 of observe(): the skeleton's paths joined into the rope, in order.

#include <fmt/format.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "dloplan/common/error.hpp"
#include "dloplan/model/polyline.hpp"
#include "stages.hpp"

namespace dloplan::perception::detail {

namespace {

constexpr double kRightAngle = 1.5707963267948966;

double length(const std::vector<Eigen::Vector2d>& p) {
  double s = 0.0;
  for (std::size_t i = 1; i < p.size(); ++i) s += (p[i] - p[i - 1]).norm();
  return s;
}

// A cubic Hermite curve from a to b leaving a along `da` and arriving along `db` (unit vectors),
// sampled about every pixel, ends excluded.
void appendBridge(std::vector<Eigen::Vector2d>& out, const Eigen::Vector2d& a, const Eigen::Vector2d& da,
                  const Eigen::Vector2d& b, const Eigen::Vector2d& db) {
  const double d = (b - a).norm();
  const int n = std::max(1, static_cast<int>(std::ceil(d)));
  for (int i = 1; i < n; ++i) {
    const double s = static_cast<double>(i) / n;
    const double h00 = 2 * s * s * s - 3 * s * s + 1, h10 = s * s * s - 2 * s * s + s;
    const double h01 = -2 * s * s * s + 3 * s * s, h11 = s * s * s - s * s;
    // Tangents of 0.7 × the gap: a long gap bends the least that meets both ends' directions.
    out.emplace_back(h00 * a + h10 * 0.7 * d * da + h01 * b + h11 * 0.7 * d * db);
  }
}

// Index of the point of `polyline` nearest to p and its arc length.
std::pair<std::size_t, double> project(const std::vector<Eigen::Vector2d>& polyline,
                                       const Eigen::Vector2d& p) {
  std::size_t best = 0;
  double best_d = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < polyline.size(); ++i) {
    const double d = (polyline[i] - p).squaredNorm();
    if (d < best_d) best_d = d, best = i;
  }
  double s = 0.0;
  for (std::size_t i = 1; i <= best; ++i) s += (polyline[i] - polyline[i - 1]).norm();
  return {best, s};
}

// The part of `previous` beyond index `from` (towards its end when `forward`, else its start),
// moved rigidly as the visible end moved: the rigid fit of the previous polyline's points nearest
// to the last visible pixels onto those pixels (a direction taken at one point would turn the
// copied part arbitrarily where the rope is kinked, as it is at a gripper).
std::vector<Eigen::Vector2d> previousTail(const std::vector<Eigen::Vector2d>& previous, std::size_t from,
                                          bool forward, const std::vector<Eigen::Vector2d>& visible_end) {
  std::vector<Eigen::Vector2d> tail;
  if (forward) {
    for (std::size_t i = from; i < previous.size(); ++i) tail.push_back(previous[i]);
  } else {
    for (std::size_t i = from + 1; i-- > 0;) tail.push_back(previous[i]);
  }
  if (tail.size() < 2 || visible_end.size() < 3) return {};
  Eigen::Matrix2Xd near(2, static_cast<Eigen::Index>(visible_end.size()));
  Eigen::Matrix2Xd seen(2, static_cast<Eigen::Index>(visible_end.size()));
  for (std::size_t i = 0; i < visible_end.size(); ++i) {
    near.col(static_cast<Eigen::Index>(i)) = previous[project(previous, visible_end[i]).first];
    seen.col(static_cast<Eigen::Index>(i)) = visible_end[i];
  }
  const RigidMotion motion = bestRigidFit(near, seen);
  for (auto& p : tail) p = motion.rotation * p + motion.translation;
  // It starts where the visible rope ends.
  const Eigen::Vector2d shift = visible_end.back() - tail.front();
  for (auto& p : tail) p += shift;
  return tail;
}

}  // namespace

OrderedRope orderRope(const SkeletonGraph& graph, const Camera& camera, std::optional<double> rope_length,
                      const std::vector<Eigen::Vector2d>* previous_pixels) {
  const std::size_t ends = graph.ends.size();
  const double w = graph.width;
  std::vector<int> link(ends, -1);
  std::vector<bool> gap_link(ends, false);
  DisjointSets chains(graph.paths.size());
  for (const auto& [a, b] : graph.crossing_links) {
    if (!chains.unite(graph.ends[static_cast<std::size_t>(a)].path,
                      graph.ends[static_cast<std::size_t>(b)].path))
      continue;
    link[static_cast<std::size_t>(a)] = b;
    link[static_cast<std::size_t>(b)] = a;
  }

  // The rope's expected length in pixels, near the middle of the skeleton.
  double total_px = 0.0;
  for (const Path& p : graph.paths) total_px += length(p.pixels);
  Eigen::Vector2d middle = Eigen::Vector2d::Zero();
  std::size_t count = 0;
  for (const Path& p : graph.paths)
    for (const auto& q : p.pixels) middle += q, ++count;
  middle /= static_cast<double>(std::max<std::size_t>(count, 1));
  const double mpp = camera.metresPerPixel(middle);
  const double expected_px = rope_length ? *rope_length / mpp : total_px;

  // Gaps (something over the rope) bridged between free ends by distance and direction, the
  // cheapest first, never into a cycle (as DLOFTBs does).
  struct Candidate {
    double cost;
    int a, b;
  };
  std::vector<Candidate> candidates;
  const double max_gap = std::max(6.0 * w, 0.45 * expected_px);
  for (std::size_t a = 0; a < ends; ++a) {
    if (link[a] >= 0) continue;
    const PathEnd& ea = graph.ends[a];
    if (ea.at_border) continue;
    for (std::size_t b = a + 1; b < ends; ++b) {
      if (link[b] >= 0) continue;
      const PathEnd& eb = graph.ends[b];
      if (eb.at_border || ea.path == eb.path) continue;
      const Eigen::Vector2d gap = eb.position - ea.position;
      const double d = gap.norm();
      if (d > max_gap) continue;
      double cost = d / w;
      if (d > 2.0 * w) {
        const Eigen::Vector2d g = gap / d;
        const double t1 = std::acos(std::clamp(ea.direction.dot(g), -1.0, 1.0));
        const double t2 = std::acos(std::clamp(-eb.direction.dot(g), -1.0, 1.0));
        // A long gap must run on from both ends; a short one may turn: under a gripper the rope is
        // kinked where it was held.
        const bool short_gap = d <= 5.0 * w;
        if (!short_gap && (t1 > 0.85 * kRightAngle || t2 > 0.85 * kRightAngle)) continue;
        cost += (short_gap ? 1.0 : 4.0) * (t1 * t1 + t2 * t2);
      }
      candidates.push_back({cost, static_cast<int>(a), static_cast<int>(b)});
    }
  }
  std::sort(candidates.begin(), candidates.end(),
            [](const Candidate& x, const Candidate& y) { return x.cost < y.cost; });
  for (const Candidate& c : candidates) {
    if (link[static_cast<std::size_t>(c.a)] >= 0 || link[static_cast<std::size_t>(c.b)] >= 0) continue;
    if (!chains.unite(graph.ends[static_cast<std::size_t>(c.a)].path,
                      graph.ends[static_cast<std::size_t>(c.b)].path))
      continue;
    link[static_cast<std::size_t>(c.a)] = c.b;
    link[static_cast<std::size_t>(c.b)] = c.a;
    gap_link[static_cast<std::size_t>(c.a)] = gap_link[static_cast<std::size_t>(c.b)] = true;
  }

  // Each chain walked from one of its free ends.
  const auto walk = [&](int start) {
    OrderedRope rope;
    std::vector<bool> seen(graph.paths.size(), false);
    int current = start;
    rope.touches_border = graph.ends[static_cast<std::size_t>(start)].at_border;
    for (;;) {
      const PathEnd& entry = graph.ends[static_cast<std::size_t>(current)];
      if (seen[static_cast<std::size_t>(entry.path)]) break;
      seen[static_cast<std::size_t>(entry.path)] = true;
      const auto& px = graph.paths[static_cast<std::size_t>(entry.path)].pixels;
      if (!entry.back) {
        rope.pixels.insert(rope.pixels.end(), px.begin(), px.end());
      } else {
        rope.pixels.insert(rope.pixels.end(), px.rbegin(), px.rend());
      }
      const int exit = current ^ 1;
      const int next = link[static_cast<std::size_t>(exit)];
      const PathEnd& out = graph.ends[static_cast<std::size_t>(exit)];
      if (next < 0) {
        rope.touches_border = rope.touches_border || out.at_border;
        break;
      }
      const PathEnd& in = graph.ends[static_cast<std::size_t>(next)];
      const std::size_t from = rope.pixels.size() - 1;
      appendBridge(rope.pixels, out.position, out.direction, in.position, -in.direction);
      if (gap_link[static_cast<std::size_t>(exit)]) {
        rope.bridged.emplace_back(from, rope.pixels.size());
        rope.bridges.emplace_back(out.position, in.position);
      }
      current = next;
    }
    return rope;
  };
  struct Chain {
    OrderedRope rope;
    int first_end, last_end;
    double metres;
  };
  std::vector<Chain> found;
  std::vector<bool> root_done(graph.paths.size(), false);
  for (std::size_t e = 0; e < ends; ++e) {
    if (link[e] >= 0) continue;
    const int root = chains.find(graph.ends[e].path);
    if (root_done[static_cast<std::size_t>(root)]) continue;
    root_done[static_cast<std::size_t>(root)] = true;
    Chain chain{walk(static_cast<int>(e)), static_cast<int>(e), -1, 0.0};
    if (chain.rope.pixels.size() < 2) continue;
    // Measured over every few pixels: 8-connected steps overstate a curve's length by up to 8 %.
    const auto& all = chain.rope.pixels;
    const std::size_t step = std::max<std::size_t>(2, static_cast<std::size_t>(w / 2.0));
    std::vector<Eigen::Vector2d> sparse;
    for (std::size_t i = 0; i < all.size(); i += step) sparse.push_back(all[i]);
    if ((sparse.back() - all.back()).norm() > 0.0) sparse.push_back(all.back());
    Eigen::Matrix2Xd px(2, static_cast<Eigen::Index>(sparse.size()));
    for (std::size_t i = 0; i < sparse.size(); ++i) px.col(static_cast<Eigen::Index>(i)) = sparse[i];
    const Eigen::Matrix2Xd table = camera.pixelsToTable(px);
    for (Eigen::Index i = 1; i < table.cols(); ++i) chain.metres += (table.col(i) - table.col(i - 1)).norm();
    found.push_back(std::move(chain));
  }
  if (found.empty()) throw InputError("image", "no rope found: the segmented pixels form no line");
  std::sort(found.begin(), found.end(), [](const Chain& x, const Chain& y) { return x.metres > y.metres; });

  // The rope: the chain of the task's length, else the longest; two that fit alike are refused.
  std::size_t chosen = 0;
  if (rope_length) {
    std::vector<std::size_t> fitting;
    for (std::size_t i = 0; i < found.size(); ++i)
      if (std::abs(found[i].metres / *rope_length - 1.0) <= 0.1) fitting.push_back(i);
    if (fitting.size() >= 2) {
      throw InputError(
          "image", fmt::format("two candidates fit the rope ({:.3f} m and {:.3f} m long, the rope {:.3f} m): "
                               "give rope.hsv_low/hsv_high in the camera file, or --previous",
                               found[fitting[0]].metres, found[fitting[1]].metres, *rope_length));
    }
    if (fitting.size() == 1) chosen = fitting[0];
  } else if (found.size() >= 2 && found[1].metres > 0.7 * found[0].metres) {
    throw InputError("image",
                     fmt::format("two candidates fit alike ({:.3f} m and {:.3f} m long): give --task (the "
                                 "rope's length), rope.hsv_low/hsv_high in the camera file, or --previous",
                                 found[0].metres, found[1].metres));
  }
  OrderedRope rope = std::move(found[chosen].rope);

  // A hidden end (under a gripper at the tip) filled in from the previous observation.
  if (previous_pixels != nullptr && previous_pixels->size() >= 2 && rope_length &&
      found[chosen].metres < 0.97 * *rope_length && rope.pixels.size() >= 4) {
    const auto& prev = *previous_pixels;
    const double prev_length = length(prev);
    const auto [head_index, head_s] = project(prev, rope.pixels.front());
    const auto [tail_index, tail_s] = project(prev, rope.pixels.back());
    const bool forward = head_s <= tail_s;
    const double head_missing = forward ? head_s : prev_length - head_s;
    const double tail_missing = forward ? prev_length - tail_s : tail_s;
    const std::size_t k =
        std::min<std::size_t>(rope.pixels.size() - 1, static_cast<std::size_t>(1.5 * w) + 1);
    if (head_missing > 2.0 * w) {
      // The visible end's last pixels, listed towards the end.
      const auto m = static_cast<std::ptrdiff_t>(std::min(rope.pixels.size(), 4 * k + 1));
      std::vector<Eigen::Vector2d> end(rope.pixels.rend() - m, rope.pixels.rend());
      std::vector<Eigen::Vector2d> head = previousTail(prev, head_index, !forward, end);
      if (head.size() >= 2) {
        std::reverse(head.begin(), head.end());
        head.pop_back();
        const std::size_t added = head.size();
        for (auto& [a, b] : rope.bridged) a += added, b += added;
        rope.bridged.insert(rope.bridged.begin(), {0, added});
        rope.bridges.emplace_back(head.front(), rope.pixels.front());
        rope.pixels.insert(rope.pixels.begin(), head.begin(), head.end());
      }
    }
    if (tail_missing > 2.0 * w) {
      const std::size_t n = rope.pixels.size();
      const auto m = static_cast<std::ptrdiff_t>(std::min(n, 4 * k + 1));
      std::vector<Eigen::Vector2d> end(rope.pixels.end() - m, rope.pixels.end());
      std::vector<Eigen::Vector2d> tail = previousTail(prev, tail_index, forward, end);
      if (tail.size() >= 2) {
        rope.bridged.emplace_back(n - 1, n - 1 + tail.size() - 1);
        rope.bridges.emplace_back(rope.pixels.back(), tail.back());
        rope.pixels.insert(rope.pixels.end(), tail.begin() + 1, tail.end());
      }
    }
  }
  return rope;
}

}  // namespace dloplan::perception::detail
