# Bake the version and the git commit into a generated source so every log line and summary
# can say exactly which code produced it. The commit is read at every build, not only at
# configure time (write_version.cmake): a binary rebuilt after a commit, or from changed
# files, must not name the commit its build folder was configured at.
find_package(Git QUIET)
set(RUNOUT_VERSION_SOURCE ${CMAKE_BINARY_DIR}/generated/version.cpp)
set(runout_write_version
    ${CMAKE_COMMAND} -DSOURCE_DIR=${CMAKE_SOURCE_DIR} -DOUTPUT=${RUNOUT_VERSION_SOURCE}
    -DPROJECT_VERSION=${PROJECT_VERSION} -DGIT_EXECUTABLE=${GIT_EXECUTABLE}
    -P ${CMAKE_SOURCE_DIR}/cmake/write_version.cmake)
# Once now, so that the file exists when the targets are generated.
execute_process(COMMAND ${runout_write_version})
add_custom_target(runout_version COMMAND ${runout_write_version} BYPRODUCTS ${RUNOUT_VERSION_SOURCE}
                  COMMENT "Reading the git commit for the version stamp")
