add_executable(runout main.cpp)
target_link_libraries(runout PRIVATE runout::core runout::io runout::terrain runout::simulate runout::pipeline CLI11::CLI11 runout_warnings)
target_compile_definitions(runout PRIVATE RUNOUT_VTK_VERSION="${VTK_VERSION}" RUNOUT_HDF5_VERSION="${HDF5_VERSION}")
