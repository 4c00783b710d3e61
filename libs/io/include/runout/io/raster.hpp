#pragma once
/// \file
/// Rasters in the project's own type, read and written through GDAL. A Raster is north-up,
/// in a projected metric CRS, with NaN marking NoData cells.

#include <array>
#include <cmath>
#include <cstddef>
#include <filesystem>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace runout::io {

/// Geometry of a north-up grid. Cell (column c, row r) covers
/// [origin_x + c w, origin_x + (c+1) w] x [origin_y - (r+1) h, origin_y - r h]; row 0 is the
/// northernmost. Values are samples at cell centres (GDAL's pixel-is-area convention).
struct GridGeometry {
  int columns = 0;
  int rows = 0;
  double origin_x = 0.0;     ///< west edge [m]
  double origin_y = 0.0;     ///< north edge [m]
  double cell_width = 1.0;   ///< [m], > 0
  double cell_height = 1.0;  ///< [m], > 0

  double centre_x(int column) const { return origin_x + (column + 0.5) * cell_width; }
  double centre_y(int row) const { return origin_y - (row + 0.5) * cell_height; }
  std::size_t cell_count() const { return static_cast<std::size_t>(columns) * static_cast<std::size_t>(rows); }
  std::size_t index(int column, int row) const {
    return static_cast<std::size_t>(row) * static_cast<std::size_t>(columns) + static_cast<std::size_t>(column);
  }
};

/// A single-band raster of elevations or any other scalar field.
struct Raster {
  GridGeometry grid;
  std::string crs_wkt;
  std::vector<float> values;  ///< row-major, grid.cell_count() entries; NaN = NoData

  float at(int column, int row) const { return values[grid.index(column, row)]; }
  bool is_nodata(std::size_t index) const { return std::isnan(values[index]); }
};

/// How to read an elevation raster.
struct RasterReadOptions {
  int band = 1;                     ///< 1-based band number
  std::optional<int> target_epsg;   ///< reproject to this CRS; default: UTM for degrees, else keep
  std::string target_crs_wkt;       ///< reproject to this CRS unless the raster is in it already (wins over target_epsg)
  std::optional<double> target_cell_size_m;  ///< cell size after reprojection; default: GDAL's choice
  /// CRS (WKT) to take a raster without one to be in, as gdal_translate's -a_srs would assign
  /// it; a raster that states its own keeps it. Empty: a raster without a CRS is an error.
  std::string assign_crs_wkt;
  /// The band holds heights (a DEM, a thickness): its unit must be a length, converted to
  /// metres. False: values of any unit, as stored (runout's own speed or pressure rasters).
  bool values_are_heights = true;
};

/// What happened while reading, for the stage summary.
struct RasterProvenance {
  std::string driver;
  std::string source_crs_name;
  std::string crs_name;
  std::optional<int> epsg;
  bool reprojected = false;
  int source_columns = 0;
  int source_rows = 0;
  std::string vertical_unit;         ///< as the file states it ("" if not stated)
  double vertical_scale_to_m = 1.0;  ///< factor applied to the stored values
  std::size_t nodata_cells = 0;      ///< after reprojection
  /// After reprojection: the source's area with valid bilinear samples (the ring through the
  /// centres of the source's second-outermost cells, 8 points a side), in the target CRS.
  /// Outside it the warped grid holds NoData margins that are not holes. Empty if not warped.
  std::vector<std::array<double, 2>> footprint;
  bool crs_assigned = false;         ///< the raster had no CRS and took RasterReadOptions::assign_crs_wkt
  /// A warning when the raster's corners lie outside its CRS's area of use (empty when not).
  std::string area_of_use_warning;
};

/// Registers GDAL's drivers and routes GDAL's own messages away from the terminal (the
/// project reports errors itself, one line each). Safe to call more than once.
void initialise_gdal();

/// The GDAL release the project was built with ("3.6.2"), for `--info`.
std::string gdal_release_name();

/// A GDAL file in memory (`/vsimem/`), unique in this process: GDAL writes there, where a
/// full disk cannot fail it half-way (GDALClose reports nothing), and publish() then writes
/// the bytes out with one checked write. Freed when it goes out of scope.
class MemoryFile {
 public:
  /// \param[in] extension the driver's file ending (".tif", ".gpkg").
  explicit MemoryFile(const std::string& extension);
  ~MemoryFile();
  MemoryFile(const MemoryFile&) = delete;
  MemoryFile& operator=(const MemoryFile&) = delete;
  /// The name to give GDAL.
  const std::string& name() const { return name_; }
  /// Writes the bytes of the (closed) file to `path` and frees them.
  /// \throws Error "WHAT 'PATH': cannot write it (REASON)"; nothing is left at `path`.
  void publish(const std::filesystem::path& path, const std::string& what);

 private:
  std::string name_;
};

/// Reads band `options.band` of any raster GDAL opens, as elevations in metres in a
/// projected metric CRS: a geographic (degree) raster is warped (bilinear) to the UTM zone of
/// its centre or to `target_epsg`; a rotated one is warped north-up.
/// \param[in] role what the file is for ("dem", "top surface"), used in messages.
/// \throws InputDataError naming the role and file: missing, not a raster, no CRS, no
/// georeferencing, band out of range, unknown vertical unit, a non-metric projected CRS.
Raster read_elevation_raster(const std::filesystem::path& path, const std::string& role,
                             const RasterReadOptions& options, RasterProvenance* provenance = nullptr);

/// `source` on `grid` (both in the same CRS) by GDAL's warp with area-weighted averaging
/// (-r average: each target cell the mean of the source cells it overlaps, weighted by the
/// overlap), NaN where no source cell lies. \throws InputDataError if GDAL fails.
std::vector<float> resample_onto_grid(const Raster& source, const GridGeometry& grid);

/// Provenance items of a raster (name, value), written as the GeoTIFF's metadata (gdalinfo's
/// "Metadata:"): the stage and the parameters that made it.
using RasterMetadata = std::vector<std::pair<std::string, std::string>>;

/// Writes bands of the same grid as a Float32 GeoTIFF (NaN written as NoData -9999, DEFLATE),
/// each band's unit type from the bracketed unit its name ends with ("... [kPa]"), the release
/// in TIFFTAG_SOFTWARE and `metadata` as the dataset's metadata items.
/// \throws Error if GDAL cannot write the file.
void write_geotiff(const std::filesystem::path& path, const GridGeometry& grid, const std::string& crs_wkt,
                   const std::vector<const std::vector<float>*>& bands, const std::vector<std::string>& band_names,
                   const RasterMetadata& metadata = {});

}  // namespace runout::io
