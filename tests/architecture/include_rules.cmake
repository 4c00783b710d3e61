# Which library may include which third-party headers (docs/architecture.md, "Where the
# format libraries are"): GDAL/OGR, HDF5 and VTK only in libs/io, CGAL only in libs/terrain,
# Cairo only in libs/post, MPI only in the app (apps/runout), and no io header in libs/pipeline.
# Run as `cmake -DSOURCE_DIR=... -P include_rules.cmake`; it fails naming every file that breaks a rule.
cmake_policy(SET CMP0007 NEW)
if(NOT SOURCE_DIR)
  message(FATAL_ERROR "include_rules.cmake: give -DSOURCE_DIR=<the repository>")
endif()

# rule name @ header pattern @ the one folder allowed @ the folder it applies to (or any).
# The last rule: the pipeline orchestrates, it reads no file format itself (io) nor draws
# (post's figures are its public requests); it knows the stages by their registration.
set(rules
  "GDAL/OGR@#include[ \t]*<(gdal|ogr|cpl_)[^>]*>@libs/io/@any"
  "HDF5@#include[ \t]*<(hdf5|H5)[^>]*>@libs/io/@any"
  "VTK@#include[ \t]*<vtk[^>]*>@libs/io/@any"
  "CGAL@#include[ \t]*<CGAL/[^>]*>@libs/terrain/@any"
  "Cairo@#include[ \t]*<cairo[^>]*>@libs/post/@any"
  "MPI@#include[ \t]*<mpi[^>]*>@apps/runout/@any"
  "the file formats (io, read by the stages)@#include[ \t]*\"runout/io/@libs/io/@libs/pipeline/")

file(GLOB_RECURSE sources RELATIVE "${SOURCE_DIR}" "${SOURCE_DIR}/libs/*.cpp" "${SOURCE_DIR}/libs/*.hpp"
     "${SOURCE_DIR}/apps/*.cpp" "${SOURCE_DIR}/apps/*.hpp")
list(LENGTH sources checked)
if(checked LESS 20)
  message(FATAL_ERROR "include_rules.cmake: found only ${checked} sources under ${SOURCE_DIR}: not the repository?")
endif()

set(broken "")
foreach(source IN LISTS sources)
  file(STRINGS "${SOURCE_DIR}/${source}" includes REGEX "^[ \t]*#include[ \t]*[<\"]")
  foreach(rule IN LISTS rules)
    string(REPLACE "@" ";" parts "${rule}")
    list(GET parts 0 library)
    list(GET parts 1 pattern)
    list(GET parts 2 allowed)
    list(GET parts 3 applies_to)
    string(FIND "${source}" "${allowed}" at)
    string(FIND "${source}" "${applies_to}" under)
    if(at EQUAL 0 OR (NOT applies_to STREQUAL "any" AND NOT under EQUAL 0))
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
  message(FATAL_ERROR "headers outside their library:\n  ${listing}")
endif()
message(STATUS "include rules hold in ${checked} sources")
