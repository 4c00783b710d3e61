# Writes generated/version.cpp from version.cpp.in with the commit the build is made from,
# "-dirty" when the tracked files differ from it. Runs at every build (a target of
# version.cmake), not only at configure time, so that the commit every log line and summary
# names is the one the binary was built from. The file is only replaced when its text
# changes, so an unchanged commit rebuilds nothing.
# Inputs: SOURCE_DIR, OUTPUT, PROJECT_VERSION, GIT_EXECUTABLE (may be empty).
set(RUNOUT_GIT_SHA "unknown")
if(GIT_EXECUTABLE AND EXISTS "${SOURCE_DIR}/.git")
  execute_process(COMMAND ${GIT_EXECUTABLE} rev-parse --short=12 HEAD
                  WORKING_DIRECTORY ${SOURCE_DIR}
                  OUTPUT_VARIABLE sha OUTPUT_STRIP_TRAILING_WHITESPACE
                  ERROR_QUIET RESULT_VARIABLE sha_result)
  if(sha_result EQUAL 0)
    set(RUNOUT_GIT_SHA "${sha}")
    execute_process(COMMAND ${GIT_EXECUTABLE} diff --quiet HEAD --
                    WORKING_DIRECTORY ${SOURCE_DIR} RESULT_VARIABLE dirty_result ERROR_QUIET)
    if(NOT dirty_result EQUAL 0)
      string(APPEND RUNOUT_GIT_SHA "-dirty")
    endif()
  endif()
endif()
configure_file(${SOURCE_DIR}/libs/core/src/version.cpp.in ${OUTPUT}.candidate @ONLY)
file(COPY_FILE ${OUTPUT}.candidate ${OUTPUT} ONLY_IF_DIFFERENT)
file(REMOVE ${OUTPUT}.candidate)
