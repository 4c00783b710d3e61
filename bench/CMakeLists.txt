add_executable(runout_bench_terrain terrain_benchmark.cpp)
target_link_libraries(runout_bench_terrain PRIVATE runout::core runout::io CGAL::CGAL runout_warnings)
target_compile_definitions(runout_bench_terrain PRIVATE RUNOUT_BINARY="$<TARGET_FILE:runout>")

add_executable(runout_bench_fill fill_benchmark.cpp)
target_link_libraries(runout_bench_fill PRIVATE runout::core runout::io runout_warnings)
target_compile_definitions(runout_bench_fill PRIVATE RUNOUT_BINARY="$<TARGET_FILE:runout>")

add_executable(runout_bench_sph sph_benchmark.cpp)
target_link_libraries(runout_bench_sph PRIVATE runout::sph runout::material nlohmann_json::nlohmann_json runout_warnings)

add_executable(runout_bench_contact contact_benchmark.cpp)
target_link_libraries(runout_bench_contact PRIVATE runout::sph runout::material runout_warnings)

add_executable(runout_bench_post post_benchmark.cpp)
target_link_libraries(runout_bench_post PRIVATE runout::post runout::io runout_warnings)

add_executable(runout_bench_cells cells_benchmark.cpp)
target_link_libraries(runout_bench_cells PRIVATE runout::sph runout_warnings)
