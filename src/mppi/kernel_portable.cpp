// The rollout kernel for the project's baseline instruction set (DLOPLAN_ARCH).
#include "dloplan/mppi/detail/rollout_kernel.hpp"

namespace dloplan::kernel::portable {
#include "rollout_kernel.inc"
}  // namespace dloplan::kernel::portable
