#pragma once

// The beam search over grasp-sequence prefixes (docs/mppi.md, "Beam search"): which prefixes
// each stage optimizes, which survive it, and which full sequences the final stage searches.
// Bookkeeping only; the planner runs MPPI on what this hands it.

#include <span>
#include <vector>

#include "dloplan/control/schedule.hpp"

namespace dloplan::detail {

class PrefixBeam {
 public:
  // A prefix of the current stage: its first `length` steps are those of the task's sequence
  // `first` (the first one in task order that starts with it), and it extends prefix `parent`
  // of the stage before (-1 in the first stage).
  struct Prefix {
    int first = 0;
    int parent = -1;
  };

  // `sequences`: the task's, all of one length (InputError naming grasps.search otherwise).
  // Stage k = 1 … length − 1 holds the distinct k-step prefixes of the sequences whose
  // (k − 1)-step prefix survived, in the order of their first sequence; keep() keeps the
  // `width` lowest.
  PrefixBeam(const std::vector<GraspSequence>& sequences, int width);

  // Steps of every sequence.
  [[nodiscard]] int length() const { return length_; }
  // Whether some stage keeps fewer prefixes than it has. When none does, the beam search is the
  // exhaustive search, and the planner runs that.
  [[nodiscard]] bool prunes() const { return prunes_; }
  // Length of the current stage's prefixes (1 … length − 1); length() once every stage is done.
  [[nodiscard]] int stage() const { return stage_; }
  [[nodiscard]] bool done() const { return stage_ >= length_; }
  [[nodiscard]] const std::vector<Prefix>& prefixes() const { return prefixes_; }
  // The steps of the current stage's prefix i.
  [[nodiscard]] GraspSequence steps(int i) const;
  // Keeps the `width` prefixes of lowest cost (ties: the earlier one; NaN ranks last) and moves
  // on to the next stage. `costs` has one per prefix. Returns the kept ones' indices, ascending.
  std::vector<int> keep(std::span<const double> costs);
  // The task's sequences still alive, ascending: at the start every one, once done() those the
  // final stage searches (the extensions of the last stage's survivors).
  [[nodiscard]] const std::vector<int>& sequences() const { return alive_; }
  // For a sequence alive, the index of its prefix in the current stage's list (once done(), in
  // the last stage's list before keep(), which the planner keeps for the warm starts).
  [[nodiscard]] int prefixOf(int sequence) const { return group_[static_cast<std::size_t>(sequence)]; }
  // At most how many full sequences the final stage searches: those extending the `width`
  // (length − 1)-step prefixes with the most extensions (all sequences when nothing prunes).
  [[nodiscard]] int largestFinalStage() const { return largest_final_; }
  // Prefixes searched so far over all stages.
  [[nodiscard]] int prefixesSearched() const { return searched_; }

 private:
  void group();  // the current stage's prefixes from alive_

  const std::vector<GraspSequence>& sequences_;
  int width_ = 1;
  int length_ = 0;
  int stage_ = 1;
  bool prunes_ = false;
  int searched_ = 0;
  int largest_final_ = 0;
  std::vector<int> alive_;
  std::vector<int> group_;       // per task sequence: its prefix in the current stage (-1: dead)
  std::vector<int> last_group_;  // the same one stage before (a prefix's parent)
  std::vector<Prefix> prefixes_;
};

}  // namespace dloplan::detail
