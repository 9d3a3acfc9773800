#pragma once

#if defined(__SSE2__)
#include <xmmintrin.h>
#endif

namespace dloplan {

// Flushes subnormal float results to zero and reads subnormal inputs as zero (MXCSR's FTZ and
// DAZ bits) on the calling thread for its lifetime, then gives the previous mode back. The
// float32 rollout kernel runs under it: at rest the smooth friction makes velocities decay
// geometrically into the subnormal range, where x86 arithmetic takes a slow path
// (docs/mppi.md). A no-op where the target has no SSE control register.
class ScopedFlushSubnormals {
 public:
  static constexpr unsigned int kFlushToZero = 0x8000U;       // MXCSR.FTZ
  static constexpr unsigned int kDenormalsAreZero = 0x0040U;  // MXCSR.DAZ

#if defined(__SSE2__)
  ScopedFlushSubnormals() : saved_(_mm_getcsr()) {
    _mm_setcsr(saved_ | kFlushToZero | kDenormalsAreZero);
  }
  // Only the control bits are given back: exception flags raised meanwhile stay raised.
  ~ScopedFlushSubnormals() {
    constexpr unsigned int kFlags = 0x3FU;
    _mm_setcsr((saved_ & ~kFlags) | (_mm_getcsr() & kFlags));
  }
#else
  ScopedFlushSubnormals() = default;
  ~ScopedFlushSubnormals() = default;
#endif
  ScopedFlushSubnormals(const ScopedFlushSubnormals&) = delete;
  ScopedFlushSubnormals& operator=(const ScopedFlushSubnormals&) = delete;
  ScopedFlushSubnormals(ScopedFlushSubnormals&&) = delete;
  ScopedFlushSubnormals& operator=(ScopedFlushSubnormals&&) = delete;

 private:
#if defined(__SSE2__)
  unsigned int saved_;
#endif
};

}  // namespace dloplan
