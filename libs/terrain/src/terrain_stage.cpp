#include "runout/terrain/terrain_stage.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <limits>
#include <optional>
#include <sstream>

#include "runout/core/error.hpp"
#include "runout/core/output_folder.hpp"
#include "runout/core/version.hpp"
#include "runout/io/crs.hpp"
#include "runout/io/raster.hpp"
#include "runout/io/terrain_file.hpp"
#include "runout/io/vector.hpp"
#include "runout/io/vtk_writer.hpp"
#include "runout/terrain/nodata.hpp"
#include "runout/terrain/polygon.hpp"
#include "runout/terrain/tin_builder.hpp"

namespace runout::terrain {

namespace {

namespace fs = std::filesystem;
using core::OptionType;
using nlohmann::json;

core::OptionSet declare_options() {
  core::OptionSet options("terrain");
  options.add("output", OptionType::path, "Output folder (created if missing)").set_required();
  options.add("dem", OptionType::path, "Elevation raster, any format GDAL reads (GeoTIFF, ESRI ASCII grid, ...)");
  options.add("dem_band", OptionType::integer, "Band of the DEM to read (1-based)").set_default(1).set_minimum(1);
  options.add("target_epsg", OptionType::integer,
              "Metric CRS to work in; default: the DEM's own if projected, the UTM zone of its centre if in degrees")
      .set_minimum(1024);
  options.add("cell_size_m", OptionType::number, "Cell size of the reprojected DEM [m]; default: GDAL's choice")
      .set_minimum(0.0, true);
  options.add("contours", OptionType::path, "Contour lines, any vector format OGR reads (Shapefile, GeoJSON, GPKG, KML)");
  options.add("contour_layer", OptionType::string, "Layer of the contour file; default: its only layer");
  options.add("contour_elevation_field", OptionType::string, "Numeric attribute holding each contour's elevation [m]");
  options.add("spot_heights", OptionType::path, "Surveyed points (vector file)");
  options.add("spot_height_field", OptionType::string,
              "Attribute holding each spot height's elevation [m]; default: the points' Z");
  options.add("breaklines", OptionType::path,
              "Breaklines (vector lines) kept as triangle edges; Z from the geometry, or from the DEM if 2D");
  options.add("aoi", OptionType::path, "Area-of-interest polygon(s) that clip the terrain");
  options.add("refine", OptionType::path, "Polygon(s) where the terrain must follow the DEM more closely");
  options.add("tolerance_m", OptionType::number, "Largest vertical error of the TIN against every DEM cell centre [m]")
      .set_default(0.5)
      .set_minimum(0.0, true);
  options.add("refine_tolerance_m", OptionType::number, "Vertical tolerance inside the refine polygons [m]")
      .set_minimum(0.0, true);
  options.add("nodata_max_hole_cells", OptionType::integer, "Largest NoData hole (4-connected cells) that is filled")
      .set_default(100)
      .set_minimum(0);
  options.add("nodata_max_fraction", OptionType::number, "Largest share of NoData cells in the area of interest")
      .set_default(0.5)
      .set_minimum(0.0)
      .set_maximum(1.0);
  options.add("write_raster", OptionType::boolean,
              "Also write the TIN resampled on the DEM grid and its error (terrain_tin.tif)")
      .set_default(true);
  return options;
}

/// Removes repeated consecutive points (in xy); true if at least two distinct points remain.
bool tidy(std::vector<std::array<double, 3>>& points) {
  points.erase(std::unique(points.begin(), points.end(),
                           [](const auto& a, const auto& b) { return a[0] == b[0] && a[1] == b[1]; }),
               points.end());
  return points.size() >= 2;
}

struct Bounds {
  double min_x = std::numeric_limits<double>::infinity(), min_y = min_x;
  double max_x = -min_x, max_y = -min_x;
  void add(double x, double y) {
    min_x = std::min(min_x, x);
    min_y = std::min(min_y, y);
    max_x = std::max(max_x, x);
    max_y = std::max(max_y, y);
  }
  bool empty() const { return !(min_x <= max_x); }
};

/// The checks across options that need no input file: a DEM or contours, what contours and
/// refinement need, and a working CRS in metres. `pipeline validate` runs them for every
/// stage before the first one starts.
/// \param[in] config the options with their defaults. \throws ConfigError naming the key.
void check_option_combinations(const json& config, const std::string& where) {
  const auto dem_path = core::optional_text(config, "dem");
  const auto contours_path = core::optional_text(config, "contours");
  const auto refine_path = core::optional_text(config, "refine");
  if (!dem_path && !contours_path) throw ConfigError(where + ": give a dem, contours, or both");
  if (contours_path && !config.contains("contour_elevation_field"))
    throw ConfigError(where + ": /contour_elevation_field: required with contours");
  if (refine_path && !config.contains("refine_tolerance_m"))
    throw ConfigError(where + ": /refine_tolerance_m: required with refine");
  if (refine_path && !dem_path) throw ConfigError(where + ": /refine: needs a dem (tolerances apply to DEM cells)");
  if (config.contains("refine_tolerance_m") && !refine_path)
    throw ConfigError(where + ": /refine_tolerance_m: given without a refine polygon");
  if (config.contains("cell_size_m") && !dem_path) throw ConfigError(where + ": /cell_size_m: needs a dem");
  if (config.contains("target_epsg")) {
    // Every later stage measures in metres (dx, depths, speeds): a CRS in degrees or feet
    // would make a 20 m spacing 20 degrees (a fill of 66 million particles weighing a kilogram).
    const int code = config.at("target_epsg").get<int>();
    const io::CrsInfo info = io::describe_crs(io::crs_wkt_from_epsg(code));
    if (!info.projected || std::abs(info.linear_unit_m - 1.0) > 1e-12)
      throw ConfigError(where + ": /target_epsg: EPSG:" + std::to_string(code) + " '" + info.name + "' is " +
                        (info.geographic ? std::string("in degrees") : "in " + info.linear_unit_name) +
                        "; runout works in metres: give a projected CRS in metres, such as the site's UTM zone (EPSG:326zz north, "
                        "327zz south)");
  }
}

class TerrainStage final : public core::Stage {
 public:
  TerrainStage() : options_(declare_options()) {}
  std::string name() const override { return "terrain"; }
  std::string description() const override {
    return "DEM and/or contour lines -> error-bounded triangulated terrain (HDF5, VTP, GeoTIFF check, terrain.json)";
  }
  const core::OptionSet& options() const override { return options_; }
  void check_configuration(const json& config, const std::string& source) const override {
    check_option_combinations(options_.validate(config, source), source + ": terrain");
  }
  json run(const json& raw_config, core::RunContext& context) const override;

