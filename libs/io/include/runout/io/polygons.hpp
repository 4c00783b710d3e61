#pragma once
/// \file
/// Plan polygons through GDAL/OGR, in the project's own types: polygon sets as WKT (the form
/// in which they pass between stages), their areas, overlaps and boundary distances, the
/// polygons of a thresholded raster, and polygon features written to any vector format.

#include <array>
#include <cstddef>
#include <filesystem>
#include <memory>
#include <string>
#include <utility>
#include <variant>
#include <vector>

#include "runout/io/raster.hpp"

namespace runout::io {

/// A closed ring of plan points x, y [CRS units].
using PlanRing = std::vector<std::array<double, 2>>;

/// The even-odd polygon set of `rings` (each ring toggles what it covers; rings of fewer than
/// three points are skipped) as WKT. \throws std::invalid_argument if the rings cannot be
/// combined (a ring crossing itself).
std::string polygon_wkt_of_rings(const std::vector<std::vector<std::array<double, 3>>>& rings);

/// Every ring (outer rings and holes) of a polygon, multipolygon or collection of polygons
/// given as WKT; none for an empty text. \throws std::invalid_argument if it is not WKT of
/// polygons.
std::vector<PlanRing> rings_of_polygon_wkt(const std::string& wkt);

/// The rings (outer rings and holes) of the cells with `mask != 0`, along the cells' edges
/// (GDAL's polygonize), with the points of each straight run merged [CRS units]. The domain of a
/// DEM whose NoData border the terrain ends at.
std::vector<PlanRing> mask_rings(const GridGeometry& grid, const std::vector<std::uint8_t>& mask);

/// A polygon or multipolygon, for measuring.
class PolygonGeometry {
 public:
  /// \param[in] what names the geometry in messages ("surveyed outline").
  /// \throws std::invalid_argument "WHAT: not WKT" or "WHAT: not a polygon".
  PolygonGeometry(const std::string& wkt, const std::string& what);
  ~PolygonGeometry();
  PolygonGeometry(PolygonGeometry&&) noexcept;
  PolygonGeometry& operator=(PolygonGeometry&&) noexcept;

  /// Area [CRS units^2].
  double area() const;
  /// Area of the intersection with `other` [CRS units^2].
  double intersection_area(const PolygonGeometry& other) const;
  /// Largest and length-weighted mean distance from this boundary, sampled at most `step`
  /// apart (every vertex kept; midpoints of equal pieces for the mean), to `other`'s.
  std::pair<double, double> boundary_distances_to(const PolygonGeometry& other, double step) const;

 private:
  struct Geometry;
  std::unique_ptr<Geometry> geometry_;
};

/// A polygon feature to write: its rings (the first the outer one, the rest holes) in the
/// file's CRS and its attributes.
struct PolygonFeature {
  std::vector<PlanRing> rings;
  std::vector<std::pair<std::string, std::variant<long long, double, std::string>>> attributes;
};

/// Rings of the polygons of a vector file, in the CRS `crs_wkt` (world coordinates). Closed
/// lines count as rings: boundaries often come as a KML LineString that returns to its start.
/// \param[in] assign_crs_wkt the CRS of a file that states none (empty: none assigned).
/// \throws InputDataError naming `role` and the file for any other geometry.
std::vector<PlanRing> read_polygon_rings(const std::filesystem::path& path, const std::string& role, const std::string& crs_wkt,
                                         const std::string& assign_crs_wkt = "");

/// Writes `features` as layer `layer` of a new vector file at `path` by GDAL's `driver_name`
/// ("GPKG", "GeoJSON"), in the CRS given by `crs` (WKT or "EPSG:n"); a GeoJSON as RFC 7946
/// has it (reprojected to WGS 84 longitude/latitude, no `crs` member). Encoded in memory and
/// published with one checked write. \throws Error "WHAT 'PATH': ..." if GDAL or the write
/// fails; nothing is left at `path`.
void write_polygon_features(const std::filesystem::path& path, const char* driver_name, const std::string& layer, const std::string& crs,
                            const std::vector<PolygonFeature>& features, const std::string& what);

/// Polygonises the cells of the thickness raster `values` [m] (row-major over `grid`, row 0
/// north) at or above `threshold` into a new vector file at `path` written by `driver_name`
/// ("GPKG"; "GeoJSON", as RFC 7946 has it; or "Memory" for none), layer "deposit", CRS
/// `crs_wkt`. One polygon per 4-connected region of cells, with fields region (its number),
/// threshold_m, area_m2, volume_m3 and max_thickness_m. Returns the number of polygons; with
/// `union_wkt`, also their union as WKT.
/// \throws InputDataError for an invalid CRS, Error if GDAL fails.
std::size_t write_threshold_outline(const std::filesystem::path& path, const char* driver_name, const GridGeometry& grid,
                                    const std::string& crs_wkt, const std::vector<double>& values, double threshold,
                                    std::string* union_wkt = nullptr);

}  // namespace runout::io
