#pragma once
/// \file
/// What the machine offers a run, for the checks that refuse work that cannot fit before any
/// is done (simulate's particles, a raster's cells).

namespace runout::core {

/// This machine's physical memory [bytes]; 0 where the system does not say.
double physical_memory_bytes();

}  // namespace runout::core
