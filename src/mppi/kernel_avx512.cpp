// The rollout kernel with 512-bit vectors (CMakeLists.txt compiles this file for x86-64-v4);
// BatchRollout calls it only on a CPU that has AVX-512.
#include "dloplan/mppi/detail/rollout_kernel.hpp"

namespace dloplan::kernel::avx512 {
#include "rollout_kernel.inc"
}  // namespace dloplan::kernel::avx512
