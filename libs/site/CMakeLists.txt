# `runout site`: the synthetic Shenzhen-like site of docs/shenzhen_site.md (the analytic
# surfaces in shenzhen_site.hpp need no files; the stage writes them with GDAL).
add_library(runout_site src/shenzhen_site.cpp src/site_stage.cpp)
add_library(runout::site ALIAS runout_site)
target_include_directories(runout_site PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(runout_site PUBLIC runout::core runout::io PRIVATE runout_warnings)
