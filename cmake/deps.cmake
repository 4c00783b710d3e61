# Every third-party dependency, each from a Debian 12 package (see docs/dependencies.md).
# A missing or too-old package stops the configure step with the package to install.
macro(runout_require_version name found_version minimum debian_package)
  if(${found_version} VERSION_LESS ${minimum})
    message(FATAL_ERROR "${name} ${found_version} found, ${minimum} or newer needed (Debian package ${debian_package})")
  endif()
endmacro()

find_package(nlohmann_json 3.10 CONFIG REQUIRED)   # nlohmann-json3-dev
find_package(CLI11 CONFIG REQUIRED)                 # libcli11-dev
runout_require_version(CLI11 ${CLI11_VERSION} 2.1 libcli11-dev)
find_package(GDAL CONFIG REQUIRED)                  # libgdal-dev
runout_require_version(GDAL ${GDAL_VERSION} 3.4 libgdal-dev)
find_package(CGAL CONFIG REQUIRED)                  # libcgal-dev
runout_require_version(CGAL ${CGAL_VERSION} 5.4 libcgal-dev)
find_package(Boost 1.71 REQUIRED)                   # libboost-dev: Boost.Math's normal distribution (header-only)
find_package(Eigen3 3.3 CONFIG REQUIRED)            # libeigen3-dev
find_package(HDF5 REQUIRED COMPONENTS C)            # libhdf5-dev
runout_require_version(HDF5 ${HDF5_VERSION} 1.10 libhdf5-dev)
find_package(VTK CONFIG REQUIRED COMPONENTS CommonCore CommonDataModel IOXML)  # libvtk9-dev
runout_require_version(VTK ${VTK_VERSION} 9.0 libvtk9-dev)
find_package(Threads REQUIRED)                      # the C library's threads (the ranks' heartbeat)
find_package(PkgConfig REQUIRED)                    # pkgconf
pkg_check_modules(Cairo REQUIRED IMPORTED_TARGET cairo>=1.16)  # libcairo2-dev: PNG maps and plots
# Open MPI (libopenmpi-dev, openmpi-bin): spreads an ensemble's members over ranks. Optional:
# without it the app runs every member in its one process (RUNOUT_HAVE_MPI undefined).
option(RUNOUT_WITH_MPI "Spread ensemble members over MPI ranks when MPI is found" ON)
if(RUNOUT_WITH_MPI)
  find_package(MPI COMPONENTS C)
endif()
if(RUNOUT_BUILD_TESTS)
  find_package(GTest CONFIG REQUIRED)               # libgtest-dev
endif()
