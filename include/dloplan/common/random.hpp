#pragma once

#include <array>
#include <cstdint>

namespace dloplan {

// Counter-based random numbers: Philox4x32-10 (Salmon et al., SC'11). A draw is a pure
// function of (key, counter), so results do not depend on how work is split over threads.
std::array<std::uint32_t, 4> philox4x32(std::array<std::uint32_t, 4> counter,
                                        std::array<std::uint32_t, 2> key);

// One independent stream of standard normals, named by a seed and up to three stream
// indices (e.g. purpose, system, iteration). Draw n of the stream is normal(n).
class NormalStream {
 public:
  NormalStream(std::uint64_t seed, std::uint32_t a, std::uint32_t b = 0, std::uint32_t c = 0);
  // Draws come in pairs from one Philox block (Box–Muller), so normal(2k) and normal(2k+1)
  // share a block; all draws are independent standard normals.
  [[nodiscard]] double normal(std::uint32_t n) const;
  // Uniform in the open interval (0, 1), 53 bits.
  [[nodiscard]] double uniform(std::uint32_t n) const;

 private:
  std::array<std::uint32_t, 2> key_;
  std::uint32_t a_, b_, c_;
};

}  // namespace dloplan