 private:
  core::OptionSet options_;
};

/// |elevation| [m] beyond which a contour or spot height is a missing-value marker, not a
/// height (the raster reader's bound: the Earth's relief spans -11 km to 9 km).
constexpr double kLargestPlausibleHeightM = 1e5;

json TerrainStage::run(const json& raw_config, core::RunContext& context) const {
  core::Log& log = context.log;
  const auto start = std::chrono::steady_clock::now();
  const json config = options_.validate(raw_config, context.config_source);
  const std::string where = context.config_source + ": terrain";

  // ---- 1. The configuration as a whole (also what `pipeline validate` checks). -----------
  check_option_combinations(config, where);
  const auto dem_path = core::optional_text(config, "dem");
  const auto contours_path = core::optional_text(config, "contours");
  const auto refine_path = core::optional_text(config, "refine");
  const double tolerance_m = config.at("tolerance_m").get<double>();
  const double refine_tolerance_m = config.value("refine_tolerance_m", tolerance_m);
  const fs::path output = config.at("output").get<std::string>();

  json inputs = json::object();

  // ---- 2. Read and check every input before any work. -------------------------------------
  std::optional<io::Raster> dem;
  io::RasterProvenance dem_report;
  std::string crs_wkt;
  if (dem_path) {
    io::RasterReadOptions read_options;
    read_options.band = config.at("dem_band").get<int>();
    if (config.contains("target_epsg")) read_options.target_epsg = config.at("target_epsg").get<int>();
    if (config.contains("cell_size_m")) read_options.target_cell_size_m = config.at("cell_size_m").get<double>();
    dem = io::read_elevation_raster(*dem_path, "dem", read_options, &dem_report);
    if (dem->grid.cell_count() >= std::numeric_limits<std::uint32_t>::max())
      throw InputDataError("dem '" + *dem_path + "': more than 4.29e9 cells");
    crs_wkt = dem->crs_wkt;
    if (dem_report.reprojected)
      log.debug("terrain: DEM reprojected from '" + dem_report.source_crs_name + "' to '" + dem_report.crs_name + "'");
    inputs["dem"] = {{"path", *dem_path},
                     {"driver", dem_report.driver},
                     {"band", read_options.band},
                     {"source_crs", dem_report.source_crs_name},
                     {"source_size", {dem_report.source_columns, dem_report.source_rows}},
                     {"reprojected", dem_report.reprojected},
                     {"size", {dem->grid.columns, dem->grid.rows}},
                     {"cell_size_m", {dem->grid.cell_width, dem->grid.cell_height}},
                     {"vertical_unit", dem_report.vertical_unit.empty() ? "not stated (taken as metres)" : dem_report.vertical_unit},
                     {"nodata_cells", dem_report.nodata_cells}};
  }

  std::vector<ConstraintLine> constraints;
  std::vector<std::vector<std::array<double, 2>>> contour_lines_2d;
  std::vector<double> contour_heights;
  if (contours_path) {
    io::VectorReadOptions read_options;
    read_options.layer = config.value("contour_layer", std::string());
    read_options.value_field = config.at("contour_elevation_field").get<std::string>();
    io::VectorData contours = io::read_vector(*contours_path, "contours", read_options);
    if (crs_wkt.empty()) {
      // Contours alone: work in their CRS if metric, else in the UTM zone of their centre.
      const io::CrsInfo info = io::describe_crs(contours.crs_wkt);
      if (config.contains("target_epsg")) {
        crs_wkt = io::crs_wkt_from_epsg(config.at("target_epsg").get<int>());
      } else if (info.geographic) {
        Bounds bounds;
        for (const auto& feature : contours.features)
          for (const auto& part : feature.parts)
            for (const auto& p : part) bounds.add(p[0], p[1]);
        const io::CoordinateTransform to_lonlat(contours.crs_wkt, io::crs_wkt_from_epsg(4326));
        const auto centre = to_lonlat.apply(0.5 * (bounds.min_x + bounds.max_x), 0.5 * (bounds.min_y + bounds.max_y));
        crs_wkt = io::crs_wkt_from_epsg(io::utm_epsg_for(centre[0], centre[1]));
      } else if (info.projected && std::abs(info.linear_unit_m - 1.0) < 1e-12) {
        crs_wkt = contours.crs_wkt;
      } else {
        throw InputDataError("contours '" + *contours_path + "': CRS '" + info.name +
                             "' is not metric; name one with target_epsg");
      }
    }
    if (!io::same_crs(contours.crs_wkt, crs_wkt)) {
      const io::CoordinateTransform transform(contours.crs_wkt, crs_wkt);
      for (auto& feature : contours.features)
        for (auto& part : feature.parts) transform.apply(part);
    }
    std::size_t degenerate = 0, vertex_count = 0;
    for (auto& feature : contours.features) {
      if (feature.kind == io::GeometryKind::point)
        throw InputDataError("contours '" + *contours_path + "': feature " + std::to_string(feature.feature_id) +
                             " is a point, not a line");
      if (!std::isfinite(*feature.value))
        throw InputDataError("contours '" + *contours_path + "': feature " + std::to_string(feature.feature_id) +
                             " has a non-finite elevation");
      if (std::abs(*feature.value) > kLargestPlausibleHeightM)
        throw InputDataError("contours '" + *contours_path + "': feature " + std::to_string(feature.feature_id) + " has the elevation " +
                             std::to_string(*feature.value) + " m, beyond any height on Earth (a missing-value marker?)");
      for (auto& part : feature.parts) {
        for (auto& point : part) point[2] = *feature.value;
        if (!tidy(part)) {
          ++degenerate;
          continue;
        }
        vertex_count += part.size();
        std::vector<std::array<double, 2>> flat;
        for (const auto& point : part) flat.push_back({point[0], point[1]});
        contour_lines_2d.push_back(std::move(flat));
        contour_heights.push_back(*feature.value);
        constraints.push_back({part, VertexSource::contour, feature.feature_id});
      }
    }
    if (const auto crossing = find_crossing(contour_lines_2d)) {
      const auto& a = constraints[crossing->first_line];
      const auto& b = constraints[crossing->second_line];
      std::ostringstream message;
      message.precision(10);
      message << "contours '" << *contours_path << "': ";
      if (crossing->first_line == crossing->second_line)
        message << "feature " << a.feature_id << " (z = " << a.points[0][2] << ") crosses itself";
      else
        message << "feature " << a.feature_id << " (z = " << a.points[0][2] << ") crosses feature " << b.feature_id
                << " (z = " << b.points[0][2] << ")";
      message << " near (" << crossing->near[0] << ", " << crossing->near[1] << ")";
      throw InputDataError(message.str());
    }
    if (degenerate > 0) log.warning("terrain: " + std::to_string(degenerate) + " contour part(s) with fewer than two distinct points ignored");
    inputs["contours"] = {{"path", *contours_path},
                          {"layer", contours.layer_name},
                          {"elevation_field", read_options.value_field},
                          {"lines", contour_lines_2d.size()},
                          {"vertices", vertex_count},
                          {"degenerate_parts_ignored", degenerate}};
  }

  std::vector<std::array<double, 3>> spot_heights;
  if (const auto path = core::optional_text(config, "spot_heights")) {
    io::VectorReadOptions read_options;
    read_options.value_field = config.value("spot_height_field", std::string());
    read_options.target_crs_wkt = crs_wkt;
    const io::VectorData data = io::read_vector(*path, "spot_heights", read_options);
    for (const auto& feature : data.features) {
      if (feature.kind != io::GeometryKind::point)
        throw InputDataError("spot_heights '" + *path + "': feature " + std::to_string(feature.feature_id) + " is not a point");
      if (!feature.value && !feature.has_z)
        throw InputDataError("spot_heights '" + *path + "': feature " + std::to_string(feature.feature_id) +
                             " has no Z; name spot_height_field");
      for (const auto& part : feature.parts) {
        auto point = part[0];
        if (feature.value) point[2] = *feature.value;
        if (!std::isfinite(point[2]) || std::abs(point[2]) > kLargestPlausibleHeightM)
          throw InputDataError("spot_heights '" + *path + "': feature " + std::to_string(feature.feature_id) + " has the height " +
                               std::to_string(point[2]) + " m, not finite or beyond any height on Earth");
        spot_heights.push_back(point);
      }
    }
    inputs["spot_heights"] = {{"path", *path}, {"points", spot_heights.size()}};
  }

  std::vector<ConstraintLine> breaklines;
  if (const auto path = core::optional_text(config, "breaklines")) {
    io::VectorReadOptions read_options;
    read_options.target_crs_wkt = crs_wkt;
    const io::VectorData data = io::read_vector(*path, "breaklines", read_options);
    for (const auto& feature : data.features) {
      if (feature.kind == io::GeometryKind::point)
        throw InputDataError("breaklines '" + *path + "': feature " + std::to_string(feature.feature_id) + " is a point");
      if (!feature.has_z && !dem)
        throw InputDataError("breaklines '" + *path + "': feature " + std::to_string(feature.feature_id) +
                             " has no Z and there is no DEM to take it from");
      for (auto part : feature.parts) {
        if (!tidy(part)) continue;
        if (!feature.has_z)  // heights come from the DEM once it is in the local frame
          for (auto& point : part) point[2] = std::numeric_limits<double>::quiet_NaN();
        breaklines.push_back({part, VertexSource::breakline, feature.feature_id});
      }
    }
    inputs["breaklines"] = {{"path", *path}, {"lines", breaklines.size()}};
  }

  std::vector<Ring> aoi_rings, refine_rings;
  if (const auto path = core::optional_text(config, "aoi")) {
    aoi_rings = read_polygon_rings(*path, "aoi", crs_wkt);
    inputs["aoi"] = {{"path", *path}, {"rings", aoi_rings.size()}, {"area_m2", PolygonSet(aoi_rings).area()}};
  }
  if (refine_path) {
    refine_rings = read_polygon_rings(*refine_path, "refine", crs_wkt);
    inputs["refine"] = {{"path", *refine_path}, {"rings", refine_rings.size()}, {"area_m2", PolygonSet(refine_rings).area()}};
  }

  // ---- 3. One local frame: world minus an origin rounded to 100 m keeps doubles precise. ---
  Bounds bounds;
  if (dem) {
    bounds.add(dem->grid.origin_x, dem->grid.origin_y - dem->grid.rows * dem->grid.cell_height);
    bounds.add(dem->grid.origin_x + dem->grid.columns * dem->grid.cell_width, dem->grid.origin_y);
  }
  for (const auto& line : constraints)
    for (const auto& p : line.points) bounds.add(p[0], p[1]);
  const std::array<double, 3> origin = {100.0 * std::floor(bounds.min_x / 100.0), 100.0 * std::floor(bounds.min_y / 100.0), 0.0};
  const auto shift_ring = [&](Ring& ring) {
    for (auto& p : ring) {
      p[0] -= origin[0];
      p[1] -= origin[1];
    }
  };
  const auto shift_points = [&](std::vector<std::array<double, 3>>& points) {
    for (auto& p : points) {
      p[0] -= origin[0];
      p[1] -= origin[1];
    }
  };
  for (auto& line : constraints) shift_points(line.points);
  for (auto& line : breaklines) shift_points(line.points);
  shift_points(spot_heights);
  for (auto& ring : aoi_rings) shift_ring(ring);
  for (auto& ring : refine_rings) shift_ring(ring);

  TinBuildInput build;
  build.tolerance_m = tolerance_m;
  build.refine_tolerance_m = refine_tolerance_m;
  build.spot_heights = spot_heights;
  json nodata_summary = nullptr;
  std::vector<std::uint8_t> filled;
  if (dem) {
    dem->grid.origin_x -= origin[0];
    dem->grid.origin_y -= origin[1];
    const auto& grid = dem->grid;
    // The domain: the AOI; else the valid footprint of a reprojected DEM; else all cell centres.
    if (!aoi_rings.empty()) {
      build.domain_rings = aoi_rings;
    } else if (!dem_report.footprint.empty()) {
      Ring footprint = dem_report.footprint;
      shift_ring(footprint);
      build.domain_rings = {footprint};
    } else {
      const double x0 = grid.centre_x(0), x1 = grid.centre_x(grid.columns - 1);
      const double y0 = grid.centre_y(grid.rows - 1), y1 = grid.centre_y(0);
      build.domain_rings = {{{x0, y0}, {x1, y0}, {x1, y1}, {x0, y1}}};
    }
    build.cell_class.assign(grid.cell_count(), 0);
    if (aoi_rings.empty() && dem_report.footprint.empty())
      std::fill(build.cell_class.begin(), build.cell_class.end(), static_cast<std::uint8_t>(CellClass::base));
    else
      PolygonSet(build.domain_rings).rasterise(grid, build.cell_class, static_cast<std::uint8_t>(CellClass::base));
    if (!refine_rings.empty()) {
      std::vector<std::uint8_t> refine_mask(grid.cell_count(), 0);
      PolygonSet(refine_rings).rasterise(grid, refine_mask, 1);
      std::size_t refined = 0;
      for (std::size_t i = 0; i < grid.cell_count(); ++i) {
        if (refine_mask[i] && build.cell_class[i]) {
          build.cell_class[i] = static_cast<std::uint8_t>(CellClass::refined);
          ++refined;
        }
      }
      if (refined == 0) throw InputDataError("refine '" + *refine_path + "': covers no DEM cell of the terrain");
      inputs["refine"]["cells"] = refined;
    }
    NodataPolicy policy;
    policy.max_hole_cells = config.at("nodata_max_hole_cells").get<std::size_t>();
    policy.max_nodata_fraction = config.at("nodata_max_fraction").get<double>();
    const NodataReport report = fill_nodata_holes(*dem, build.cell_class, policy, filled, "dem '" + *dem_path + "'");
    nodata_summary = {{"domain_cells", report.region_cells},
                      {"nodata_cells", report.nodata_cells},
                      {"holes_filled", report.holes_filled},
                      {"cells_filled", report.cells_filled},
                      {"largest_hole_cells", report.largest_hole_cells},
                      {"fill_method", "Laplace (harmonic) interpolation from the hole's valid neighbours"}};
    if (report.holes_filled > 0)
      log.info("terrain: filled " + std::to_string(report.holes_filled) + " NoData hole(s), " +
               std::to_string(report.cells_filled) + " cells (largest " + std::to_string(report.largest_hole_cells) + ")");
    for (auto& line : breaklines)
      for (auto& p : line.points)
        if (std::isnan(p[2])) p[2] = sample_bilinear(*dem, p[0], p[1]);
    build.dem = &*dem;
    build.cell_filled = filled;
  } else {
    build.domain_rings = aoi_rings;
  }
  build.constraints = constraints;
  build.constraints.insert(build.constraints.end(), breaklines.begin(), breaklines.end());
  for (const auto& line : build.constraints)
    for (const auto& p : line.points)
      if (!std::isfinite(p[2]))
        throw InputDataError("terrain: " + std::string(line.source == VertexSource::breakline ? "breakline" : "contour") +
                             " feature " + std::to_string(line.feature_id) + " has a vertex without height (outside the DEM?)");

  // ---- 4. Work. --------------------------------------------------------------------------
  {
    std::ostringstream message;
    message << "terrain: building TIN ";
    if (dem) message << "within " << tolerance_m << " m of the DEM (" << dem->grid.columns << " x " << dem->grid.rows << " cells)";
    else message << "from " << constraints.size() << " contour lines";
    log.debug(message.str());
  }
  TinBuildResult result = build_tin(build, log);
  result.mesh.origin = origin;
  result.mesh.crs_wkt = crs_wkt;
  const TinBuildStatistics& stats = result.statistics;
  if (dem && stats.max_error_ratio > 1.0 + 1e-9) {
    std::ostringstream message;
    message << "terrain: error bound not met (max error/tolerance " << stats.max_error_ratio << ")";
    throw Error(message.str());
  }

  Bounds mesh_bounds;
  double min_z = std::numeric_limits<double>::infinity(), max_z = -min_z, area = 0.0;
  for (const auto& v : result.mesh.vertices) {
    mesh_bounds.add(v[0] + origin[0], v[1] + origin[1]);
    min_z = std::min(min_z, v[2]);
    max_z = std::max(max_z, v[2]);
  }
  for (const auto& t : result.mesh.triangles) {
    const auto& a = result.mesh.vertices[t[0]];
    const auto& b = result.mesh.vertices[t[1]];
    const auto& c = result.mesh.vertices[t[2]];
    area += 0.5 * ((b[0] - a[0]) * (c[1] - a[1]) - (c[0] - a[0]) * (b[1] - a[1]));
  }

  // ---- 5. Write everything under temporary names, then rename. --------------------------
  core::OutputFolder folder(output);
  log.attach_file(folder.stage("terrain.log").string());
  io::write_terrain_hdf5(folder.stage("terrain.h5"), result.mesh, version_line());
  io::write_vtp(folder.stage("terrain.vtp"), result.mesh);
  if (dem && config.at("write_raster").get<bool>()) {
    std::vector<float> error(dem->values.size(), std::numeric_limits<float>::quiet_NaN());
    for (std::size_t i = 0; i < error.size(); ++i)
      if (!filled[i] && build.cell_class[i]) error[i] = result.tin_at_cells[i] - dem->values[i];
    io::GridGeometry world_grid = dem->grid;
    world_grid.origin_x += origin[0];
    world_grid.origin_y += origin[1];
    io::write_geotiff(folder.stage("terrain_tin.tif"), world_grid, crs_wkt, {&result.tin_at_cells, &error},
                      {"tin_elevation_m", "tin_minus_dem_m"});
  }
  const io::CrsInfo crs_info = io::describe_crs(crs_wkt);
  json summary = core::summary_header("terrain", context);
  summary.update({
      {"inputs", inputs},
      {"parameters", config},
      {"crs", {{"name", crs_info.name}, {"epsg", crs_info.epsg ? json(*crs_info.epsg) : json(nullptr)}, {"wkt", crs_wkt}}},
      {"origin_m", origin},
      {"nodata", nodata_summary},
      {"figures",
       {{"vertices", stats.vertices},
        {"triangles", stats.triangles},
        {"dem_vertices_inserted", stats.dem_vertices_inserted},
        {"constraint_vertices", stats.constraint_vertices},
        {"area_m2", area},
        {"extent_m", {{"min_x", mesh_bounds.min_x}, {"min_y", mesh_bounds.min_y}, {"max_x", mesh_bounds.max_x}, {"max_y", mesh_bounds.max_y}}},
        {"elevation_m", {{"min", min_z}, {"max", max_z}}}}},
      {"seconds", {{"build", stats.seconds}}}});
  if (dem) {
    summary["figures"]["error"] = {{"cells_evaluated", stats.cells_evaluated},
                                   {"max_m", stats.max_error_m},
                                   {"rms_m", stats.rms_error_m},
                                   {"max_refined_m", refine_rings.empty() ? json(nullptr) : json(stats.max_error_refined_m)},
                                   {"max_error_over_tolerance", stats.max_error_ratio},
                                   {"cells_not_covered", stats.cells_not_covered},
                                   {"cells_conflicting_with_constraints", stats.cells_conflicting},
                                   {"measured_against", "every DEM cell centre in the domain, NoData-filled cells excluded"}};
  }
  std::ostringstream done;
  done << "terrain: " << stats.triangles << " triangles, " << stats.vertices << " vertices";
  if (dem_report.reprojected) done << " (DEM reprojected from '" << dem_report.source_crs_name << "' to '" << dem_report.crs_name << "')";
  if (dem) done << ", max error " << stats.max_error_m << " m, RMS " << stats.rms_error_m << " m";
  log.info(done.str());
  core::finish_stage(folder, summary, log, "terrain", start);
  return summary;
}

}  // namespace

void register_stages(core::StageRegistry& registry) { registry.add(std::make_unique<TerrainStage>()); }

}  // namespace runout::terrain
