# The SPH solver: kernels, neighbour search, equations, integrator. It includes no GDAL,
# CGAL, VTK or HDF5 header; Eigen is public, OpenMP private.
find_package(OpenMP REQUIRED COMPONENTS CXX)
add_library(runout_sph
  src/cell_list.cpp
  src/pair_passes.cpp
  src/particles.cpp
  src/solver.cpp
  src/terrain_contact.cpp
  src/terrain_surface.cpp
  src/wall_particles.cpp)
add_library(runout::sph ALIAS runout_sph)
target_include_directories(runout_sph PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(runout_sph PUBLIC runout::core runout::material Eigen3::Eigen PRIVATE OpenMP::OpenMP_CXX runout_warnings)
