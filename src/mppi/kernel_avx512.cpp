// The rollout kernel with 512-bit vectors (CMakeLists.txt compiles this file for x86-64-v4);
// BatchRollout calls it only on a CPU that has AVX-512.
#include "mppi/rollout_kernel.hpp"

namespace dloplan::kernel::avx512 {
#define DLOPLAN_KERNEL_WIDTH 16
#include "rollout_kernel.inc"
#undef DLOPLAN_KERNEL_WIDTH
}  // namespace dloplan::kernel::avx512
