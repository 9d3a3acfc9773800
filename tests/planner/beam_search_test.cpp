#include "planner/beam_search.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <vector>

#include "dloplan/common/error.hpp"

namespace dloplan::detail {
namespace {

// All points^length single-gripper sequences in odometer order, last step fastest (the task
// reader's order).
std::vector<GraspSequence> allSequences(const std::vector<int>& points, int length) {
  std::vector<GraspSequence> out;
  std::vector<std::size_t> digits(static_cast<std::size_t>(length), 0);
  std::size_t count = 1;
  for (int k = 0; k < length; ++k) count *= points.size();
  for (std::size_t i = 0; i < count; ++i) {
    GraspSequence sequence;
    for (const std::size_t d : digits) sequence.push_back(GraspStep{{points[d]}});
    out.push_back(std::move(sequence));
    for (std::size_t k = digits.size(); k-- > 0;) {
      if (++digits[k] < points.size()) break;
      digits[k] = 0;
    }
  }
  return out;
}

GraspSequence steps(std::initializer_list<int> points) {
  GraspSequence out;
  for (const int p : points) out.push_back(GraspStep{{p}});
  return out;
}

// Issue 16, bigger grasp spaces: 3 points over 3 steps, a beam of 2. Stage 1 has the 3 one-step
// prefixes; 2 survive; stage 2 has their 6 extensions; 2 survive; the final stage has the 6
// full sequences extending those.
TEST(PrefixBeam, KeepsTheLowestPrefixesAndExtendsOnlyThem) {
  const std::vector<GraspSequence> sequences = allSequences({0, 6, 12}, 3);
  PrefixBeam beam(sequences, 2);
  EXPECT_EQ(beam.length(), 3);
  EXPECT_TRUE(beam.prunes());
  EXPECT_EQ(beam.largestFinalStage(), 6);
  EXPECT_EQ(beam.stage(), 1);
  ASSERT_EQ(beam.prefixes().size(), 3U);
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(beam.prefixes()[static_cast<std::size_t>(i)].first, 9 * i);
    EXPECT_EQ(beam.prefixes()[static_cast<std::size_t>(i)].parent, -1);
  }
  EXPECT_EQ(beam.steps(1), steps({6}));
  EXPECT_EQ(beam.sequences().size(), 27U);

  EXPECT_EQ(beam.keep(std::vector<double>{3.0, 1.0, 2.0}), (std::vector<int>{1, 2}));
  EXPECT_EQ(beam.stage(), 2);
  EXPECT_FALSE(beam.done());
  EXPECT_EQ(beam.sequences().size(), 18U);  // those starting with [6] or [12]
  EXPECT_EQ(beam.sequences().front(), 9);
  ASSERT_EQ(beam.prefixes().size(), 6U);
  const int firsts[] = {9, 12, 15, 18, 21, 24};
  const int parents[] = {1, 1, 1, 2, 2, 2};
  for (std::size_t i = 0; i < 6; ++i) {
    EXPECT_EQ(beam.prefixes()[i].first, firsts[i]) << i;
    EXPECT_EQ(beam.prefixes()[i].parent, parents[i]) << i;
  }
  EXPECT_EQ(beam.steps(4), steps({12, 6}));
  EXPECT_EQ(beam.prefixOf(13), 1);

