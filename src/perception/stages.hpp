#pragma once

// Internal: the stages of observe() (docs/perception.md), each on OpenCV images in pixels.

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "dloplan/perception/camera.hpp"

namespace dloplan::perception::detail {

// Disjoint sets of 0..n-1 (union–find with path halving): paths joined into chains, junctions
// into crossings.
class DisjointSets {
 public:
  explicit DisjointSets(std::size_t n) : parent_(n) {
    for (std::size_t i = 0; i < n; ++i) parent_[i] = static_cast<int>(i);
  }
  int find(int i) {
    while (at(i) != i) i = at(i) = at(at(i));
    return i;
  }
  // False when a and b were in one set already.
  bool unite(int a, int b) {
    a = find(a);
    b = find(b);
    if (a == b) return false;
    at(a) = b;
    return true;
  }

 private:
  int& at(int i) { return parent_[static_cast<std::size_t>(i)]; }
  std::vector<int> parent_;
};

// Stage 1: the rope's pixels (255) in a BGR frame, by the camera's colour range or, without one,
// against a background estimate of the table; with depth, only pixels above the table plane.
struct Segmentation {
  cv::Mat mask;                // CV_8U, 255 = rope
  double matched_share = 0.0;  // of the frame's pixels, before the clean-up
  std::string source;          // the fields that decided it, for messages
};
Segmentation segmentRope(const Camera& camera, const cv::Mat& bgr, const cv::Mat* depth);
// Without a colour given, the second look: the rope's colour read off its first centreline
// (`samples`, pixels, seen along it, the rope `width` px wide), and `mask` kept where the frame has
// that colour. What differs from the table but not in the rope's colour (a gripper over it, a box
// beside it) drops out.
cv::Mat keepRopeColour(const cv::Mat& bgr, const cv::Mat& mask, const std::vector<Eigen::Vector2d>& samples,
                       double width);

// Stage 2 and 3: the skeleton as a graph of pixel paths between ends and junctions, spurs pruned
// by the rope's width, crossings resolved by least bending, wide or blob-like parts removed.
struct Path {
  std::vector<Eigen::Vector2d> pixels;  // ordered
  double width = 0.0;                   // px, twice the median distance to the mask's edge
};
// One end of a path: where it is, which way the path leaves it (outwards), and what is there.
struct PathEnd {
  int path = -1;
  bool back = false;  // the path's last pixel (else its first)
  Eigen::Vector2d position;
  Eigen::Vector2d direction;  // unit, pointing out of the path
  int junction = -1;          // the crossing group it was cut at, -1: a free end
  bool at_border = false;     // within a few pixels of the frame's edge
  bool at_blob = false;       // where something wide (a gripper, a hand) was cut away
  double radius = 0.0;        // distance to the mask's edge there (px)
};
struct SkeletonGraph {
  std::vector<Path> paths;
  std::vector<PathEnd> ends;               // 2 per path: ends[2p] front, ends[2p + 1] back
  std::vector<Eigen::Vector2d> junctions;  // crossing group centres (px)
  // Pairs of ends joined through a crossing group (least bending).
  std::vector<std::pair<int, int>> crossing_links;
  int crossings = 0;
  double width = 0.0;  // px, the rope's
  cv::Mat skeleton;    // CV_8U after pruning (for the overlay)
};
SkeletonGraph buildSkeletonGraph(const cv::Mat& mask);

// Stage 4: the rope as one ordered pixel polyline: paths joined through their crossings, then
// across gaps by distance and direction; the chain whose length fits the rope. `previous_pixels`
// (the previous observation in this image) fills a hidden end and shapes long bridges.
struct OrderedRope {
  std::vector<Eigen::Vector2d> pixels;
  std::vector<std::pair<std::size_t, std::size_t>> bridged;  // index ranges [a, b] that were hidden
  std::vector<std::pair<Eigen::Vector2d, Eigen::Vector2d>> bridges;
  bool touches_border = false;
};
// Throws InputError when no chain is the rope, or two fit equally.
OrderedRope orderRope(const SkeletonGraph& graph, const Camera& camera, std::optional<double> rope_length,
                      const std::vector<Eigen::Vector2d>* previous_pixels);

}  // namespace dloplan::perception::detail
