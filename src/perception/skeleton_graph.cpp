// Stages 2 and 3 of observe(): thinning, the skeleton graph, spurs, wide parts and crossings.

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <opencv2/imgproc.hpp>
#include <opencv2/ximgproc.hpp>
#include <vector>

#include "stages.hpp"

namespace dloplan::perception::detail {

namespace {

constexpr std::array<int, 8> kDu = {1, 1, 0, -1, -1, -1, 0, 1};  // circular order around a pixel
constexpr std::array<int, 8> kDv = {0, 1, 1, 1, 0, -1, -1, -1};

// Zhang–Suen leaves 4-connected corners on diagonal runs; without them every skeleton pixel of a
// line has exactly two neighbours, so degree tells ends, lines and junctions apart.
void removeStaircases(cv::Mat& skel) {
  for (int v = 1; v + 1 < skel.rows; ++v) {
    for (int u = 1; u + 1 < skel.cols; ++u) {
      if (skel.at<std::uint8_t>(v, u) == 0) continue;
      const auto at = [&](int du, int dv) {
        return skel.at<std::uint8_t>(v + dv, u + du) != 0;
      };
      const bool n = at(0, -1), s = at(0, 1), e = at(1, 0), w = at(-1, 0);
      if ((n && e && !s && !w && !at(-1, 1)) || (n && w && !s && !e && !at(1, 1)) ||
          (s && e && !n && !w && !at(-1, -1)) || (s && w && !n && !e && !at(1, -1))) {
        skel.at<std::uint8_t>(v, u) = 0;
      }
    }
  }
}

struct RawPath {
  std::vector<cv::Point> pixels;
  int node[2] = {-1, -1};
  bool alive = true;
};

}  // namespace

SkeletonGraph buildSkeletonGraph(const cv::Mat& mask) {
  SkeletonGraph graph;
  const cv::Rect whole(0, 0, mask.cols, mask.rows);
  cv::Rect roi = cv::boundingRect(mask);
  if (roi.area() == 0) return graph;
  roi = cv::Rect(roi.x - 2, roi.y - 2, roi.width + 4, roi.height + 4) & whole;
  cv::Mat local = mask(roi).clone();

  // Thinned component by component over each one's own box: Zhang–Suen runs as many passes as
  // the widest part needs over the whole box it is given, so a wide distractor must not make the
  // rope's box pay for its passes. Specks far smaller than a rope are dropped.
  cv::Mat skel = cv::Mat::zeros(local.size(), CV_8U);
  {
    cv::Mat labels, stats, centroids;
    const int count = cv::connectedComponentsWithStats(local, labels, stats, centroids, 8, CV_32S);
    for (int c = 1; c < count; ++c) {
      const cv::Rect box(stats.at<int>(c, cv::CC_STAT_LEFT), stats.at<int>(c, cv::CC_STAT_TOP),
                         stats.at<int>(c, cv::CC_STAT_WIDTH), stats.at<int>(c, cv::CC_STAT_HEIGHT));
      const cv::Mat component = labels(box) == c;
      if (stats.at<int>(c, cv::CC_STAT_AREA) < 40) {
        local(box).setTo(0, component);
        continue;
      }
      cv::Mat padded = cv::Mat::zeros(box.height + 2, box.width + 2, CV_8U);
      component.copyTo(padded(cv::Rect(1, 1, box.width, box.height)));
      cv::Mat thin;
      cv::ximgproc::thinning(padded, thin, cv::ximgproc::THINNING_ZHANGSUEN);
      skel(box) |= thin(cv::Rect(1, 1, box.width, box.height));
    }
  }
  cv::Mat dt;
  cv::distanceTransform(local, dt, cv::DIST_L2, cv::DIST_MASK_PRECISE);
  removeStaircases(skel);

  // The rope's half width: the most common distance to the edge along the skeleton.
  std::vector<float> radii;
  for (int v = 0; v < skel.rows; ++v)
    for (int u = 0; u < skel.cols; ++u)
      if (skel.at<std::uint8_t>(v, u) != 0) radii.push_back(dt.at<float>(v, u));
  if (radii.empty()) return graph;
  std::array<int, 256> histogram{};
  for (float r : radii) ++histogram[static_cast<std::size_t>(std::clamp(static_cast<int>(r * 2.0F), 0, 255))];
  // The thinnest common width, not the commonest: a gripper the colour picks up can have more
  // skeleton than the rope it hides (its medial axis spreads over many widths, the rope's does not).
  std::array<double, 256> smooth{};
  for (std::size_t i = 1; i + 1 < histogram.size(); ++i)
    smooth[i] = 0.25 * histogram[i - 1] + 0.5 * histogram[i] + 0.25 * histogram[i + 1];
  const double highest = *std::max_element(smooth.begin() + 2, smooth.end());
  std::size_t peak = 2;
  while (peak + 1 < smooth.size() && !(smooth[peak] >= 0.2 * highest && smooth[peak] >= smooth[peak - 1] &&
                                       smooth[peak] >= smooth[peak + 1]))
    ++peak;
  const auto mode = static_cast<double>(peak);
  std::vector<float> near_mode;
  for (float r : radii)
    if (std::abs(static_cast<double>(r) - mode / 2.0) < 0.35 * mode / 2.0 + 1.0) near_mode.push_back(r);
  // A mask with no edge in view (it fills the frame) has no width: it is not a rope.
  if (near_mode.empty()) return graph;
  std::nth_element(near_mode.begin(), near_mode.begin() + static_cast<std::ptrdiff_t>(near_mode.size() / 2),
                   near_mode.end());
  const double radius = std::max(1.0, static_cast<double>(near_mode[near_mode.size() / 2]));
  graph.width = 2.0 * radius;

  // Wide blobs (a gripper or a hand the colour picked up, a box): their core is far thicker than
  // the rope. Rebuilt from their medial axis and cut out of the skeleton.
  cv::Mat blob = cv::Mat::zeros(local.size(), CV_8U);
  {
    cv::Mat core = dt > std::max(3.5 * radius, radius + 6.0);
    for (int v = 0; v < core.rows; ++v)
      for (int u = 0; u < core.cols; ++u)
        if (core.at<std::uint8_t>(v, u) != 0 && skel.at<std::uint8_t>(v, u) != 0)
          cv::circle(blob, {u, v}, static_cast<int>(std::ceil(static_cast<double>(dt.at<float>(v, u)) + 2.0)),
                     255, cv::FILLED);
    skel.setTo(0, blob);
  }

  // Pixels → nodes (ends, junction clusters) → paths between them.
  const int rows = skel.rows, cols = skel.cols;
  const auto on = [&](int u, int v) {
    return u >= 0 && v >= 0 && u < cols && v < rows && skel.at<std::uint8_t>(v, u) != 0;
  };
  const auto degree = [&](int u, int v) {
    int n = 0;
    for (int k = 0; k < 8; ++k)
      n += on(u + kDu[static_cast<std::size_t>(k)], v + kDv[static_cast<std::size_t>(k)]) ? 1 : 0;
    return n;
  };
  cv::Mat node_of(skel.size(), CV_32S, cv::Scalar(-1));
  std::vector<std::vector<cv::Point>> node_pixels;
  for (int v = 0; v < rows; ++v) {
    for (int u = 0; u < cols; ++u) {
      if (!on(u, v) || node_of.at<int>(v, u) >= 0) continue;
      const int d = degree(u, v);
      if (d == 2) continue;
      const int id = static_cast<int>(node_pixels.size());
      node_pixels.emplace_back();
      if (d <= 1) {
        node_of.at<int>(v, u) = id;
        node_pixels.back().push_back({u, v});
        continue;
      }
      // A junction: with its 8-connected junction neighbours, one node.
      std::vector<cv::Point> stack{{u, v}};
      node_of.at<int>(v, u) = id;
      while (!stack.empty()) {
        const cv::Point p = stack.back();
        stack.pop_back();
        node_pixels.back().push_back(p);
        for (int k = 0; k < 8; ++k) {
          const int x = p.x + kDu[static_cast<std::size_t>(k)], y = p.y + kDv[static_cast<std::size_t>(k)];
          if (on(x, y) && node_of.at<int>(y, x) < 0 && degree(x, y) >= 3) {
            node_of.at<int>(y, x) = id;
            stack.emplace_back(x, y);
          }
        }
      }
    }
  }
  std::vector<RawPath> paths;
  cv::Mat visited = cv::Mat::zeros(skel.size(), CV_8U);
  for (int id = 0; id < static_cast<int>(node_pixels.size()); ++id) {
    for (const cv::Point& start : node_pixels[static_cast<std::size_t>(id)]) {
      for (int k = 0; k < 8; ++k) {
        cv::Point p(start.x + kDu[static_cast<std::size_t>(k)], start.y + kDv[static_cast<std::size_t>(k)]);
        if (!on(p.x, p.y)) continue;
        const int other = node_of.at<int>(p.y, p.x);
        if (other == id) continue;
        if (other >= 0) {
          if (other > id) paths.push_back({{start, p}, {id, other}, true});  // two nodes side by side
          continue;
        }
        if (visited.at<std::uint8_t>(p.y, p.x) != 0) continue;
        RawPath path;
        path.pixels = {start, p};
        path.node[0] = id;
        visited.at<std::uint8_t>(p.y, p.x) = 1;
        cv::Point previous = start;
        for (;;) {
          cv::Point next(-1, -1);
          int reached = -1;
          for (int j = 0; j < 8; ++j) {
            const cv::Point q(p.x + kDu[static_cast<std::size_t>(j)], p.y + kDv[static_cast<std::size_t>(j)]);
            if (!on(q.x, q.y) || q == previous) continue;
            const int n = node_of.at<int>(q.y, q.x);
            if (n >= 0) {
              if (!(n == id && path.pixels.size() <= 2)) reached = n, next = q;
              continue;
            }
            if (visited.at<std::uint8_t>(q.y, q.x) == 0 && reached < 0) next = q;
          }
          if (next.x < 0) break;  // a dead end that was not a node (cannot happen after cleaning)
          path.pixels.push_back(next);
          if (reached >= 0 && node_of.at<int>(next.y, next.x) == reached) {
            path.node[1] = reached;
            break;
          }
          visited.at<std::uint8_t>(next.y, next.x) = 1;
          previous = p;
          p = next;
        }
        if (path.node[1] >= 0) paths.push_back(std::move(path));
      }
    }
  }

  // Node degrees; spurs (a short path from a junction to a free end) pruned, paths through a
  // node of degree 2 merged, until nothing changes.
  const auto node_degree = [&](int node) {
    int d = 0;
    for (const RawPath& p : paths)
      if (p.alive) d += (p.node[0] == node ? 1 : 0) + (p.node[1] == node ? 1 : 0);
    return d;
  };
  const auto raw_width = [&](const RawPath& p) {
    std::vector<float> r;
    for (const cv::Point& q : p.pixels) r.push_back(dt.at<float>(q.y, q.x));
    std::nth_element(r.begin(), r.begin() + static_cast<std::ptrdiff_t>(r.size() / 2), r.end());
    return 2.0 * static_cast<double>(r[r.size() / 2]);
  };
  const auto raw_length = [](const RawPath& p) {
    double s = 0.0;
    for (std::size_t i = 1; i < p.pixels.size(); ++i) s += cv::norm(p.pixels[i] - p.pixels[i - 1]);
    return s;
  };
  const double spur = 1.5 * graph.width + 2.0;
  for (bool changed = true; changed;) {
    changed = false;
    for (RawPath& p : paths) {
      if (!p.alive) continue;
      const int d0 = node_degree(p.node[0]), d1 = node_degree(p.node[1]);
      const bool spur_path = (d0 == 1 && d1 >= 3) || (d1 == 1 && d0 >= 3);
      // Wide or thin parts are not the rope (tape of its colour, a cable of another gauge).
      const double length = raw_length(p);
      const double ratio = raw_width(p) / graph.width;
      // A dead end of another width is dropped however short: the arm of a bar across the rope.
      const bool other_width = (length > 3.0 * graph.width || spur_path) && (ratio > 1.6 || ratio < 0.55);
      if ((spur_path && length < spur) || other_width) {
        p.alive = false;
        changed = true;
      }
    }
    // Merge the two paths at every node of degree 2 (not a loop onto itself).
    for (int node = 0; node < static_cast<int>(node_pixels.size()); ++node) {
      std::vector<std::pair<int, int>> at;  // (path, which end)
      for (int i = 0; i < static_cast<int>(paths.size()); ++i) {
        const RawPath& p = paths[static_cast<std::size_t>(i)];
        if (!p.alive) continue;
        for (int e = 0; e < 2; ++e)
          if (p.node[e] == node) at.emplace_back(i, e);
      }
      if (at.size() != 2 || at[0].first == at[1].first) continue;
      RawPath& a = paths[static_cast<std::size_t>(at[0].first)];
      RawPath& b = paths[static_cast<std::size_t>(at[1].first)];
      if (at[0].second == 0) {
        std::reverse(a.pixels.begin(), a.pixels.end());
        std::swap(a.node[0], a.node[1]);
      }
      if (at[1].second == 1) {
        std::reverse(b.pixels.begin(), b.pixels.end());
        std::swap(b.node[0], b.node[1]);
      }
      a.pixels.insert(a.pixels.end(), b.pixels.begin() + 1, b.pixels.end());
      a.node[1] = b.node[1];
      b.alive = false;
      changed = true;
    }
  }

  // Crossing groups: junctions joined by a short path or close together are one place where
  // strands meet; the short paths inside are dropped.
  std::vector<int> junction_nodes;
  for (int node = 0; node < static_cast<int>(node_pixels.size()); ++node)
    if (node_degree(node) >= 3) junction_nodes.push_back(node);
  const auto centre = [&](int node) {
    cv::Point2d c(0, 0);
    for (const cv::Point& q : node_pixels[static_cast<std::size_t>(node)]) c += cv::Point2d(q);
    return c / static_cast<double>(node_pixels[static_cast<std::size_t>(node)].size());
  };
  DisjointSets groups(node_pixels.size());
  const double internal = 2.5 * graph.width;
  for (std::size_t i = 0; i < junction_nodes.size(); ++i)
    for (std::size_t j = i + 1; j < junction_nodes.size(); ++j)
      if (cv::norm(centre(junction_nodes[i]) - centre(junction_nodes[j])) < 1.5 * graph.width)
        groups.unite(junction_nodes[i], junction_nodes[j]);
  // A shallow crossing thins into two junctions of 3 far apart, joined by the strands' common part.
  const auto internal_length = [&](const RawPath& p) {
    return node_degree(p.node[0]) == 3 && node_degree(p.node[1]) == 3 ? 5.0 * graph.width : internal;
  };
  for (RawPath& p : paths) {
    if (!p.alive || p.node[0] == p.node[1]) continue;
    if (node_degree(p.node[0]) >= 3 && node_degree(p.node[1]) >= 3 && raw_length(p) < internal_length(p))
      groups.unite(p.node[0], p.node[1]);
  }
  std::vector<int> group_index(node_pixels.size(), -1);
  std::vector<std::vector<int>> group_members;
  for (int node : junction_nodes) {
    const int root = groups.find(node);
    if (group_index[static_cast<std::size_t>(root)] < 0) {
      group_index[static_cast<std::size_t>(root)] = static_cast<int>(group_members.size());
      group_members.emplace_back();
    }
    group_members[static_cast<std::size_t>(group_index[static_cast<std::size_t>(root)])].push_back(node);
  }
  // Fixed before the paths inside a group are dropped (which lowers the members' degrees).
  std::vector<int> node_group(node_pixels.size(), -1);
  for (int node : junction_nodes)
    node_group[static_cast<std::size_t>(node)] = group_index[static_cast<std::size_t>(groups.find(node))];
  const auto group_of = [&](int node) {
    return node_group[static_cast<std::size_t>(node)];
  };
  for (RawPath& p : paths) {
    if (p.alive && group_of(p.node[0]) >= 0 && group_of(p.node[0]) == group_of(p.node[1]) &&
        raw_length(p) < internal_length(p))
      p.alive = false;
  }
  for (const auto& members : group_members) {
    Eigen::Vector2d c = Eigen::Vector2d::Zero();
    for (int node : members) c += Eigen::Vector2d(centre(node).x, centre(node).y);
    graph.junctions.emplace_back(c / static_cast<double>(members.size()) + Eigen::Vector2d(roi.x, roi.y));
  }

  // The graph's paths in image pixels, each end cut back from its crossing group (the skeleton
  // bends towards a junction within about a rope width of it).
  const double trim = 1.0 * graph.width;
  graph.skeleton = cv::Mat::zeros(mask.size(), CV_8U);
  std::vector<int> end_group;
  for (const RawPath& raw : paths) {
    if (!raw.alive) continue;
    std::vector<cv::Point> pixels = raw.pixels;
    int group[2] = {group_of(raw.node[0]), group_of(raw.node[1])};
    const auto near_group = [&](const cv::Point& q, int g) {
      for (int node : group_members[static_cast<std::size_t>(g)])
        if (cv::norm(cv::Point2d(q) - centre(node)) < trim) return true;
      return false;
    };
    std::size_t first = 0, last = pixels.size();
    if (group[0] >= 0)
      while (first + 1 < last && near_group(pixels[first], group[0])) ++first;
    if (group[1] >= 0)
      while (last > first + 1 && near_group(pixels[last - 1], group[1])) --last;
    if (last - first < 2) continue;
    Path path;
    for (std::size_t i = first; i < last; ++i) {
      path.pixels.emplace_back(pixels[i].x + roi.x, pixels[i].y + roi.y);
      graph.skeleton.at<std::uint8_t>(pixels[i].y + roi.y, pixels[i].x + roi.x) = 255;
    }
    path.width = raw_width(raw);
    const int index = static_cast<int>(graph.paths.size());
    for (int e = 0; e < 2; ++e) {
      PathEnd end;
      end.path = index;
      end.back = e == 1;
      const std::vector<Eigen::Vector2d>& p = path.pixels;
      end.position = end.back ? p.back() : p.front();
      // Direction over about 2.5 rope widths of the path (or all of it).
      Eigen::Vector2d inner = end.position;
      double s = 0.0;
      for (std::size_t k = 1; k < p.size() && s < 2.5 * graph.width; ++k) {
        const std::size_t i = end.back ? p.size() - 1 - k : k;
        const std::size_t j = end.back ? i + 1 : i - 1;
        s += (p[i] - p[j]).norm();
        inner = p[i];
      }
      const Eigen::Vector2d out = end.position - inner;
      end.direction = out.norm() > 0.0 ? Eigen::Vector2d(out / out.norm()) : Eigen::Vector2d(1.0, 0.0);
      end.junction = group[e];
      const cv::Point local_pixel(static_cast<int>(end.position.x()) - roi.x,
                                  static_cast<int>(end.position.y()) - roi.y);
      end.radius = static_cast<double>(dt.at<float>(local_pixel));
      // The skeleton of a rope cut by the frame's edge stops about a half width short of it.
      const double margin = end.radius + 3.0;
      end.at_border = end.position.x() < margin || end.position.y() < margin ||
                      end.position.x() > mask.cols - 1.0 - margin ||
                      end.position.y() > mask.rows - 1.0 - margin;
      for (int dv = -3; dv <= 3 && !end.at_blob; ++dv)
        for (int du = -3; du <= 3; ++du) {
          const cv::Point q = local_pixel + cv::Point(du, dv);
          if (q.x >= 0 && q.y >= 0 && q.x < blob.cols && q.y < blob.rows && blob.at<std::uint8_t>(q) != 0)
            end.at_blob = true;
        }
      graph.ends.push_back(end);
    }
    graph.paths.push_back(std::move(path));
  }

  // Crossings: the ends meeting at a group paired so that strands bend least through it (as
  // mBEST does); an odd one out stays free (a rope end lying against the other strand).
  const auto bend = [&](int a, int b) {
    const PathEnd& ea = graph.ends[static_cast<std::size_t>(a)];
    const PathEnd& eb = graph.ends[static_cast<std::size_t>(b)];
    // An open rope never closes a loop on itself: a path's two ends are never a pair.
    if (ea.path == eb.path) return 1e6;
    Eigen::Vector2d gap = eb.position - ea.position;
    const double d = gap.norm();
    gap = d > 1e-9 ? Eigen::Vector2d(gap / d) : ea.direction;
    const double t1 = std::acos(std::clamp(ea.direction.dot(gap), -1.0, 1.0));
    const double t2 = std::acos(std::clamp(-eb.direction.dot(gap), -1.0, 1.0));
    return t1 * t1 + t2 * t2;
  };
  for (int g = 0; g < static_cast<int>(group_members.size()); ++g) {
    std::vector<int> at;
    for (int e = 0; e < static_cast<int>(graph.ends.size()); ++e)
      if (graph.ends[static_cast<std::size_t>(e)].junction == g) at.push_back(e);
    // The pairing of least total bending, by exhaustive search (groups hold a handful of ends);
    // with an odd count, each end in turn is the one left free.
    std::vector<std::pair<int, int>> best;
    double best_cost = std::numeric_limits<double>::infinity();
    std::vector<std::pair<int, int>> current;
    const auto match = [&](auto&& self, const std::vector<int>& rest, double cost) -> void {
      if (cost >= best_cost) return;
      if (rest.size() < 2) {
        best_cost = cost;
        best = current;
        return;
      }
      for (std::size_t j = 1; j < rest.size(); ++j) {
        std::vector<int> others;
        for (std::size_t k = 1; k < rest.size(); ++k)
          if (k != j) others.push_back(rest[k]);
        current.emplace_back(rest[0], rest[j]);
        self(self, others, cost + bend(rest[0], rest[j]));
        current.pop_back();
      }
    };
    if (at.size() >= 2 && at.size() <= 9) {
      if (at.size() % 2 == 0) {
        match(match, at, 0.0);
      } else {
        for (std::size_t out = 0; out < at.size(); ++out) {
          std::vector<int> rest;
          for (std::size_t k = 0; k < at.size(); ++k)
            if (k != out) rest.push_back(at[k]);
          match(match, rest, 0.0);
        }
      }
    }
    for (const auto& [a, b] : best) graph.crossing_links.emplace_back(a, b);
    if (best.size() >= 2) graph.crossings += static_cast<int>(best.size()) - 1;
  }
  return graph;
}

}  // namespace dloplan::perception::detail
