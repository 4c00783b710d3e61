#include "runout/io/relief.hpp"

#include <cpl_string.h>
#include <gdal_alg.h>
#include <gdal_priv.h>
#include <gdal_utils.h>
#include <ogrsf_frmts.h>

#include <cmath>
#include <limits>
#include <memory>

#include "runout/core/error.hpp"
#include "gdal_support.hpp"

namespace runout::io {

namespace {

/// NoData of the elevation handed to GDAL: the contour generator takes a number, not NaN.
constexpr double kNoData = -99999.0;

/// `elevation` as a one-band Float64 MEM raster on `grid`, NaN written as kNoData.
DatasetPtr elevation_dataset(const GridGeometry& grid, const std::vector<double>& elevation, const std::string& where) {
  if (elevation.size() != grid.cell_count()) throw Error(where + ": one elevation per cell");
  std::vector<double> values(elevation);
  for (double& z : values)
    if (!std::isfinite(z)) z = kNoData;
  DatasetPtr dataset = memory_raster(grid, GDT_Float64, values.data(), where);
  dataset->GetRasterBand(1)->SetNoDataValue(kNoData);
  return dataset;
}

}  // namespace

std::vector<double> hillshade(const GridGeometry& grid, const std::vector<double>& elevation) {
  const std::string where = "hillshade";
  const DatasetPtr source = elevation_dataset(grid, elevation, where);
  CPLStringList arguments;
  for (const char* argument : {"-of", "MEM", "-az", "315", "-alt", "45", "-compute_edges"}) arguments.AddString(argument);
  GDALDEMProcessingOptions* options = GDALDEMProcessingOptionsNew(arguments.List(), nullptr);
  int usage_error = 0;
  DatasetPtr shaded(GDALDataset::FromHandle(GDALDEMProcessing("", GDALDataset::ToHandle(source.get()), "hillshade", nullptr, options, &usage_error)));
  GDALDEMProcessingOptionsFree(options);
  if (!shaded || usage_error) throw Error(where + ": GDAL's DEM processing failed");
  std::vector<std::uint8_t> bytes(grid.cell_count());
  if (shaded->GetRasterBand(1)->RasterIO(GF_Read, 0, 0, grid.columns, grid.rows, bytes.data(), grid.columns, grid.rows, GDT_Byte, 0, 0) != CE_None)
    throw Error(where + ": cannot read GDAL's hillshade");
  // gdaldem writes 1 + 254 cos(angle to the light), 1 in shadow, and 0 for NoData.
  std::vector<double> shade(bytes.size());
  for (std::size_t k = 0; k < bytes.size(); ++k) shade[k] = bytes[k] == 0 ? std::numeric_limits<double>::quiet_NaN() : (bytes[k] - 1) / 254.0;
  return shade;
}

std::vector<ContourLine> contour_lines(const GridGeometry& grid, const std::vector<double>& elevation, const std::vector<double>& levels) {
  std::vector<ContourLine> lines;
  if (levels.empty()) return lines;
  const std::string where = "contours";
  const DatasetPtr source = elevation_dataset(grid, elevation, where);
  DatasetPtr layers(GetGDALDriverManager()->GetDriverByName("Memory")->Create("", 0, 0, 0, GDT_Unknown, nullptr));
  OGRLayer* layer = layers->CreateLayer("contours", nullptr, wkbLineString, nullptr);
  OGRFieldDefn id("id", OFTInteger), level("elevation_m", OFTReal);
  layer->CreateField(&id);
  layer->CreateField(&level);
  std::string fixed = "FIXED_LEVELS=";
  for (std::size_t k = 0; k < levels.size(); ++k) fixed += (k ? "," : "") + CPLString().Printf("%.17g", levels[k]);
  CPLStringList options;
  options.AddString(fixed.c_str());
  options.AddString(CPLString().Printf("NODATA=%.17g", kNoData));
  options.AddString("ID_FIELD=0");
  options.AddString("ELEV_FIELD=1");
  if (GDALContourGenerateEx(source->GetRasterBand(1), OGRLayer::ToHandle(layer), options.List(), nullptr, nullptr) != CE_None)
    throw Error(where + ": GDAL's contour generator failed");
  layer->ResetReading();
  while (OGRFeature* feature = layer->GetNextFeature()) {
    const OGRGeometry* geometry = feature->GetGeometryRef();
    if (geometry != nullptr && wkbFlatten(geometry->getGeometryType()) == wkbLineString) {
      const OGRLineString* line = geometry->toLineString();
      ContourLine contour;
      contour.level = feature->GetFieldAsDouble(1);
      for (int k = 0; k < line->getNumPoints(); ++k) contour.points.push_back({line->getX(k), line->getY(k)});
      if (contour.points.size() > 1) lines.push_back(std::move(contour));
    }
    OGRFeature::DestroyFeature(feature);
  }
  return lines;
}

void write_contour_lines(const std::filesystem::path& path, const std::string& crs_wkt, const std::vector<ContourLine>& lines) {
  initialise_gdal();
  const std::string what = "contours '" + path.string() + "'";
  MemoryFile memory(".gpkg");
  DatasetPtr out(GetGDALDriverManager()->GetDriverByName("GPKG")->Create(memory.name().c_str(), 0, 0, 0, GDT_Unknown, nullptr));
  if (!out) throw Error(what + ": cannot create it");
  OGRSpatialReference srs;
  srs.SetAxisMappingStrategy(OAMS_TRADITIONAL_GIS_ORDER);
  if (srs.importFromWkt(crs_wkt.c_str()) != OGRERR_NONE) throw Error(what + ": the CRS is not valid WKT");
  OGRLayer* layer = out->CreateLayer("contours", &srs, wkbLineString, nullptr);
  if (layer == nullptr) throw Error(what + ": cannot create the layer contours");
  OGRFieldDefn level("elevation_m", OFTReal);
  if (layer->CreateField(&level) != OGRERR_NONE) throw Error(what + ": cannot create the field elevation_m");
  for (const ContourLine& contour : lines) {
    OGRFeature feature(layer->GetLayerDefn());
    feature.SetField("elevation_m", contour.level);
    OGRLineString line;
    for (const auto& p : contour.points) line.addPoint(p[0], p[1]);
    feature.SetGeometry(&line);
    if (layer->CreateFeature(&feature) != OGRERR_NONE) throw Error(what + ": cannot write a line");
  }
  out.reset();
  memory.publish(path, "contours");
}

}  // namespace runout::io
