#include "runout/post/outline.hpp"

#include <gdal_alg.h>
#include <gdal_priv.h>
#include <ogrsf_frmts.h>

#include <cstdint>
#include <memory>

#include "runout/core/error.hpp"
#include "runout/io/raster.hpp"

namespace runout::post {

namespace {
struct GdalDatasetCloser {
  void operator()(GDALDataset* dataset) const { GDALClose(dataset); }
};
using DatasetPtr = std::unique_ptr<GDALDataset, GdalDatasetCloser>;

}  // namespace

std::size_t write_outline(const std::filesystem::path& path, const char* driver_name, const io::GridGeometry& grid, const std::string& crs_wkt,
                          const std::vector<double>& thickness, double threshold, std::string* union_wkt) {
  GDALDriver* memory = GetGDALDriverManager()->GetDriverByName("MEM");
  DatasetPtr mask(memory->Create("", grid.columns, grid.rows, 1, GDT_Byte, nullptr));
  double transform[6] = {grid.origin_x, grid.cell_width, 0.0, grid.origin_y, 0.0, -grid.cell_height};
  mask->SetGeoTransform(transform);
  std::vector<std::uint8_t> cells(thickness.size());
  for (std::size_t k = 0; k < cells.size(); ++k) cells[k] = thickness[k] >= threshold ? 1 : 0;
  GDALRasterBand* band = mask->GetRasterBand(1);
  if (band->RasterIO(GF_Write, 0, 0, grid.columns, grid.rows, cells.data(), grid.columns, grid.rows, GDT_Byte, 0, 0) != CE_None)
    throw Error("post: cannot fill the outline mask");
  GDALDriver* driver = GetGDALDriverManager()->GetDriverByName(driver_name);
  if (driver == nullptr) throw Error(std::string("post: GDAL has no ") + driver_name + " driver");
  // A file format is written in memory and published with one checked write; the Memory
  // driver (the union alone is wanted) writes nothing.
  const bool to_file = std::string(driver_name) != "Memory";
  io::MemoryFile staged_in_memory(std::string(".") + driver_name);
  DatasetPtr out(driver->Create(to_file ? staged_in_memory.name().c_str() : "", 0, 0, 0, GDT_Unknown, nullptr));
  if (!out) throw Error("post: cannot create '" + path.string() + "'");
  OGRSpatialReference srs;
  srs.SetAxisMappingStrategy(OAMS_TRADITIONAL_GIS_ORDER);
  if (srs.SetFromUserInput(crs_wkt.c_str()) != OGRERR_NONE) throw InputDataError("post: the particles' CRS is not valid WKT");
  OGRLayer* layer = out->CreateLayer("deposit", &srs, wkbPolygon, nullptr);
  if (layer == nullptr) throw Error("post: cannot create the outline layer in '" + path.string() + "'");
  OGRFieldDefn field("inside", OFTInteger);
  layer->CreateField(&field);
  if (GDALPolygonize(band, band, OGRLayer::ToHandle(layer), 0, nullptr, nullptr, nullptr) != CE_None)
    throw Error("post: polygonize failed for '" + path.string() + "'");
  if (union_wkt != nullptr) {
    OGRMultiPolygon parts;
    layer->ResetReading();
    while (OGRFeature* feature = layer->GetNextFeature()) {
      if (const OGRGeometry* g = feature->GetGeometryRef(); g != nullptr) parts.addGeometry(g);
      OGRFeature::DestroyFeature(feature);
    }
    OGRGeometry* merged = parts.UnionCascaded();
    if (merged == nullptr) throw Error("post: cannot merge the outline polygons");
    char* text = nullptr;
    merged->exportToWkt(&text);
    *union_wkt = text;
    CPLFree(text);
    OGRGeometryFactory::destroyGeometry(merged);
  }
  const auto count = static_cast<std::size_t>(layer->GetFeatureCount());
  out.reset();
  if (to_file) staged_in_memory.publish(path, "outline");
  return count;
}

}  // namespace runout::post
