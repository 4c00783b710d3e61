add_library(runout_core
  src/files.cpp
  src/folder_lock.cpp
  src/interrupt.cpp
  src/json_file.cpp
  src/log.cpp
  src/machine.cpp
  src/options.cpp
  src/output_folder.cpp
  src/progress.cpp
  src/stage.cpp
  ${RUNOUT_VERSION_SOURCE})
add_library(runout::core ALIAS runout_core)
add_dependencies(runout_core runout_version)  # the commit stamp is read at every build
target_include_directories(runout_core PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(runout_core PUBLIC nlohmann_json::nlohmann_json PRIVATE runout_warnings)