  // Ties go to the earlier prefix: [6, 12] (0) and [6, 6] (4, before [12, 0]'s 4).
  EXPECT_EQ(beam.keep(std::vector<double>{5.0, 4.0, 0.0, 4.0, 9.0, 9.0}), (std::vector<int>{1, 2}));
  EXPECT_TRUE(beam.done());
  EXPECT_EQ(beam.stage(), 3);
  EXPECT_EQ(beam.sequences(), (std::vector<int>{12, 13, 14, 15, 16, 17}));
  for (const int s : {12, 13, 14}) EXPECT_EQ(beam.prefixOf(s), 1);  // [6, 6] in stage 2's list
  for (const int s : {15, 16, 17}) EXPECT_EQ(beam.prefixOf(s), 2);  // [6, 12]
  EXPECT_EQ(beam.prefixesSearched(), 9);
}

TEST(PrefixBeam, DivergedPrefixesRankLast) {
  PrefixBeam beam(allSequences({0, 6, 12}, 2), 2);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  EXPECT_EQ(beam.keep(std::vector<double>{nan, inf, 7.0}), (std::vector<int>{1, 2}));
  EXPECT_EQ(beam.sequences(), (std::vector<int>{3, 4, 5, 6, 7, 8}));
}

// 7 points over 4 steps (2401 sequences), a beam of 4: 7 + 28 + 28 prefixes and 28 full
// sequences, whatever the costs.
TEST(PrefixBeam, SevenPointsOverFourStepsSearchSixtyThreePrefixesAndTwentyEightSequences) {
  const std::vector<GraspSequence> sequences = allSequences({0, 3, 6, 9, 12, 15, 18}, 4);
  ASSERT_EQ(sequences.size(), 2401U);
  PrefixBeam beam(sequences, 4);
  EXPECT_EQ(beam.largestFinalStage(), 28);
  std::vector<std::size_t> stage_sizes;
  while (!beam.done()) {
    stage_sizes.push_back(beam.prefixes().size());
    std::vector<double> costs;
    // Costs that favour the later prefixes, so that the survivors are not simply the first.
    for (std::size_t i = 0; i < beam.prefixes().size(); ++i) costs.push_back(-static_cast<double>(i % 5));
    (void)beam.keep(costs);
  }
  EXPECT_EQ(stage_sizes, (std::vector<std::size_t>{7, 28, 28}));
  EXPECT_EQ(beam.sequences().size(), 28U);
  EXPECT_EQ(beam.prefixesSearched(), 63);
  // Every survivor's sequence extends its prefix: 4 prefixes of 3 steps, 7 sequences each.
  std::vector<int> per_prefix(28, 0);
  for (const int s : beam.sequences()) ++per_prefix[static_cast<std::size_t>(beam.prefixOf(s))];
  int used = 0;
  for (const int n : per_prefix) {
    if (n == 0) continue;
    EXPECT_EQ(n, 7);
    ++used;
  }
  EXPECT_EQ(used, 4);
}

// A beam as wide as the longest prefixes are many never prunes: the beam search is then the
// exhaustive one (the planner runs that).
TEST(PrefixBeam, AWideBeamPrunesNothing) {
  const std::vector<GraspSequence> sequences = allSequences({0, 6, 12}, 3);
  EXPECT_FALSE(PrefixBeam(sequences, 9).prunes());
  EXPECT_EQ(PrefixBeam(sequences, 9).largestFinalStage(), 27);
  EXPECT_TRUE(PrefixBeam(sequences, 8).prunes());
  EXPECT_FALSE(PrefixBeam(allSequences({0, 6, 12}, 1), 1).prunes());
  EXPECT_TRUE(PrefixBeam(allSequences({0, 6, 12}, 1), 1).done());
}

// Bimanual steps are steps like any other: [[0, 6], …] and [[0], …] are different prefixes.
TEST(PrefixBeam, PrefixesCompareWholeSteps) {
  const std::vector<GraspSequence> sequences = {{GraspStep{{0, 6}}, GraspStep{{12}}},
                                                {GraspStep{{0}}, GraspStep{{12}}},
                                                {GraspStep{{0, 6}}, GraspStep{{18}}}};
  PrefixBeam beam(sequences, 1);
  ASSERT_EQ(beam.prefixes().size(), 2U);
  EXPECT_EQ(beam.prefixes()[0].first, 0);
  EXPECT_EQ(beam.prefixes()[1].first, 1);
  (void)beam.keep(std::vector<double>{1.0, 2.0});
  EXPECT_EQ(beam.sequences(), (std::vector<int>{0, 2}));
}

TEST(PrefixBeam, SequencesOfDifferentLengthsAreRefusedNamingTheSearch) {
  const std::vector<GraspSequence> sequences = {steps({0, 6}), steps({6})};
  try {
    PrefixBeam beam(sequences, 2);
    ADD_FAILURE() << "no InputError";
  } catch (const InputError& e) {
    EXPECT_EQ(e.field(), "grasps.search");
  }
}

}  // namespace
}  // namespace dloplan::detail
