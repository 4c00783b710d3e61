# `runout simulate`: scene assembly (materials, walls), the run loop with progress, snapshots,
# checkpoints and resume. The solver itself stays in runout::sph, free of file formats.
find_package(OpenMP REQUIRED COMPONENTS CXX)
add_library(runout_simulate src/simulate_stage.cpp src/scene_config.cpp src/scene_assembly.cpp src/run_loop.cpp src/summary.cpp src/solver_files.cpp)
add_library(runout::simulate ALIAS runout_simulate)
target_include_directories(runout_simulate PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(runout_simulate PUBLIC runout::core runout::sph PRIVATE runout::io runout::material runout::terrain OpenMP::OpenMP_CXX runout_warnings)
