#pragma once
/// \file
/// The terrain as every stage after `terrain` sees it: a triangle mesh in a projected metric
/// CRS with the coordinate origin subtracted, free of any third-party type so that the solver
/// can use it without GDAL, CGAL or HDF5 (docs/formats/terrain_h5.md describes the file).

#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace runout {

/// Where a terrain vertex came from (stored per vertex in the terrain file).
enum class VertexSource : std::uint8_t {
  dem_cell = 0,        ///< a DEM cell centre chosen by the error-bounded simplification
  contour = 1,         ///< a contour-line vertex (constraint)
  spot_height = 2,     ///< a surveyed spot height
  breakline = 3,       ///< a breakline vertex (constraint)
  boundary = 4,        ///< a corner of the DEM or a vertex of the area-of-interest polygon
  intersection = 5,    ///< created where two constraints cross
};

/// Triangulated terrain surface.
struct TriangleMesh {
  /// Vertex positions relative to `origin` [m]; world = local + origin.
  std::vector<std::array<double, 3>> vertices;
  /// Vertex indices of each triangle, counter-clockwise seen from above (normal has +z).
  std::vector<std::array<std::uint32_t, 3>> triangles;
  /// Offset subtracted from world coordinates [m] (z component is 0 by convention).
  std::array<double, 3> origin{0.0, 0.0, 0.0};
  /// CRS of the world coordinates, as WKT2.
  std::string crs_wkt;
  /// Per vertex: its VertexSource as a byte (empty if unknown).
  std::vector<std::uint8_t> vertex_source;
};

}  // namespace runout
