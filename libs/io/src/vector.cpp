#include "runout/io/vector.hpp"

#include <cpl_error.h>
#include <gdal_priv.h>
#include <ogrsf_frmts.h>

#include <cmath>
#include <memory>
#include <string>
#include <vector>

#include "runout/core/progress.hpp"
#include "runout/core/error.hpp"
#include "runout/core/files.hpp"
#include "runout/io/crs.hpp"
#include "crs_support.hpp"
#include "runout/io/raster.hpp"
#include "gdal_support.hpp"

namespace runout::io {

namespace fs = std::filesystem;

namespace {

void append_line(const OGRLineString& line, std::vector<std::array<double, 3>>& part) {
  for (int i = 0; i < line.getNumPoints(); ++i) part.push_back({line.getX(i), line.getY(i), line.getZ(i)});
}

/// Appends the parts of `geometry` to `feature`; returns false for an unsupported type.
bool flatten(const OGRGeometry& geometry, VectorFeature& feature) {
  const auto type = wkbFlatten(geometry.getGeometryType());
  switch (type) {
    case wkbPoint: {
      const auto& point = *geometry.toPoint();
      feature.kind = GeometryKind::point;
      feature.parts.push_back({{point.getX(), point.getY(), point.getZ()}});
      return true;
    }
    case wkbLineString:
    case wkbLinearRing: {
      feature.kind = GeometryKind::line;
      feature.parts.emplace_back();
      append_line(*geometry.toLineString(), feature.parts.back());
      return true;
    }
    case wkbPolygon: {
      feature.kind = GeometryKind::polygon;
      for (const auto* ring : *geometry.toPolygon()) {
        feature.parts.emplace_back();
        append_line(*ring, feature.parts.back());
      }
      return true;
    }
    case wkbMultiPoint:
    case wkbMultiLineString:
    case wkbMultiPolygon:
    case wkbGeometryCollection: {
      for (const auto* member : *geometry.toGeometryCollection())
        if (!flatten(*member, feature)) return false;
      return true;
    }
    default: return false;
  }
}

/// The layer `name` of `dataset`, or its only one. \throws InputDataError naming `where`.
OGRLayer* chosen_layer(GDALDataset& dataset, const std::string& name, const std::string& where) {
  if (!name.empty()) {
    OGRLayer* layer = dataset.GetLayerByName(name.c_str());
    if (layer == nullptr) throw InputDataError(where + ": has no layer '" + name + "'");
    return layer;
  }
  if (dataset.GetLayerCount() == 1) return dataset.GetLayer(0);
  if (dataset.GetLayerCount() == 0) throw InputDataError(where + ": has no layers");
  std::string names;
  for (int i = 0; i < dataset.GetLayerCount(); ++i) names += (i ? ", " : "") + std::string(dataset.GetLayer(i)->GetName());
  throw InputDataError(where + ": has several layers (" + names + "); name one");
}

/// The index of the numeric field `field` of `layer`, or -1 where none is asked for.
/// \throws InputDataError naming `where` and the fields there are.
int value_field_index(OGRLayer& layer, const std::string& field, const std::string& where) {
  if (field.empty()) return -1;
  OGRFeatureDefn* definition = layer.GetLayerDefn();
  const int index = definition->GetFieldIndex(field.c_str());
  if (index < 0) {
    std::string names;
    for (int i = 0; i < definition->GetFieldCount(); ++i) names += (i ? ", " : "") + std::string(definition->GetFieldDefn(i)->GetNameRef());
    throw InputDataError(where + ": has no field '" + field + "' (fields: " + (names.empty() ? "none" : names) + ")");
  }
  const OGRFieldType type = definition->GetFieldDefn(index)->GetType();
  if (type != OFTInteger && type != OFTInteger64 && type != OFTReal) throw InputDataError(where + ": field '" + field + "' is not numeric");
  return index;
}

/// Projected numbers in a file read as degrees: GeoJSON without a "crs" member is WGS 84 by
/// RFC 7946, and UTM eastings there are no longitudes. Say so, naming the file.
void refuse_projected_numbers_in_degrees(const VectorData& data, const std::string& where) {
  const CrsInfo file_crs = describe_crs(data.crs_wkt);
  if (!file_crs.geographic) return;
  for (const auto& feature : data.features)
    for (const auto& part : feature.parts)
      for (const auto& p : part)
        if (!(std::abs(p[0]) <= 360.0 && std::abs(p[1]) <= 90.0))
          throw InputDataError(where + ": its CRS '" + file_crs.name + "' is in degrees, but feature " +
                               std::to_string(feature.feature_id) + " has the point (" + std::to_string(p[0]) + ", " +
                               std::to_string(p[1]) + "), which is no longitude and latitude; declare the file's CRS (GeoJSON "
                               "without a \"crs\" member is WGS 84), or save it as a GeoPackage with its CRS");
}

}  // namespace

/// The largest magnitude a coordinate may have, in any CRS's units.
constexpr double kLargestCoordinate = 1e8;

VectorData read_vector(const fs::path& path, const std::string& role, const VectorReadOptions& options) {
  initialise_gdal();
  const std::string where = role + " '" + path.string() + "'";
  std::error_code code;
  if (!fs::exists(path, code)) throw InputDataError(where + ": " + core::not_found(path));
  // A CRS the file names but PROJ does not know: OGR reports it and falls back (GeoJSON to
  // WGS 84), which would put the features somewhere else without a word. Collect what OGR
  // reports while opening the file and reading its CRS.
  std::vector<std::string> failures;
  CPLPushErrorHandlerEx(
      [](CPLErr level, CPLErrorNum, const char* message) {
        if (level >= CE_Failure) static_cast<std::vector<std::string>*>(CPLGetErrorHandlerUserData())->push_back(message);
      },
      &failures);
  struct PopHandler {
    ~PopHandler() { CPLPopErrorHandler(); }
  } pop;
  DatasetPtr dataset(
      GDALDataset::Open(path.c_str(), GDAL_OF_VECTOR | GDAL_OF_READONLY));
  if (!dataset) throw InputDataError(where + ": not a vector file GDAL/OGR can read");
  const auto unknown_crs = [&]() {
    for (const auto& message : failures)
      if (message.find("crs not found") != std::string::npos)
        throw InputDataError(where + ": its coordinate reference system is not known (" + message + ")");
  };
  unknown_crs();
  OGRLayer* layer = chosen_layer(*dataset, options.layer, where);
  const OGRSpatialReference* reference = layer->GetSpatialRef();
  unknown_crs();
  const FileCrs crs = file_crs(reference, options.assign_crs_wkt, where);
  VectorData data;
  data.crs_wkt = crs.wkt;
  data.crs_assigned = crs.assigned;
  data.layer_name = layer->GetName();

  const int field_index = value_field_index(*layer, options.value_field, where);

  layer->ResetReading();
  for (auto& feature : *layer) {
    const OGRGeometry* geometry = feature->GetGeometryRef();
    if (geometry == nullptr || geometry->IsEmpty()) continue;
    VectorFeature flat;
    flat.feature_id = feature->GetFID();
    flat.has_z = geometry->Is3D() != 0;
    if (!flatten(*geometry, flat))
      throw InputDataError(where + ": feature " + std::to_string(flat.feature_id) + " has unsupported geometry " +
                           geometry->getGeometryName());
    // A coordinate of 1e999 parses as infinity, and no CRS on Earth holds one beyond 1e8 (UTM
    // northings stay below 1e7 m): such a point would hang or break the triangulation.
    for (const auto& part : flat.parts)
      for (const auto& point : part)
        for (int k = 0; k < 3; ++k)
          if (!(std::abs(point[k]) <= kLargestCoordinate))
            throw InputDataError(where + ": feature " + std::to_string(flat.feature_id) + " has the coordinate " +
                                 std::to_string(point[k]) + ", not a finite number within 1e8 of the CRS's origin");
    if (field_index >= 0) {
      if (!feature->IsFieldSetAndNotNull(field_index))
        throw InputDataError(where + ": feature " + std::to_string(flat.feature_id) + " has no value in field '" +
                             options.value_field + "'");
      flat.value = feature->GetFieldAsDouble(field_index);
      if (!std::isfinite(*flat.value))
        throw InputDataError(where + ": feature " + std::to_string(flat.feature_id) + " has the value " + core::format_figure(*flat.value) +
                             " in field '" + options.value_field + "', not a finite number");
    }
    data.features.push_back(std::move(flat));
  }
  if (data.features.empty()) throw InputDataError(where + ": has no features with geometry");

  refuse_projected_numbers_in_degrees(data, where);
  if (!options.target_crs_wkt.empty() && !same_crs(data.crs_wkt, options.target_crs_wkt)) {
    try {
      const CoordinateTransform transform(data.crs_wkt, options.target_crs_wkt);
      for (auto& feature : data.features)
        for (auto& part : feature.parts) transform.apply(part);
    } catch (const InputDataError& error) {
      throw InputDataError(where + ": " + error.what());
    }
    data.crs_wkt = options.target_crs_wkt;
  }
  return data;
}

}  // namespace runout::io
