#include "common/threads.hpp"

#include <omp.h>

namespace dloplan {

int resolveThreads(int requested) {
  return requested > 0 ? requested : omp_get_max_threads();
}

}  // namespace dloplan
