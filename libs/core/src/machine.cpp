#include "runout/core/machine.hpp"

#include <unistd.h>

namespace runout::core {

double physical_memory_bytes() {
  const double pages = static_cast<double>(sysconf(_SC_PHYS_PAGES)), page = static_cast<double>(sysconf(_SC_PAGE_SIZE));
  return pages > 0 && page > 0 ? pages * page : 0.0;
}

}  // namespace runout::core
