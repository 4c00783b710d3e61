#include "runout/io/raster.hpp"

#include <cpl_conv.h>
#include <cpl_error.h>
#include <gdal_priv.h>
#include <gdal_version.h>
#include <gdal_utils.h>
#include <gdalwarper.h>
#include <ogr_spatialref.h>

#include <algorithm>
#include <atomic>
#include <cctype>
#include <cstdio>
#include <memory>

#include "runout/core/error.hpp"
#include "runout/core/files.hpp"
#include "runout/core/machine.hpp"
#include "runout/core/units.hpp"
#include "runout/core/version.hpp"
#include "runout/io/crs.hpp"
#include "crs_support.hpp"
#include "gdal_support.hpp"

namespace runout::io {

namespace fs = std::filesystem;

std::string gdal_release_name() { return GDAL_RELEASE_NAME; }

void initialise_gdal() {
  static const bool done = [] {
    GDALAllRegister();
    CPLSetErrorHandler(CPLQuietErrorHandler);
    return true;
  }();
  (void)done;
}

MemoryFile::MemoryFile(const std::string& extension) {
  static std::atomic<unsigned> counter{0};
  name_ = "/vsimem/runout-" + std::to_string(counter++) + extension;
}

MemoryFile::~MemoryFile() { VSIUnlink(name_.c_str()); }

void MemoryFile::publish(const fs::path& path, const std::string& what) {
  vsi_l_offset length = 0;
  // TRUE: the buffer becomes ours to free, and the memory file is gone.
  GByte* bytes = VSIGetMemFileBuffer(name_.c_str(), &length, TRUE);
  if (bytes == nullptr) throw Error(what + " '" + path.string() + "': GDAL wrote nothing");
  const std::unique_ptr<GByte, decltype(&VSIFree)> owned(bytes, &VSIFree);
  core::write_file(path, std::string_view(reinterpret_cast<const char*>(bytes), static_cast<std::size_t>(length)), what);
}

namespace {

std::string last_gdal_message() {
  const std::string message = CPLGetLastErrorMsg();
  return message.empty() ? "" : " (" + message + ")";
}

/// Metres per unit of a band's stated unit; nullopt when the unit is not understood.
std::optional<double> vertical_scale(std::string unit) {
  std::transform(unit.begin(), unit.end(), unit.begin(), [](unsigned char c) { return std::tolower(c); });
  if (unit.empty() || unit == "m" || unit == "metre" || unit == "meter" || unit == "metres" || unit == "meters")
    return 1.0;
  if (unit == "ft" || unit == "foot" || unit == "feet" || unit == "international foot") return units::kFootInMetres;
  if (unit == "us survey foot" || unit == "us-ft" || unit == "ftus") return units::kUsSurveyFootInMetres;
  return std::nullopt;
}

DatasetPtr warp(GDALDataset* source, const std::string& target_wkt, std::optional<double> cell_size_m,
                const std::string& where) {
  std::vector<std::string> arguments = {"-of", "MEM", "-r", "bilinear", "-ot", "Float32", "-dstnodata", "nan",
                                        "-t_srs", target_wkt};
  if (cell_size_m) {
    arguments.insert(arguments.end(), {"-tr", std::to_string(*cell_size_m), std::to_string(*cell_size_m)});
  }
  std::vector<char*> argv;
  for (auto& argument : arguments) argv.push_back(argument.data());
  argv.push_back(nullptr);
  GDALWarpAppOptions* options = GDALWarpAppOptionsNew(argv.data(), nullptr);
  GDALDatasetH sources[] = {GDALDataset::ToHandle(source)};
  int usage_error = 0;
  GDALDatasetH result = GDALWarp("", nullptr, 1, sources, options, &usage_error);
  GDALWarpAppOptionsFree(options);
  if (result == nullptr) throw InputDataError(where + ": reprojection failed" + last_gdal_message());
  return DatasetPtr(GDALDataset::FromHandle(result));
}

}  // namespace

/// |height| [m] beyond which a raster value is taken for a missing-cell marker, not a height:
/// the Earth's relief spans -11 km to 9 km, and a thickness or a DEM of another body stays well
/// inside 100 km.
constexpr double kLargestPlausibleHeightM = 1e5;

namespace {

/// The CRS to work in, as WKT, or empty to keep the raster's own: never triangulate in
/// degrees, never in feet; a rotated or south-up raster is warped north-up in its own CRS.
std::string working_crs(GDALDataset& dataset, const double transform[6], const std::string& source_wkt, const CrsInfo& source_crs,
                        const RasterReadOptions& options, const std::string& where) {
  std::string target_wkt;
  if (!options.target_crs_wkt.empty()) {
    if (!same_crs(source_wkt, options.target_crs_wkt)) target_wkt = options.target_crs_wkt;
  } else if (options.target_epsg) {
    target_wkt = crs_wkt_from_epsg(*options.target_epsg);
  } else if (source_crs.geographic) {
    const double centre_x = transform[0] + 0.5 * dataset.GetRasterXSize() * transform[1];
    const double centre_y = transform[3] + 0.5 * dataset.GetRasterYSize() * transform[5];
    target_wkt = crs_wkt_from_epsg(utm_epsg_for(centre_x, centre_y));
  } else if (std::abs(source_crs.linear_unit_m - 1.0) > 1e-12) {
    throw InputDataError(where + ": CRS '" + source_crs.name + "' is in " + source_crs.linear_unit_name +
                         "; name a metric CRS with target_epsg to reproject it");
  }
  const bool rotated = transform[2] != 0.0 || transform[4] != 0.0 || transform[5] > 0.0;
  if (rotated && target_wkt.empty()) target_wkt = source_wkt;

  return target_wkt;
}

/// The valid footprint of the raster in the working CRS: a ring through the centres of the
/// second-outermost cells, reprojected. \throws InputDataError if it cannot be reprojected.
std::vector<std::array<double, 2>> reprojected_footprint(GDALDataset& dataset, const double transform[6], const std::string& source_wkt,
                                                         const std::string& target_wkt, const std::string& where) {
  const int columns = dataset.GetRasterXSize(), rows = dataset.GetRasterYSize();
  if (columns < 4 || rows < 4)
    throw InputDataError(where + ": " + std::to_string(columns) + " x " + std::to_string(rows) +
                         " cells is too small to reproject (4 x 4 at least)");
  // Ring through the centres of the second-outermost cells, in pixel/line coordinates.
  constexpr int kPointsPerSide = 8;
  const double p0 = 1.5, p1 = columns - 1.5, l0 = 1.5, l1 = rows - 1.5;
  std::vector<std::array<double, 3>> ring;
  const auto add_side = [&](double pa, double la, double pb, double lb) {
    for (int k = 0; k < kPointsPerSide; ++k) {
      const double t = static_cast<double>(k) / kPointsPerSide;
      const double p = pa + t * (pb - pa), l = la + t * (lb - la);
      ring.push_back({transform[0] + p * transform[1] + l * transform[2], transform[3] + p * transform[4] + l * transform[5], 0.0});
    }
  };
  add_side(p0, l0, p1, l0);
  add_side(p1, l0, p1, l1);
  add_side(p1, l1, p0, l1);
  add_side(p0, l1, p0, l0);
  try {
    CoordinateTransform(source_wkt, target_wkt).apply(ring);
  } catch (const InputDataError& error) {
    throw InputDataError(where + ": cannot be reprojected to '" + describe_crs(target_wkt).name + "' (" + error.what() + ")");
  }
  std::vector<std::array<double, 2>> footprint;
  for (const auto& point : ring) footprint.push_back({point[0], point[1]});
  return footprint;
}

/// gdal_translate with `arguments` into a dataset in memory. \throws InputDataError
/// "FAILURE (GDAL's message)".
DatasetPtr translate_in_memory(GDALDataset* source, std::vector<std::string> arguments, const std::string& failure) {
  arguments.insert(arguments.begin(), {"-of", "MEM"});
  std::vector<char*> argv;
  for (auto& argument : arguments) argv.push_back(argument.data());
  argv.push_back(nullptr);
  GDALTranslateOptions* options = GDALTranslateOptionsNew(argv.data(), nullptr);
  GDALDatasetH result = GDALTranslate("", GDALDataset::ToHandle(source), options, nullptr);
  GDALTranslateOptionsFree(options);
  if (result == nullptr) throw InputDataError(failure + last_gdal_message());
  return DatasetPtr(GDALDataset::FromHandle(result));
}

/// A warning naming where the raster's corners lie outside its CRS's area of use; empty when
/// they lie inside.
/// Refuses a raster whose cells cannot fit in this machine's memory, before any is read: a
/// header of 1e6 x 1e6 cells (a few bytes of ASCII grid, or a 460 kB sparse GeoTIFF) had ended
/// in std::bad_alloc, and a 20000^2 one grew to 7.9 GB first. A cell costs about 16 bytes by
/// the time a stage holds it (the float read, the doubles of a height field or a TIN's grid).
void check_raster_size(GDALDataset& dataset, const std::string& where) {
  constexpr double kBytesPerCell = 16.0;
  const double columns = dataset.GetRasterXSize(), rows = dataset.GetRasterYSize(), need = columns * rows * kBytesPerCell;
  const double memory = core::physical_memory_bytes();
  if (memory > 0.0 && need > 0.8 * memory) {
    char message[320];
    std::snprintf(message, sizeof message,
                  ": %.0f x %.0f cells would need about %.3g GB, more than 80%% of this machine's %.3g GB of memory; crop or coarsen it "
                  "first (gdal_translate -srcwin or -tr)",
                  columns, rows, need / 1e9, memory / 1e9);
    throw InputDataError(where + message);
  }
}

std::string corners_outside_area_of_use(GDALDataset& dataset, const double transform[6], const std::string& wkt, const std::string& where) {
  const double columns = dataset.GetRasterXSize(), rows = dataset.GetRasterYSize();
  const auto corner = [&](double column, double row) {
    return std::array<double, 2>{transform[0] + column * transform[1] + row * transform[2], transform[3] + column * transform[4] + row * transform[5]};
  };
  const std::string warning = outside_area_of_use(wkt, {corner(0, 0), corner(columns, 0), corner(0, rows), corner(columns, rows)});
  return warning.empty() ? warning : where + ": " + warning;
}

/// The requested band warped to `target_wkt` into memory.
DatasetPtr warp_band(GDALDataset* dataset, const RasterReadOptions& options, const std::string& target_wkt, const std::string& where) {
  DatasetPtr warped;
  if (options.band != 1 || dataset->GetRasterCount() != 1) {
    // Warp only the requested band.
    const DatasetPtr single_band = translate_in_memory(dataset, {"-b", std::to_string(options.band)}, where + ": cannot extract band");
    warped = warp(single_band.get(), target_wkt, options.target_cell_size_m, where);
  } else {
    warped = warp(dataset, target_wkt, options.target_cell_size_m, where);
  }
  return warped;
}

/// Reads `band` into `raster.values` in metres (times `scale`), NoData and NaN as NaN, counting
/// them in `report`. \throws InputDataError for a value beyond any height on Earth or a NaN
/// the raster does not declare as NoData.
void read_values_in_metres(GDALRasterBand* band, double scale, Raster& raster, RasterProvenance& report, const std::string& where) {
  int has_nodata = 0;
  const double nodata = band->GetNoDataValue(&has_nodata);
  const float nodata_float = static_cast<float>(nodata);
  const float scale_to_m = static_cast<float>(scale);
  // Plausibility: a NaN the raster does not declare as NoData, or a value
  // beyond any height on Earth (1e30 for a missing cell), would silently drop or distort cells.
  const bool nan_declared = has_nodata && std::isnan(nodata);
  std::size_t undeclared_nan = 0;
  for (std::size_t k = 0; k < raster.values.size(); ++k) {
    float& value = raster.values[k];
    if (!std::isfinite(value) || (has_nodata && (value == nodata_float || static_cast<double>(value) == nodata))) {
      if (std::isnan(value) && !nan_declared) ++undeclared_nan;
      value = std::numeric_limits<float>::quiet_NaN();
      ++report.nodata_cells;
    } else {
      value *= scale_to_m;
      if (std::abs(value) > kLargestPlausibleHeightM) {
        const std::size_t column = k % static_cast<std::size_t>(raster.grid.columns), row = k / static_cast<std::size_t>(raster.grid.columns);
        throw InputDataError(where + ": cell (column " + std::to_string(column) + ", row " + std::to_string(row) + ") holds " +
                             std::to_string(value) + " m, beyond any height on Earth; declare the raster's NoData value " +
                             "(gdal_edit.py -a_nodata) if it marks missing cells");
      }
    }
  }
  if (undeclared_nan > 0)
    throw InputDataError(where + ": " + std::to_string(undeclared_nan) + " cells are NaN but the raster declares no NoData " +
                         "value; declare NaN as NoData (gdal_edit.py -a_nodata nan) if they mark missing cells, or fill them");
}

}  // namespace

Raster read_elevation_raster(const fs::path& path, const std::string& role, const RasterReadOptions& options,
                             RasterProvenance* provenance) {
  initialise_gdal();
  const std::string where = role + " '" + path.string() + "'";
  std::error_code code;
  if (!fs::exists(path, code)) throw InputDataError(where + ": " + core::not_found(path));
  if (fs::is_directory(path, code) && path.extension() != ".gdb")
    throw InputDataError(where + ": is a folder, not a raster file");
  DatasetPtr dataset(GDALDataset::Open(path.c_str(), GDAL_OF_RASTER | GDAL_OF_READONLY));
  if (!dataset) throw InputDataError(where + ": not a raster GDAL can read" + last_gdal_message());
  check_raster_size(*dataset, where);
  if (dataset->GetRasterCount() < options.band || options.band < 1)
    throw InputDataError(where + ": has " + std::to_string(dataset->GetRasterCount()) + " band(s), band " +
                         std::to_string(options.band) + " requested");
  double transform[6];
  if (dataset->GetGeoTransform(transform) != CE_None)
    throw InputDataError(where + ": has no georeferencing (geotransform)");
  const FileCrs file = file_crs(dataset->GetSpatialRef(), options.assign_crs_wkt, where);
  const std::string& source_wkt = file.wkt;
  // Assigned as gdal_translate -a_srs does, on a copy in memory: setting it on the dataset
  // itself could leave an .aux.xml beside the user's file.
  if (file.assigned) dataset = translate_in_memory(dataset.get(), {"-a_srs", source_wkt}, where + ": cannot assign it a CRS");
  const CrsInfo source_crs = describe_crs(source_wkt);
  if (!source_crs.geographic && !source_crs.projected)
    throw InputDataError(where + ": CRS '" + source_crs.name + "' is neither projected nor geographic");

  GDALRasterBand* source_band = dataset->GetRasterBand(options.band);
  const auto scale = options.values_are_heights ? vertical_scale(source_band->GetUnitType()) : std::optional<double>(1.0);
  if (!scale)
    throw InputDataError(where + ": vertical unit '" + std::string(source_band->GetUnitType()) +
                         "' is not understood (metres or feet expected)");

  RasterProvenance report;
  report.driver = dataset->GetDriverName();
  report.source_crs_name = source_crs.name;
  report.source_columns = dataset->GetRasterXSize();
  report.source_rows = dataset->GetRasterYSize();
  report.vertical_unit = source_band->GetUnitType();
  report.vertical_scale_to_m = *scale;
  report.crs_assigned = file.assigned;
  report.area_of_use_warning = corners_outside_area_of_use(*dataset, transform, source_wkt, where);

  std::string target_wkt = working_crs(*dataset, transform, source_wkt, source_crs, options, where);
  if (!target_wkt.empty()) report.footprint = reprojected_footprint(*dataset, transform, source_wkt, target_wkt, where);

  DatasetPtr warped;
  GDALDataset* working = dataset.get();
  int working_band = options.band;
  if (!target_wkt.empty()) {
    warped = warp_band(dataset.get(), options, target_wkt, where);
    working = warped.get();
    working_band = 1;
    report.reprojected = true;
    if (working->GetGeoTransform(transform) != CE_None) throw InputDataError(where + ": reprojection lost georeferencing");
  }

  Raster raster;
  raster.grid.columns = working->GetRasterXSize();
  raster.grid.rows = working->GetRasterYSize();
  raster.grid.origin_x = transform[0];
  raster.grid.origin_y = transform[3];
  raster.grid.cell_width = transform[1];
  raster.grid.cell_height = -transform[5];
  if (!(raster.grid.cell_width > 0) || !(raster.grid.cell_height > 0))
    throw InputDataError(where + ": geotransform has non-positive cell size");
  raster.crs_wkt = target_wkt.empty() ? source_wkt : target_wkt;
  raster.values.resize(raster.grid.cell_count());
  GDALRasterBand* band = working->GetRasterBand(working_band);
  if (band->RasterIO(GF_Read, 0, 0, raster.grid.columns, raster.grid.rows, raster.values.data(), raster.grid.columns,
                     raster.grid.rows, GDT_Float32, 0, 0) != CE_None)
    throw InputDataError(where + ": cannot read band " + std::to_string(options.band) + last_gdal_message());
  read_values_in_metres(band, *scale, raster, report, where);
  const CrsInfo working_crs = describe_crs(raster.crs_wkt);
  report.crs_name = working_crs.name;
  report.epsg = working_crs.epsg;
  if (provenance != nullptr) *provenance = report;
  return raster;
}

namespace {

/// The unit a band's description ends with in brackets ("deposit thickness [m]" -> "m"), for
/// GDAL's unit type; empty without one.
std::string unit_of(const std::string& description) {
  const auto open = description.rfind('['), close = description.rfind(']');
  if (open == std::string::npos || close == std::string::npos || close < open) return {};
  return description.substr(open + 1, close - open - 1);
}

}  // namespace

void write_geotiff(const fs::path& path, const GridGeometry& grid, const std::string& crs_wkt,
                   const std::vector<const std::vector<float>*>& bands, const std::vector<std::string>& band_names,
                   const RasterMetadata& metadata) {
  initialise_gdal();
  CPLErrorReset();
  GDALDriver* driver = GetGDALDriverManager()->GetDriverByName("GTiff");
  if (driver == nullptr) throw Error("geotiff: GDAL has no GTiff driver");
  const char* const creation_options[] = {"COMPRESS=DEFLATE", "TILED=YES", nullptr};
  MemoryFile memory(".tif");
  DatasetPtr dataset(driver->Create(memory.name().c_str(), grid.columns, grid.rows, static_cast<int>(bands.size()),
                                    GDT_Float32, const_cast<char**>(creation_options)));
  if (!dataset) throw Error("geotiff '" + path.string() + "': cannot create" + last_gdal_message());
  double transform[6] = {grid.origin_x, grid.cell_width, 0.0, grid.origin_y, 0.0, -grid.cell_height};
  dataset->SetGeoTransform(transform);
  OGRSpatialReference reference;
  reference.importFromWkt(crs_wkt.c_str());
  dataset->SetSpatialRef(&reference);
  // Provenance a GIS shows (gdalinfo's TIFFTAG_SOFTWARE): the release, not the commit, so that a
  // raster's bytes stay those of its content between builds of one release.
  dataset->SetMetadataItem("TIFFTAG_SOFTWARE", (std::string("runout ") + version()).c_str());
  for (const auto& [name, value] : metadata) dataset->SetMetadataItem(name.c_str(), value.c_str());
  constexpr float kNodata = -9999.0f;
  std::vector<float> buffer(grid.cell_count());
  for (std::size_t b = 0; b < bands.size(); ++b) {
    const auto& values = *bands[b];
    for (std::size_t i = 0; i < buffer.size(); ++i) buffer[i] = std::isfinite(values[i]) ? values[i] : kNodata;
    GDALRasterBand* band = dataset->GetRasterBand(static_cast<int>(b) + 1);
    band->SetNoDataValue(kNodata);
    if (b < band_names.size()) {
      band->SetDescription(band_names[b].c_str());
      if (const std::string unit = unit_of(band_names[b]); !unit.empty()) band->SetUnitType(unit.c_str());
    }
    if (band->RasterIO(GF_Write, 0, 0, grid.columns, grid.rows, buffer.data(), grid.columns, grid.rows, GDT_Float32,
                       0, 0) != CE_None)
      throw Error("geotiff '" + path.string() + "': cannot write" + last_gdal_message());
  }
  dataset.reset();
  if (CPLGetLastErrorType() == CE_Failure) throw Error("geotiff '" + path.string() + "': write failed" + last_gdal_message());
  memory.publish(path, "geotiff");
}

namespace {

/// A Float32 dataset in memory holding `values` on `grid` in `crs_wkt`, NaN as NoData.
DatasetPtr memory_dataset(const GridGeometry& grid, const std::string& crs_wkt, const float* values, const std::string& where) {
  GDALDriver* driver = GetGDALDriverManager()->GetDriverByName("MEM");
  if (driver == nullptr) throw Error(where + ": GDAL has no MEM driver");
  DatasetPtr dataset(driver->Create("", grid.columns, grid.rows, 1, GDT_Float32, nullptr));
  if (!dataset) throw InputDataError(where + ": cannot make a dataset in memory" + last_gdal_message());
  double transform[6] = {grid.origin_x, grid.cell_width, 0.0, grid.origin_y, 0.0, -grid.cell_height};
  dataset->SetGeoTransform(transform);
  OGRSpatialReference reference;
  reference.importFromWkt(crs_wkt.c_str());
  dataset->SetSpatialRef(&reference);
  GDALRasterBand* band = dataset->GetRasterBand(1);
  band->SetNoDataValue(std::numeric_limits<double>::quiet_NaN());
  if (values != nullptr &&
      band->RasterIO(GF_Write, 0, 0, grid.columns, grid.rows, const_cast<float*>(values), grid.columns, grid.rows, GDT_Float32, 0, 0) !=
          CE_None)
    throw InputDataError(where + ": cannot fill a dataset in memory" + last_gdal_message());
  return dataset;
}

}  // namespace

std::vector<float> resample_onto_grid(const Raster& source, const GridGeometry& grid) {
  initialise_gdal();
  const std::string where = "resampling";
  const DatasetPtr from = memory_dataset(source.grid, source.crs_wkt, source.values.data(), where);
  DatasetPtr onto = memory_dataset(grid, source.crs_wkt, nullptr, where);
  GDALRasterBand* band = onto->GetRasterBand(1);
  band->Fill(std::numeric_limits<double>::quiet_NaN());
  std::vector<std::string> arguments = {"-r", "average", "-srcnodata", "nan", "-dstnodata", "nan"};
  std::vector<char*> argv;
  for (auto& argument : arguments) argv.push_back(argument.data());
  argv.push_back(nullptr);
  GDALWarpAppOptions* options = GDALWarpAppOptionsNew(argv.data(), nullptr);
  GDALDatasetH sources[] = {GDALDataset::ToHandle(from.get())};
  int usage_error = 0;
  GDALDatasetH result = GDALWarp(nullptr, GDALDataset::ToHandle(onto.get()), 1, sources, options, &usage_error);
  GDALWarpAppOptionsFree(options);
  if (result == nullptr) throw InputDataError(where + ": GDAL's warp failed" + last_gdal_message());
  std::vector<float> values(grid.cell_count());
  if (band->RasterIO(GF_Read, 0, 0, grid.columns, grid.rows, values.data(), grid.columns, grid.rows, GDT_Float32, 0, 0) != CE_None)
    throw InputDataError(where + ": cannot read the resampled grid" + last_gdal_message());
  return values;
}

}  // namespace runout::io
