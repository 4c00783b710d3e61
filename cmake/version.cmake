# Bake the version and the git commit into a generated source so every log line and summary
# can say exactly which code produced it.
find_package(Git QUIET)
set(RUNOUT_GIT_SHA "unknown")
if(GIT_FOUND AND EXISTS "${CMAKE_SOURCE_DIR}/.git")
  execute_process(COMMAND ${GIT_EXECUTABLE} rev-parse --short=12 HEAD
                  WORKING_DIRECTORY ${CMAKE_SOURCE_DIR}
                  OUTPUT_VARIABLE RUNOUT_GIT_SHA OUTPUT_STRIP_TRAILING_WHITESPACE
                  ERROR_QUIET RESULT_VARIABLE git_result)
  if(NOT git_result EQUAL 0)
    set(RUNOUT_GIT_SHA "unknown")
  endif()
endif()
configure_file(${CMAKE_SOURCE_DIR}/libs/core/src/version.cpp.in
               ${CMAKE_BINARY_DIR}/generated/version.cpp @ONLY)
