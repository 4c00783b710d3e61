#pragma once
/// \file
/// The terrain's relief for maps, by GDAL's own algorithms (gdaldem, gdal_contour): a
/// hillshade, elevation contour lines, and those lines as a vector layer for a GIS.

#include <array>
#include <filesystem>
#include <string>
#include <vector>

#include "runout/io/raster.hpp"

namespace runout::io {

/// Hillshade in [0, 1] (1 = fully lit) of an elevation grid [m] (row-major over `grid`, NaN =
/// no terrain) by GDAL's DEM processing (gdaldem hillshade: Horn's 3 x 3 slope, light from
/// azimuth 315 deg at 45 deg altitude, the cartographic convention, edges computed), quantised
/// by GDAL to 1/254; NaN where GDAL has no value (NoData or a NoData neighbour).
/// \throws Error if GDAL fails.
std::vector<double> hillshade(const GridGeometry& grid, const std::vector<double>& elevation);

/// One contour line: its level [m] and its points in the grid's CRS.
struct ContourLine {
  double level = 0.0;
  std::vector<std::array<double, 2>> points;
};

/// The contour lines of an elevation grid [m] (NaN = no terrain) at `levels` [m], by GDAL's
/// contour generator (gdal_contour) through the cell centres.
/// \throws Error if GDAL fails.
std::vector<ContourLine> contour_lines(const GridGeometry& grid, const std::vector<double>& elevation, const std::vector<double>& levels);

/// Writes `lines` as the layer "contours" (field elevation_m) of a new GeoPackage at `path` in
/// the CRS `crs_wkt`, encoded in memory and published with one checked write.
/// \throws Error "contours 'PATH': ..." if GDAL or the write fails; nothing is left at `path`.
void write_contour_lines(const std::filesystem::path& path, const std::string& crs_wkt, const std::vector<ContourLine>& lines);

}  // namespace runout::io
