#include "common/floating_point.hpp"

#include <gtest/gtest.h>

#include <limits>

namespace dloplan {
namespace {

// Through volatile so that the compiler cannot fold the arithmetic at compile time.
float product(float a, float b) {
  volatile float x = a;
  volatile float y = b;
  return x * y;
}

TEST(ScopedFlushSubnormals, FlushesOnlyInsideItsScope) {
#if !defined(__SSE2__)
  GTEST_SKIP() << "no SSE control register on this target: the guard does nothing";
#else
  const float tiny = std::numeric_limits<float>::min();  // smallest normal, 1.2e-38
  const float before = product(tiny, 0.5F);
  {
    const ScopedFlushSubnormals flush;
    EXPECT_EQ(product(tiny, 0.5F), 0.0F);
    EXPECT_EQ(product(tiny, 2.0F), 2.0F * tiny);  // normal results are untouched
  }
  EXPECT_GT(before, 0.0F);  // subnormal, not flushed outside the scope
  EXPECT_LT(before, tiny);
  EXPECT_EQ(product(tiny, 0.5F), before);
#endif
}

#if defined(__SSE2__)
TEST(ScopedFlushSubnormals, GivesBackTheCallersModeAndKeepsRaisedFlags) {
  constexpr unsigned int kFlags = 0x3FU;
  const unsigned int original = _mm_getcsr();
  _mm_setcsr(original & ~kFlags);
  {
    const ScopedFlushSubnormals flush;
    EXPECT_EQ(_mm_getcsr() & (ScopedFlushSubnormals::kFlushToZero | ScopedFlushSubnormals::kDenormalsAreZero),
              ScopedFlushSubnormals::kFlushToZero | ScopedFlushSubnormals::kDenormalsAreZero);
    volatile float zero = 0.0F;
    volatile float inf = 1.0F / zero;  // raises the divide-by-zero flag (bit 2)
    (void)inf;
  }
  const unsigned int after = _mm_getcsr();
  EXPECT_EQ(after & ~kFlags, original & ~kFlags);
  EXPECT_NE(after & 0x4U, 0U);
  _mm_setcsr(original);
}
#endif

}  // namespace
}  // namespace dloplan
