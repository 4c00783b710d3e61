add_executable(runout main.cpp process_group.cpp)
target_link_libraries(runout PRIVATE runout::core runout::io runout::terrain runout::simulate runout::pipeline CLI11::CLI11 runout_warnings)
target_compile_definitions(runout PRIVATE RUNOUT_VTK_VERSION="${VTK_VERSION}" RUNOUT_HDF5_VERSION="${HDF5_VERSION}")
if(MPI_C_FOUND)
  # MPI stays in the app: the pipeline library sees the ranks as a runout::pipeline::ProcessGroup.
  target_link_libraries(runout PRIVATE MPI::MPI_C)
  # The C interface only: Open MPI and MPICH would otherwise pull in their retired C++ bindings.
  target_compile_definitions(runout PRIVATE RUNOUT_HAVE_MPI=1 OMPI_SKIP_MPICXX=1 MPICH_SKIP_MPICXX=1)
endif()
