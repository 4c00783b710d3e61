# Constitutive models, point-level: no SPH, no files, no third-party geometry; Eigen only.
add_library(runout_material
  src/constitutive_model.cpp
  src/material_table.cpp
  src/dilatancy_model.cpp
  src/drucker_prager.cpp
  src/linear_elastic.cpp
  src/newtonian_fluid.cpp)
add_library(runout::material ALIAS runout_material)
target_include_directories(runout_material PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(runout_material PUBLIC runout::core Eigen3::Eigen PRIVATE runout_warnings)
