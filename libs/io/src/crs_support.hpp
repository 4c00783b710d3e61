#pragma once
/// \file
/// The CRS a raster or vector file states, as the readers take it (private to io).

#include <ogr_spatialref.h>

#include <string>

#include "runout/core/error.hpp"

namespace runout::io {

/// A file's CRS as WKT2, and whether it was assigned.
struct FileCrs {
  std::string wkt;
  bool assigned = false;  ///< the file stated none and took the stage's assign_crs
};

/// The CRS `reference` states, or `assign_crs_wkt` when it states none. A GeoPackage layer made
/// without a CRS states srs_id 0 or -1, which OGR names "Undefined geographic SRS" and
/// "Undefined Cartesian SRS": no CRS either.
/// \throws InputDataError "WHERE: has no coordinate reference system (...)" when it states none
/// and none is assigned.
inline FileCrs file_crs(const OGRSpatialReference* reference, const std::string& assign_crs_wkt, const std::string& where) {
  const char* name = reference != nullptr ? reference->GetName() : nullptr;
  const bool undefined = name != nullptr && std::string(name).rfind("Undefined ", 0) == 0;
  if (reference == nullptr || reference->IsEmpty() || undefined) {
    if (assign_crs_wkt.empty())
      throw InputDataError(where + ": has no coordinate reference system (give the stage's assign_crs, e.g. \"EPSG:32632\")");
    return {assign_crs_wkt, true};
  }
  char* text = nullptr;
  const char* const options[] = {"FORMAT=WKT2_2019", nullptr};
  reference->exportToWkt(&text, options);
  FileCrs crs{text != nullptr ? text : "", false};
  CPLFree(text);
  return crs;
}

}  // namespace runout::io
