#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>

#include "common/distributed.hpp"
#include "planner/distributed_search.hpp"

namespace dloplan::detail {
namespace {

// The split over processes covers every item once, in contiguous blocks that differ by at
// most one item, also with more processes than items.
TEST(Distributed, SharesCoverEveryItemOnceAndAreBalanced) {
  for (int count : {0, 1, 2, 7, 8, 64}) {
    for (int size : {1, 2, 3, 8, 64}) {
      int next = 0;
      for (int rank = 0; rank < size; ++rank) {
        const Share share = shareOf(count, rank, size);
        EXPECT_EQ(share.begin, next);
        EXPECT_GE(share.end, share.begin);
        EXPECT_LE(share.end - share.begin, count / size + 1);
        EXPECT_GE(share.end - share.begin, count / size);
        next = share.end;
      }
      EXPECT_EQ(next, count);
    }
  }
}

TEST(Distributed, SequencesGoRoundRobinOverTheProcesses) {
  const std::vector<int> alive = {0, 3, 4, 9, 10};
  EXPECT_EQ(sequencesOf(alive, 0, 2), (std::vector<int>{0, 4, 10}));
  EXPECT_EQ(sequencesOf(alive, 1, 2), (std::vector<int>{3, 9}));
  EXPECT_EQ(sequencesOf(alive, 4, 8), (std::vector<int>{10}));
  EXPECT_TRUE(sequencesOf(alive, 5, 8).empty());
  EXPECT_EQ(sequencesOf(alive, 0, 1), alive);
}

// Messages carry the bits: -0, NaN payloads and subnormals survive, so that a result computed
// on another process is the one this process would have computed.
TEST(Distributed, MessagesAreBitExact) {
  Eigen::VectorXd v(4);
  v << -0.0, std::numeric_limits<double>::denorm_min(), std::nan("7"), 1.0 / 3.0;
  const std::vector<double> list = {1e300, -2.5};
  ByteWriter out;
  out.put(v);
  out.put(list);
  out.put(42LL);
  out.put(true);
  ByteReader in(out.bytes());
  Eigen::VectorXd v2;
  std::vector<double> list2;
  long long n = 0;
  bool flag = false;
  in.get(v2);
  in.get(list2);
  in.get(n);
  in.get(flag);
  EXPECT_TRUE(in.done());
  ASSERT_EQ(v2.size(), v.size());
  EXPECT_EQ(std::memcmp(v.data(), v2.data(), sizeof(double) * 4), 0);
  EXPECT_EQ(list2, list);
  EXPECT_EQ(n, 42);
  EXPECT_TRUE(flag);
}

// Alone (no group, or a group of one), sharing is a no-op and every decision is this
// process's own.
TEST(Distributed, AloneEverythingStaysLocal) {
  const auto group = ProcessGroup::single();
  EXPECT_FALSE(group->distributed());
  for (const ProcessGroup* alone :
       {static_cast<const ProcessGroup*>(nullptr), static_cast<const ProcessGroup*>(group.get())}) {
    const Share share = localShare(5, alone);
    EXPECT_EQ(share.begin, 0);
    EXPECT_EQ(share.end, 5);
    EXPECT_EQ(agree(3, alone), 3);
    std::vector<int> items = {1, 2, 3};
    shareResults(
        alone, items, share, [](ByteWriter&, int) { FAIL(); }, [](ByteReader&, int&) { FAIL(); });
    EXPECT_EQ(items, (std::vector<int>{1, 2, 3}));
  }
  // One process's exchange gives back its own results.
  CoarseResult r;
  r.sequence = 2;
  r.state.mean = Eigen::VectorXd::Constant(3, 0.5);
  r.state.best = Eigen::VectorXd::Constant(3, -1.0);
  r.state.best_cost = 7.0;
  r.summary.best_cost = {9.0, 7.0};
  r.summary.samples = 64;
  const std::vector<CoarseResult> back = exchangeCoarseResults(*group, {r});
  ASSERT_EQ(back.size(), 1U);
  EXPECT_EQ(back[0].sequence, 2);
  EXPECT_EQ(back[0].state.best, r.state.best);
  EXPECT_EQ(back[0].summary.best_cost, r.summary.best_cost);
  EXPECT_EQ(back[0].summary.samples, 64);
}

}  // namespace
}  // namespace dloplan::detail
