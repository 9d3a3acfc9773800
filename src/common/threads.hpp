#pragma once

namespace dloplan {

// Number of threads to use: `requested` if positive, else OpenMP's default.
int resolveThreads(int requested);

}  // namespace dloplan
