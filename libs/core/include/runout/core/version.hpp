#pragma once
/// \file
/// Version and commit of this build, generated at configure time (cmake/version.cmake).

#include <string>

namespace runout {

/// Semantic version of the project, e.g. "0.1.0".
const char* version();
/// Short git SHA of the source tree the build was configured from, or "unknown".
const char* git_sha();
/// "runout 0.1.0 (abcdef123456)": what `--version` prints and every summary records.
std::string version_line();

}  // namespace runout
