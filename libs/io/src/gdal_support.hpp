#pragma once
/// \file
/// GDAL datasets owned as unique_ptrs, closed with GDALClose, and rasters in GDAL's memory
/// (private to io).

#include <gdal_priv.h>

#include <memory>
#include <string>

#include "runout/core/error.hpp"
#include "runout/io/raster.hpp"

namespace runout::io {

struct DatasetCloser {
  void operator()(GDALDataset* dataset) const { GDALClose(dataset); }
};
using DatasetPtr = std::unique_ptr<GDALDataset, DatasetCloser>;

/// A one-band MEM raster of `type` on `grid` holding `cells` (row-major, row 0 north), for a
/// GDAL algorithm to work on. \throws Error naming `what` if GDAL cannot make or fill it.
inline DatasetPtr memory_raster(const GridGeometry& grid, GDALDataType type, const void* cells, const std::string& what) {
  initialise_gdal();
  DatasetPtr raster(GetGDALDriverManager()->GetDriverByName("MEM")->Create("", grid.columns, grid.rows, 1, type, nullptr));
  if (!raster) throw Error(what + ": cannot make a raster in memory");
  double transform[6] = {grid.origin_x, grid.cell_width, 0.0, grid.origin_y, 0.0, -grid.cell_height};
  raster->SetGeoTransform(transform);
  if (raster->GetRasterBand(1)->RasterIO(GF_Write, 0, 0, grid.columns, grid.rows, const_cast<void*>(cells), grid.columns, grid.rows, type,
                                         0, 0) != CE_None)
    throw Error(what + ": cannot fill a raster in memory");
  return raster;
}

}  // namespace runout::io
