#pragma once
/// \file
/// The deposit outline: raster cells at or above a thickness threshold, polygonised by GDAL.

#include <filesystem>
#include <string>
#include <vector>

#include "runout/io/raster.hpp"

namespace runout::post {

/// Polygonises the cells of `thickness` (row-major over `grid`, row 0 north) at or above
/// `threshold` [m] into a new vector file at `path` written by GDAL's `driver_name` ("GPKG",
/// "GeoJSON", or "Memory" for none), layer "deposit", CRS `crs_wkt`; returns the number of
/// polygons (0 for drivers that cannot count while writing, e.g. GeoJSON). With `union_wkt`,
/// also the union of the polygons as WKT.
/// \throws InputDataError for an invalid CRS, Error if GDAL fails.
std::size_t write_outline(const std::filesystem::path& path, const char* driver_name, const io::GridGeometry& grid,
                          const std::string& crs_wkt, const std::vector<double>& thickness, double threshold,
                          std::string* union_wkt = nullptr);

}  // namespace runout::post
