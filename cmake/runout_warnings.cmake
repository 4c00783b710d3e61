# Warnings for the project's own targets only (third-party headers come in as SYSTEM).
add_library(runout_warnings INTERFACE)
target_compile_options(runout_warnings INTERFACE
  $<$<CXX_COMPILER_ID:GNU,Clang>:-Wall -Wextra -Wpedantic -Wshadow -Wnon-virtual-dtor>)
