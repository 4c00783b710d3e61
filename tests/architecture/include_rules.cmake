# Which library may include which third-party headers (docs/architecture.md, "Where the
# format libraries are"): GDAL/OGR, HDF5 and VTK only in libs/io, CGAL only in libs/terrain,
# Cairo only in libs/post, MPI only in the app (apps/runout). Run as `cmake -DSOURCE_DIR=... -P include_rules.cmake`; it fails
# naming every file that breaks a rule.
if(NOT SOURCE_DIR)
  message(FATAL_ERROR "include_rules.cmake: give -DSOURCE_DIR=<the repository>")
endif()

# rule name @ header pattern @ the one folder allowed
set(rules
  "GDAL/OGR@#include[ \t]*<(gdal|ogr|cpl_)[^>]*>@libs/io/"
  "HDF5@#include[ \t]*<(hdf5|H5)[^>]*>@libs/io/"
  "VTK@#include[ \t]*<vtk[^>]*>@libs/io/"
  "CGAL@#include[ \t]*<CGAL/[^>]*>@libs/terrain/"
  "Cairo@#include[ \t]*<cairo[^>]*>@libs/post/"
  "MPI@#include[ \t]*<mpi[^>]*>@apps/runout/")

file(GLOB_RECURSE sources RELATIVE "${SOURCE_DIR}" "${SOURCE_DIR}/libs/*.cpp" "${SOURCE_DIR}/libs/*.hpp"
     "${SOURCE_DIR}/apps/*.cpp" "${SOURCE_DIR}/apps/*.hpp")
list(LENGTH sources checked)
if(checked LESS 20)
  message(FATAL_ERROR "include_rules.cmake: found only ${checked} sources under ${SOURCE_DIR}: not the repository?")
endif()

set(broken "")
foreach(source IN LISTS sources)
  file(STRINGS "${SOURCE_DIR}/${source}" includes REGEX "^[ \t]*#include[ \t]*<")
  foreach(rule IN LISTS rules)
    string(REPLACE "@" ";" parts "${rule}")
    list(GET parts 0 library)
    list(GET parts 1 pattern)
    list(GET parts 2 allowed)
    string(FIND "${source}" "${allowed}" at)
    if(at EQUAL 0)
      continue()
    endif()
    foreach(line IN LISTS includes)
      if(line MATCHES "${pattern}")
        string(STRIP "${line}" line)
        list(APPEND broken "${source}: ${line} (${library} belongs in ${allowed})")
      endif()
    endforeach()
  endforeach()
endforeach()

if(broken)
  list(JOIN broken "\n  " listing)
  message(FATAL_ERROR "third-party headers outside their library:\n  ${listing}")
endif()
message(STATUS "include rules hold in ${checked} sources")
