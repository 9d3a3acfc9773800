#include "planner/beam_search.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <map>
#include <numeric>
#include <utility>

#include "dloplan/common/error.hpp"

namespace dloplan::detail {

namespace {

// The first `steps` steps of a sequence as one comparable key (the points of each step, then
// -1).
std::vector<int> prefixKey(const GraspSequence& sequence, int steps) {
  std::vector<int> key;
  for (int k = 0; k < steps; ++k) {
    const GraspStep& step = sequence[static_cast<std::size_t>(k)];
    key.insert(key.end(), step.points.begin(), step.points.end());
    key.push_back(-1);
  }
  return key;
}

}  // namespace

PrefixBeam::PrefixBeam(const std::vector<GraspSequence>& sequences, int width)
    : sequences_(sequences), width_(std::max(1, width)) {
  DLOPLAN_ASSERT(!sequences.empty(), "a beam search needs sequences");
  length_ = static_cast<int>(sequences.front().size());
  for (std::size_t s = 0; s < sequences.size(); ++s) {
    if (static_cast<int>(sequences[s].size()) != length_) {
      throw InputError("grasps.search",
                       fmt::format("the beam search needs sequences of one length: sequence {} has {} steps, "
                                   "sequence 1 has {}",
                                   s + 1, sequences[s].size(), length_));
    }
  }
  alive_.resize(sequences.size());
  std::iota(alive_.begin(), alive_.end(), 0);
  group_.assign(sequences.size(), -1);
  last_group_.assign(sequences.size(), -1);
  largest_final_ = static_cast<int>(sequences.size());
  if (length_ < 2) return;  // no prefixes: the final stage is the whole search
  // Stages never shrink below what they keep, and the distinct prefixes grow with their
  // length, so some stage prunes exactly when the longest prefixes outnumber the width.
  std::map<std::vector<int>, int> longest;  // extensions of each (length − 1)-step prefix
  for (const GraspSequence& sequence : sequences) ++longest[prefixKey(sequence, length_ - 1)];
  prunes_ = longest.size() > static_cast<std::size_t>(width_);
  std::vector<int> extensions;
  for (const auto& [key, n] : longest) extensions.push_back(n);
  std::sort(extensions.begin(), extensions.end(), std::greater<>());
  extensions.resize(std::min(extensions.size(), static_cast<std::size_t>(width_)));
  largest_final_ =
      prunes_ ? std::accumulate(extensions.begin(), extensions.end(), 0) : static_cast<int>(sequences.size());
  group();
}

void PrefixBeam::group() {
  prefixes_.clear();
  std::map<std::vector<int>, int> index;
  for (const int s : alive_) {
    const auto [it, added] = index.try_emplace(prefixKey(sequences_[static_cast<std::size_t>(s)], stage_),
                                               static_cast<int>(prefixes_.size()));
    if (added) prefixes_.push_back({s, stage_ > 1 ? last_group_[static_cast<std::size_t>(s)] : -1});
    group_[static_cast<std::size_t>(s)] = it->second;
  }
}

GraspSequence PrefixBeam::steps(int i) const {
  const GraspSequence& first =
      sequences_[static_cast<std::size_t>(prefixes_.at(static_cast<std::size_t>(i)).first)];
  const int steps = std::min(stage_, length_ - 1);
  return {first.begin(), first.begin() + steps};
}

std::vector<int> PrefixBeam::keep(std::span<const double> costs) {
  DLOPLAN_ASSERT(!done(), "every stage of the beam search is done");
  DLOPLAN_ASSERT(costs.size() == prefixes_.size(), "one cost per prefix");
  std::vector<int> order(prefixes_.size());
  std::iota(order.begin(), order.end(), 0);
  // NaN after everything, +inf included.
  const auto rank = [&](int i) {
    const double c = costs[static_cast<std::size_t>(i)];
    return std::pair<bool, double>(std::isnan(c), std::isnan(c) ? 0.0 : c);
  };
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return rank(a) < rank(b); });
  order.resize(std::min(order.size(), static_cast<std::size_t>(width_)));
  std::sort(order.begin(), order.end());
  std::vector<char> kept(prefixes_.size(), 0);
  for (const int i : order) kept[static_cast<std::size_t>(i)] = 1;
  std::erase_if(alive_, [&](int s) {
    return kept[static_cast<std::size_t>(group_[static_cast<std::size_t>(s)])] == 0;
  });
  searched_ += static_cast<int>(prefixes_.size());
  ++stage_;
  if (!done()) {
    last_group_ = group_;
    group();
  }
  return order;
}

}  // namespace dloplan::detail
