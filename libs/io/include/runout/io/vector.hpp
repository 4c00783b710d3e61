#pragma once
/// \file
/// Vector features (points, lines, polygons) read through GDAL/OGR into the project's own
/// type, optionally with a numeric attribute (a contour's elevation) and reprojected.

#include <array>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace runout::io {

/// Geometry family of a feature.
enum class GeometryKind { point, line, polygon };

/// One feature, flattened: a point has one part of one vertex; a line has one part per
/// linestring; a polygon has one closed ring per part (outer rings and holes alike).
struct VectorFeature {
  long long feature_id = 0;
  GeometryKind kind = GeometryKind::point;
  std::vector<std::vector<std::array<double, 3>>> parts;  ///< x, y [CRS units], z (0 if 2D)
  bool has_z = false;
  std::optional<double> value;  ///< the requested attribute, if any
};

/// A vector file's features and CRS.
struct VectorData {
  std::string crs_wkt;  ///< after reprojection, if one was requested
  std::string layer_name;
  bool crs_assigned = false;  ///< the file had no CRS and took VectorReadOptions::assign_crs_wkt
  std::vector<VectorFeature> features;
};

/// What to read.
struct VectorReadOptions {
  std::string layer;          ///< layer name; empty = the only layer (error if several)
  std::string value_field;    ///< numeric attribute to read into `value`; empty = none
  std::string target_crs_wkt; ///< reproject to this CRS; empty = keep the file's CRS
  /// CRS (WKT) to take a file without one to be in (a Shapefile without .prj), as ogr2ogr's
  /// -a_srs would assign it; a file that states its own keeps it. Empty: no CRS is an error.
  std::string assign_crs_wkt;
};

/// Reads every feature of one layer of any vector file OGR opens (Shapefile, GeoJSON,
/// GeoPackage, KML, ...). \param[in] role what the file is for ("contours", "aoi"), used in
/// messages. \throws InputDataError naming role and file: missing, not a vector, no layer
/// or an ambiguous one, no CRS, no such field (listing the fields), a feature without a
/// value, an unsupported geometry, or no features at all.
VectorData read_vector(const std::filesystem::path& path, const std::string& role, const VectorReadOptions& options);

}  // namespace runout::io
