# DEM / contours -> error-bounded TIN (CGAL). CGAL stays private: the public headers use
# only the project's own types.
add_library(runout_terrain
  src/nodata.cpp
  src/polygon.cpp
  src/terrain_stage.cpp
  src/tin_builder.cpp)
add_library(runout::terrain ALIAS runout_terrain)
target_include_directories(runout_terrain PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(runout_terrain PUBLIC runout::core runout::io PRIVATE CGAL::CGAL runout_warnings)
