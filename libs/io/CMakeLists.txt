# Adapters to the file-format libraries (GDAL, HDF5, VTK). Their headers stay in src/:
# the public headers speak only the project's own types.
add_library(runout_io
  src/array_file.cpp
  src/crs.cpp
  src/polygons.cpp
  src/raster.cpp
  src/relief.cpp
  src/vector.cpp
  src/particle_file.cpp
  src/terrain_file.cpp
  src/vtk_writer.cpp)
add_library(runout::io ALIAS runout_io)
target_include_directories(runout_io PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(runout_io
  PUBLIC runout::core
  PRIVATE GDAL::GDAL ${HDF5_C_LIBRARIES} VTK::CommonCore VTK::CommonDataModel VTK::IOXML runout_warnings)
target_include_directories(runout_io SYSTEM PRIVATE ${HDF5_C_INCLUDE_DIRS})
