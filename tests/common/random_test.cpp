#include "dloplan/common/random.hpp"

#include <gtest/gtest.h>

#include <cmath>

namespace dloplan {
namespace {

// Random123's published known-answer vectors for Philox4x32-10.
TEST(Random, PhiloxKnownAnswers) {
  using Block = std::array<std::uint32_t, 4>;
  EXPECT_EQ(philox4x32({0, 0, 0, 0}, {0, 0}), (Block{0x6627e8d5, 0xe169c58d, 0xbc57ac4c, 0x9b00dbd8}));
  EXPECT_EQ(philox4x32({0xffffffff, 0xffffffff, 0xffffffff, 0xffffffff}, {0xffffffff, 0xffffffff}),
            (Block{0x408f276d, 0x41c83b0e, 0xa20bc7c6, 0x6d5451fd}));
  EXPECT_EQ(philox4x32({0x243f6a88, 0x85a308d3, 0x13198a2e, 0x03707344}, {0xa4093822, 0x299f31d0}),
            (Block{0xd16cfe09, 0x94fdcceb, 0x5001e420, 0x24126ea1}));
}

TEST(Random, NormalStreamHasStandardMoments) {
  const NormalStream stream(42, 1, 2, 3);
  constexpr int kDraws = 200000;
  double sum = 0.0;
  double sum_sq = 0.0;
  double sum_4 = 0.0;
  for (std::uint32_t n = 0; n < kDraws; ++n) {
    const double z = stream.normal(n);
    sum += z;
    sum_sq += z * z;
    sum_4 += z * z * z * z;
  }
  // Standard errors: mean 1/sqrt(N) = 2.2e-3, variance sqrt(2/N) = 3.2e-3.
  EXPECT_NEAR(sum / kDraws, 0.0, 0.01);
  EXPECT_NEAR(sum_sq / kDraws, 1.0, 0.015);
  EXPECT_NEAR(sum_4 / kDraws, 3.0, 0.1);
}

TEST(Random, StreamsArePureFunctionsOfTheirNames) {
  const NormalStream a(7, 1, 2);
  const NormalStream same(7, 1, 2);
  const NormalStream other_seed(8, 1, 2);
  const NormalStream other_index(7, 1, 3);
  int differ_seed = 0;
  int differ_index = 0;
  double correlation = 0.0;
  for (std::uint32_t n = 0; n < 1000; ++n) {
    EXPECT_EQ(a.normal(n), same.normal(n));
    differ_seed += a.normal(n) != other_seed.normal(n);
    differ_index += a.normal(n) != other_index.normal(n);
    correlation += a.normal(n) * other_index.normal(n);
  }
  EXPECT_EQ(differ_seed, 1000);
  EXPECT_EQ(differ_index, 1000);
  EXPECT_LT(std::abs(correlation / 1000), 0.1);
  const double u = a.uniform(5);
  EXPECT_GT(u, 0.0);
  EXPECT_LT(u, 1.0);
}

}  // namespace
}  // namespace dloplan
