#include "dloplan/common/random.hpp"

#include <cmath>
#include <numbers>

namespace dloplan {

namespace {
constexpr std::uint32_t kMul0 = 0xD2511F53U;
constexpr std::uint32_t kMul1 = 0xCD9E8D57U;
constexpr std::uint32_t kWeyl0 = 0x9E3779B9U;
constexpr std::uint32_t kWeyl1 = 0xBB67AE85U;

void mulhilo(std::uint32_t a, std::uint32_t b, std::uint32_t& hi, std::uint32_t& lo) {
  const std::uint64_t product = static_cast<std::uint64_t>(a) * b;
  hi = static_cast<std::uint32_t>(product >> 32U);
  lo = static_cast<std::uint32_t>(product);
}

// Uniform in (0, 1) from 53 random bits; never 0, so log() is finite.
double toOpenUnit(std::uint32_t hi, std::uint32_t lo) {
  const std::uint64_t bits = (static_cast<std::uint64_t>(hi) << 21U) ^ (lo >> 11U);
  return (static_cast<double>(bits & ((1ULL << 53U) - 1U)) + 0.5) * 0x1.0p-53;
}
}  // namespace

std::array<std::uint32_t, 4> philox4x32(std::array<std::uint32_t, 4> c, std::array<std::uint32_t, 2> k) {
  for (int round = 0; round < 10; ++round) {
    std::uint32_t hi0 = 0;
    std::uint32_t lo0 = 0;
    std::uint32_t hi1 = 0;
    std::uint32_t lo1 = 0;
    mulhilo(kMul0, c[0], hi0, lo0);
    mulhilo(kMul1, c[2], hi1, lo1);
    c = {hi1 ^ c[1] ^ k[0], lo1, hi0 ^ c[3] ^ k[1], lo0};
    k[0] += kWeyl0;
    k[1] += kWeyl1;
  }
  return c;
}

NormalStream::NormalStream(std::uint64_t seed, std::uint32_t a, std::uint32_t b, std::uint32_t c)
    : key_{static_cast<std::uint32_t>(seed), static_cast<std::uint32_t>(seed >> 32U)}, a_(a), b_(b), c_(c) {}

double NormalStream::normal(std::uint32_t n) const {
  const auto r = philox4x32({n / 2U, a_, b_, c_}, key_);
  const double u1 = toOpenUnit(r[0], r[1]);
  const double u2 = toOpenUnit(r[2], r[3]);
  const double radius = std::sqrt(-2.0 * std::log(u1));
  const double angle = 2.0 * std::numbers::pi * u2;
  return (n % 2U == 0U) ? radius * std::cos(angle) : radius * std::sin(angle);
}

double NormalStream::uniform(std::uint32_t n) const {
  const auto r = philox4x32({n, a_, b_, c_ ^ 0x80000000U}, key_);
  return toOpenUnit(r[0], r[1]);
}

}  // namespace dloplan
