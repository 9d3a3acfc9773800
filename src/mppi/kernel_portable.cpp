// The rollout kernel for the project's baseline instruction set (DLOPLAN_ARCH).
#include "mppi/rollout_kernel.hpp"

namespace dloplan::kernel::portable {
#define DLOPLAN_KERNEL_WIDTH 8
#include "rollout_kernel.inc"
#undef DLOPLAN_KERNEL_WIDTH
}  // namespace dloplan::kernel::portable
