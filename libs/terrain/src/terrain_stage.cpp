#include "runout/terrain/terrain_stage.hpp"

#include <CGAL/version.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>
#include <optional>
#include <sstream>

#include "runout/core/progress.hpp"
#include "runout/core/error.hpp"
#include "runout/core/json_file.hpp"
#include "runout/core/output_folder.hpp"
#include "runout/core/typed_options.hpp"
#include "runout/core/version.hpp"
#include "runout/io/crs.hpp"
#include "runout/io/raster.hpp"
#include "runout/io/terrain_file.hpp"
#include "runout/io/vector.hpp"
#include "runout/io/vtk_writer.hpp"
#include "runout/terrain/nodata.hpp"
#include "runout/io/polygons.hpp"
#include "runout/terrain/polygon.hpp"
#include "runout/terrain/tin_builder.hpp"

namespace runout::terrain {

namespace {

namespace fs = std::filesystem;
using core::OptionType;
using nlohmann::json;

/// terrain's options, each bound to its field (terrain_options).
struct TerrainSettings {
  fs::path output;
  std::optional<std::string> dem_path, contours_path, contour_layer, contour_elevation_field;
  std::optional<std::string> spot_heights_path, spot_height_field, breaklines_path, aoi_path, refine_path;
  int dem_band = 1;
  std::optional<std::string> assign_crs;  ///< as given
  std::string assign_crs_wkt;             ///< the CRS assign_crs names, as WKT; empty when not given
  std::optional<int> target_epsg;
  std::optional<double> cell_size_m;
  double tolerance_m = 0.0;
  std::optional<double> refine_tolerance_m;
  std::size_t nodata_max_hole_cells = 0;
  double nodata_max_fraction = 0.0;
  bool write_raster = true;
  io::VtkFrame vtk_frame = io::VtkFrame::local;
};

using Options = core::TypedOptions<TerrainSettings>;

Options make_terrain_options() {
  Options options("terrain");
  options.add("output", OptionType::path, &TerrainSettings::output, "Output folder (created if missing)").set_required();
  options.add("dem", OptionType::path, &TerrainSettings::dem_path, "Elevation raster, any format GDAL reads (GeoTIFF, ESRI ASCII grid, ...)");
  options.add("dem_band", OptionType::integer, &TerrainSettings::dem_band, "Band of the DEM to read (1-based)").set_default(1).set_minimum(1);
  options.add("assign_crs", OptionType::string, &TerrainSettings::assign_crs,
              "CRS of a DEM that states none (an ESRI ASCII grid without .prj, say), as gdal_translate -a_srs takes it: "
              "\"EPSG:32632\", WKT or PROJ; a DEM that states its own keeps it");
  options.add("target_epsg", OptionType::integer, &TerrainSettings::target_epsg,
              "Metric CRS to work in; default: the DEM's own if projected, the UTM zone of its centre if in degrees")
      .set_minimum(1024);
  options.add("cell_size_m", OptionType::number, &TerrainSettings::cell_size_m, "Cell size of the reprojected DEM [m]; default: GDAL's choice")
      .set_minimum(0.0, true);
  options.add("contours", OptionType::path, &TerrainSettings::contours_path, "Contour lines, any vector format OGR reads (Shapefile, GeoJSON, GPKG, KML)");
  options.add("contour_layer", OptionType::string, &TerrainSettings::contour_layer, "Layer of the contour file; default: its only layer");
  options.add("contour_elevation_field", OptionType::string, &TerrainSettings::contour_elevation_field, "Numeric attribute holding each contour's elevation [m]");
  options.add("spot_heights", OptionType::path, &TerrainSettings::spot_heights_path, "Surveyed points (vector file)");
  options.add("spot_height_field", OptionType::string, &TerrainSettings::spot_height_field,
              "Attribute holding each spot height's elevation [m]; default: the points' Z");
  options.add("breaklines", OptionType::path, &TerrainSettings::breaklines_path,
              "Breaklines (vector lines) kept as triangle edges; Z from the geometry, or from the DEM if 2D");
  options.add("aoi", OptionType::path, &TerrainSettings::aoi_path, "Area-of-interest polygon(s) that clip the terrain");
  options.add("refine", OptionType::path, &TerrainSettings::refine_path, "Polygon(s) where the terrain must follow the DEM more closely");
  options.add("tolerance_m", OptionType::number, &TerrainSettings::tolerance_m, "Largest vertical error of the TIN against every DEM cell centre [m]")
      .set_default(0.5)
      .set_minimum(0.0, true);
  options.add("refine_tolerance_m", OptionType::number, &TerrainSettings::refine_tolerance_m, "Vertical tolerance inside the refine polygons [m]")
      .set_minimum(0.0, true);
  options.add("nodata_max_hole_cells", OptionType::integer, &TerrainSettings::nodata_max_hole_cells, "Largest NoData hole (4-connected cells) that is filled")
      .set_default(100)
      .set_minimum(0);
  options.add("nodata_max_fraction", OptionType::number, &TerrainSettings::nodata_max_fraction, "Largest share of NoData cells in the area of interest")
      .set_default(0.5)
      .set_minimum(0.0)
      .set_maximum(1.0);
  options.add_choice("vtk_frame", &TerrainSettings::vtk_frame, {{"local", io::VtkFrame::local}, {"world", io::VtkFrame::world}},
                     core::kVtkFrameDescription)
      .set_default("local");
  options.add("write_raster", OptionType::boolean, &TerrainSettings::write_raster,
              "Also write the TIN resampled on the DEM grid and its error (terrain_tin.tif)")
      .set_default(true);
  return options;
}

const Options& terrain_options() {
  static const Options options = make_terrain_options();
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

/// |elevation| [m] beyond which a contour or spot height is a missing-value marker, not a
/// height (the raster reader's bound: the Earth's relief spans -11 km to 9 km).
constexpr double kLargestPlausibleHeightM = 1e5;

/// Everything the terrain is built from, read and checked, in the working CRS.
struct TerrainInputs {
  std::optional<io::Raster> dem;
  io::RasterProvenance dem_report;
  std::string crs_wkt;
  std::vector<ConstraintLine> contours;
  std::vector<std::array<double, 3>> spot_heights;
  std::vector<ConstraintLine> breaklines;
  std::vector<Ring> aoi_rings, refine_rings;
  json summary = json::object();  ///< terrain.json's "inputs"
};

/// The terrain's options, parsed and checked as a whole: a DEM or contours, what contours and
/// refinement need, and a working CRS in metres.
class TerrainPlan final : public core::StagePlan {
 public:
  TerrainPlan(const json& config, const std::string& source);
  fs::path output_folder() const override { return settings_.output; }
  json execute(core::RunContext& context, core::OutputFolder& folder) override;

 private:
  void read_dem(TerrainInputs& inputs, core::Log& log) const;
  void read_contours(TerrainInputs& inputs, core::Log& log) const;
  void read_points_lines_and_polygons(TerrainInputs& inputs) const;
  /// The TIN builder's input from inputs in the local frame: the domain, the cells' classes,
  /// the DEM's NoData holes filled (`filled` marks them) and the 2D breaklines' heights from
  /// the DEM.
  TinBuildInput prepare_build(TerrainInputs& inputs, std::vector<std::uint8_t>& filled, json& nodata_summary, core::Log& log) const;

  /// The configuration as validated (defaults filled in), echoed in the summary, never read.
  json parameters_;
  TerrainSettings settings_;
};

/// terrain's options read into their fields, after the checks across them: a DEM or contours,
/// what contours and refinement need, and a working CRS in metres. \throws ConfigError.
TerrainSettings terrain_settings(const json& config, const std::string& where, const std::string& source) {
  TerrainSettings terrain = terrain_options().read(config, {where, source});
  if (!terrain.dem_path && !terrain.contours_path) throw ConfigError(where + ": give a dem, contours, or both");
  if (terrain.assign_crs) {
    if (!terrain.dem_path) throw ConfigError(where + ": /assign_crs: needs a dem");
    terrain.assign_crs_wkt = io::crs_wkt_from_user_input(*terrain.assign_crs, where + ": /assign_crs");
  }
  if (terrain.contours_path && !terrain.contour_elevation_field)
    throw ConfigError(where + ": /contour_elevation_field: required with contours");
  if (terrain.refine_path && !terrain.refine_tolerance_m)
    throw ConfigError(where + ": /refine_tolerance_m: required with refine");
  if (terrain.refine_path && !terrain.dem_path) throw ConfigError(where + ": /refine: needs a dem (tolerances apply to DEM cells)");
  if (terrain.refine_tolerance_m && !terrain.refine_path)
    throw ConfigError(where + ": /refine_tolerance_m: given without a refine polygon");
  if (terrain.cell_size_m && !terrain.dem_path) throw ConfigError(where + ": /cell_size_m: needs a dem");
  if (terrain.target_epsg) {
    // Every later stage measures in metres (dx, depths, speeds): a CRS in degrees or feet
    // would make a 20 m spacing 20 degrees (a fill of 66 million particles weighing a kilogram).
    const int code = *terrain.target_epsg;
    const io::CrsInfo info = io::describe_crs(io::crs_wkt_from_epsg(code));
    if (!info.projected || std::abs(info.linear_unit_m - 1.0) > 1e-12)
      throw ConfigError(where + ": /target_epsg: EPSG:" + std::to_string(code) + " '" + info.name + "' is " +
                        (info.geographic ? std::string("in degrees") : "in " + info.linear_unit_name) +
                        "; runout works in metres: give a projected CRS in metres, such as the site's UTM zone (EPSG:326zz north, "
                        "327zz south)");
  }
  return terrain;
}

TerrainPlan::TerrainPlan(const json& config, const std::string& source)
    : parameters_(config), settings_(terrain_settings(config, source + ": terrain", source)) {}

void TerrainPlan::read_dem(TerrainInputs& inputs, core::Log& log) const {
  if (!settings_.dem_path) return;
  io::RasterReadOptions read_options;
  read_options.band = settings_.dem_band;
  if (settings_.target_epsg) read_options.target_epsg = *settings_.target_epsg;
  if (settings_.cell_size_m) read_options.target_cell_size_m = *settings_.cell_size_m;
  read_options.assign_crs_wkt = settings_.assign_crs_wkt;
  io::RasterProvenance& report = inputs.dem_report;
  inputs.dem = io::read_elevation_raster(*settings_.dem_path, "dem", read_options, &report);
  if (!report.area_of_use_warning.empty()) log.warning("terrain: " + report.area_of_use_warning);
  const io::Raster& dem = *inputs.dem;
  if (dem.grid.cell_count() >= std::numeric_limits<std::uint32_t>::max())
    throw InputDataError("dem '" + *settings_.dem_path + "': more than 4.29e9 cells");
  inputs.crs_wkt = dem.crs_wkt;
  if (report.reprojected) log.debug("terrain: DEM reprojected from '" + report.source_crs_name + "' to '" + report.crs_name + "'");
  inputs.summary["dem"] = {{"path", *settings_.dem_path},
                           {"driver", report.driver},
                           {"band", read_options.band},
                           {"source_crs", report.source_crs_name},
                           {"crs_assigned", report.crs_assigned},
                           {"outside_area_of_use", report.area_of_use_warning.empty() ? json(nullptr) : json(report.area_of_use_warning)},
                           {"source_size", {report.source_columns, report.source_rows}},
                           {"reprojected", report.reprojected},
                           {"size", {dem.grid.columns, dem.grid.rows}},
                           {"cell_size_m", {dem.grid.cell_width, dem.grid.cell_height}},
                           {"vertical_unit", report.vertical_unit.empty() ? "not stated (taken as metres)" : report.vertical_unit},
                           {"nodata_cells", report.nodata_cells}};
}

/// The working CRS of contours read without a DEM: target_epsg if given, the contours' own
/// if metric, else the UTM zone of their centre.
std::string contour_crs(const io::VectorData& contours, const std::optional<int>& target_epsg, const std::string& path) {
  const io::CrsInfo info = io::describe_crs(contours.crs_wkt);
  if (target_epsg) return io::crs_wkt_from_epsg(*target_epsg);
  if (info.geographic) {
    Bounds bounds;
    for (const auto& feature : contours.features)
      for (const auto& part : feature.parts)
        for (const auto& p : part) bounds.add(p[0], p[1]);
    const io::CoordinateTransform to_lonlat(contours.crs_wkt, io::crs_wkt_from_epsg(4326));
    const auto centre = to_lonlat.apply(0.5 * (bounds.min_x + bounds.max_x), 0.5 * (bounds.min_y + bounds.max_y));
    return io::crs_wkt_from_epsg(io::utm_epsg_for(centre[0], centre[1]));
  }
  if (info.projected && std::abs(info.linear_unit_m - 1.0) < 1e-12) return contours.crs_wkt;
  throw InputDataError("contours '" + path + "': CRS '" + info.name + "' is not metric; name one with target_epsg");
}

void TerrainPlan::read_contours(TerrainInputs& inputs, core::Log& log) const {
  if (!settings_.contours_path) return;
  const std::string& path = *settings_.contours_path;
  io::VectorReadOptions read_options;
  read_options.layer = settings_.contour_layer.value_or(std::string());
  read_options.value_field = *settings_.contour_elevation_field;
  io::VectorData contours = io::read_vector(path, "contours", read_options);
  if (inputs.crs_wkt.empty()) inputs.crs_wkt = contour_crs(contours, settings_.target_epsg, path);
  if (!io::same_crs(contours.crs_wkt, inputs.crs_wkt)) {
    const io::CoordinateTransform transform(contours.crs_wkt, inputs.crs_wkt);
    for (auto& feature : contours.features)
      for (auto& part : feature.parts) transform.apply(part);
  }
  std::vector<std::vector<std::array<double, 2>>> lines_2d;
  std::size_t degenerate = 0, vertex_count = 0;
  for (auto& feature : contours.features) {
    const std::string which = "contours '" + path + "': feature " + std::to_string(feature.feature_id);
    if (feature.kind == io::GeometryKind::point) throw InputDataError(which + " is a point, not a line");
    if (!std::isfinite(*feature.value)) throw InputDataError(which + " has a non-finite elevation");
    if (std::abs(*feature.value) > kLargestPlausibleHeightM)
      throw InputDataError(which + " has the elevation " + core::format_figure(*feature.value) +
                           " m, beyond any height on Earth (a missing-value marker?)");
    for (auto& part : feature.parts) {
      for (auto& point : part) point[2] = *feature.value;
      if (!tidy(part)) {
        ++degenerate;
        continue;
      }
      vertex_count += part.size();
      std::vector<std::array<double, 2>> flat;
      for (const auto& point : part) flat.push_back({point[0], point[1]});
      lines_2d.push_back(std::move(flat));
      inputs.contours.push_back({part, VertexSource::contour, feature.feature_id});
    }
  }
  if (const auto crossing = find_crossing(lines_2d)) {
    const auto& a = inputs.contours[crossing->first_line];
    const auto& b = inputs.contours[crossing->second_line];
    std::ostringstream message;
    message.precision(10);
    message << "contours '" << path << "': ";
    if (crossing->first_line == crossing->second_line)
      message << "feature " << a.feature_id << " (z = " << a.points[0][2] << ") crosses itself";
    else
      message << "feature " << a.feature_id << " (z = " << a.points[0][2] << ") crosses feature " << b.feature_id
              << " (z = " << b.points[0][2] << ")";
    message << " near (" << crossing->near[0] << ", " << crossing->near[1] << ")";
    throw InputDataError(message.str());
  }
  if (degenerate > 0) log.warning("terrain: " + std::to_string(degenerate) + " contour part(s) with fewer than two distinct points ignored");
  inputs.summary["contours"] = {{"path", path},
                                {"layer", contours.layer_name},
                                {"elevation_field", read_options.value_field},
                                {"lines", lines_2d.size()},
                                {"vertices", vertex_count},
                                {"degenerate_parts_ignored", degenerate}};
}

void TerrainPlan::read_points_lines_and_polygons(TerrainInputs& inputs) const {
  if (const auto& path = settings_.spot_heights_path) {
    io::VectorReadOptions read_options;
    read_options.value_field = settings_.spot_height_field.value_or(std::string());
    read_options.target_crs_wkt = inputs.crs_wkt;
    const io::VectorData data = io::read_vector(*path, "spot_heights", read_options);
    for (const auto& feature : data.features) {
      const std::string which = "spot_heights '" + *path + "': feature " + std::to_string(feature.feature_id);
      if (feature.kind != io::GeometryKind::point) throw InputDataError(which + " is not a point");
      if (!feature.value && !feature.has_z) throw InputDataError(which + " has no Z; name spot_height_field");
      for (const auto& part : feature.parts) {
        auto point = part[0];
        if (feature.value) point[2] = *feature.value;
        if (!std::isfinite(point[2]) || std::abs(point[2]) > kLargestPlausibleHeightM)
          throw InputDataError(which + " has the height " + core::format_figure(point[2]) + " m, not finite or beyond any height on Earth");
        inputs.spot_heights.push_back(point);
      }
    }
    inputs.summary["spot_heights"] = {{"path", *path}, {"points", inputs.spot_heights.size()}};
  }
  if (const auto& path = settings_.breaklines_path) {
    io::VectorReadOptions read_options;
    read_options.target_crs_wkt = inputs.crs_wkt;
    const io::VectorData data = io::read_vector(*path, "breaklines", read_options);
    for (const auto& feature : data.features) {
      const std::string which = "breaklines '" + *path + "': feature " + std::to_string(feature.feature_id);
      if (feature.kind == io::GeometryKind::point) throw InputDataError(which + " is a point");
      if (!feature.has_z && !inputs.dem) throw InputDataError(which + " has no Z and there is no DEM to take it from");
      for (auto part : feature.parts) {
        if (!tidy(part)) continue;
        if (!feature.has_z)  // heights come from the DEM once it is in the local frame
          for (auto& point : part) point[2] = std::numeric_limits<double>::quiet_NaN();
        inputs.breaklines.push_back({part, VertexSource::breakline, feature.feature_id});
      }
    }
    inputs.summary["breaklines"] = {{"path", *path}, {"lines", inputs.breaklines.size()}};
  }
  if (const auto& path = settings_.aoi_path) {
    inputs.aoi_rings = io::read_polygon_rings(*path, "aoi", inputs.crs_wkt);
    inputs.summary["aoi"] = {{"path", *path}, {"rings", inputs.aoi_rings.size()}, {"area_m2", PolygonSet(inputs.aoi_rings).area()}};
  }
  if (settings_.refine_path) {
    inputs.refine_rings = io::read_polygon_rings(*settings_.refine_path, "refine", inputs.crs_wkt);
    inputs.summary["refine"] = {
        {"path", *settings_.refine_path}, {"rings", inputs.refine_rings.size()}, {"area_m2", PolygonSet(inputs.refine_rings).area()}};
  }
}

/// The local frame's origin: the inputs' south-west corner rounded down to 100 m, which keeps
/// doubles precise (world coordinates of UTM are 1e6-1e7 m).
std::array<double, 3> local_origin(const TerrainInputs& inputs) {
  Bounds bounds;
  if (inputs.dem) {
    const io::GridGeometry& grid = inputs.dem->grid;
    bounds.add(grid.origin_x, grid.origin_y - grid.rows * grid.cell_height);
    bounds.add(grid.origin_x + grid.columns * grid.cell_width, grid.origin_y);
  }
  for (const auto& line : inputs.contours)
    for (const auto& p : line.points) bounds.add(p[0], p[1]);
  return {100.0 * std::floor(bounds.min_x / 100.0), 100.0 * std::floor(bounds.min_y / 100.0), 0.0};
}

/// Moves every input into the local frame of `origin`.
void shift_to_local_frame(TerrainInputs& inputs, const std::array<double, 3>& origin) {
  const auto shift = [&](auto& points) {
    for (auto& p : points) {
      p[0] -= origin[0];
      p[1] -= origin[1];
    }
  };
  for (auto& line : inputs.contours) shift(line.points);
  for (auto& line : inputs.breaklines) shift(line.points);
  shift(inputs.spot_heights);
  for (auto& ring : inputs.aoi_rings) shift(ring);
  for (auto& ring : inputs.refine_rings) shift(ring);
  shift(inputs.dem_report.footprint);
  if (inputs.dem) {
    inputs.dem->grid.origin_x -= origin[0];
    inputs.dem->grid.origin_y -= origin[1];
  }
}

TinBuildInput TerrainPlan::prepare_build(TerrainInputs& inputs, std::vector<std::uint8_t>& filled, json& nodata_summary,
                                         core::Log& log) const {
  TinBuildInput build;
  build.tolerance_m = settings_.tolerance_m;
  build.refine_tolerance_m = settings_.refine_tolerance_m.value_or(settings_.tolerance_m);
  build.spot_heights = inputs.spot_heights;
  if (inputs.dem) {
    io::Raster& dem = *inputs.dem;
    const auto& grid = dem.grid;
    const Ring& footprint = inputs.dem_report.footprint;
    // The domain: the AOI; else the valid footprint of a reprojected DEM; else the DEM's cells
    // within its NoData border (the NoData that reaches its edge), or all its cell centres.
    std::size_t border_cells = 0;
    const std::vector<std::uint8_t> border =
        inputs.aoi_rings.empty() && footprint.empty() ? nodata_border(dem, border_cells) : std::vector<std::uint8_t>();
    build.cell_class.assign(grid.cell_count(), 0);
    if (!inputs.aoi_rings.empty()) {
      build.domain_rings = inputs.aoi_rings;
    } else if (!footprint.empty()) {
      build.domain_rings = {footprint};
    } else if (border_cells > 0) {
      std::vector<std::uint8_t> inside(grid.cell_count());
      for (std::size_t k = 0; k < inside.size(); ++k) inside[k] = border[k] ? 0 : 1;
      if (border_cells == grid.cell_count()) throw InputDataError("dem '" + *settings_.dem_path + "': holds no data (every cell is NoData)");
      build.domain_rings = io::mask_rings(grid, inside);
      for (std::size_t k = 0; k < inside.size(); ++k) build.cell_class[k] = inside[k] ? static_cast<std::uint8_t>(CellClass::base) : 0;
      log.info("terrain: the DEM's NoData border (" + std::to_string(border_cells) + " cells reaching its edge) bounds the terrain");
    } else {
      const double x0 = grid.centre_x(0), x1 = grid.centre_x(grid.columns - 1);
      const double y0 = grid.centre_y(grid.rows - 1), y1 = grid.centre_y(0);
      build.domain_rings = {{{x0, y0}, {x1, y0}, {x1, y1}, {x0, y1}}};
    }
    if (inputs.aoi_rings.empty() && footprint.empty() && border_cells == 0)
      std::fill(build.cell_class.begin(), build.cell_class.end(), static_cast<std::uint8_t>(CellClass::base));
    else if (border_cells == 0)
      PolygonSet(build.domain_rings).rasterise(grid, build.cell_class, static_cast<std::uint8_t>(CellClass::base));
    inputs.summary["dem"]["nodata_border_cells"] = border_cells;
    if (!inputs.refine_rings.empty()) {
      std::vector<std::uint8_t> refine_mask(grid.cell_count(), 0);
      PolygonSet(inputs.refine_rings).rasterise(grid, refine_mask, 1);
      std::size_t refined = 0;
      for (std::size_t i = 0; i < grid.cell_count(); ++i) {
        if (refine_mask[i] && build.cell_class[i]) {
          build.cell_class[i] = static_cast<std::uint8_t>(CellClass::refined);
          ++refined;
        }
      }
      if (refined == 0) throw InputDataError("refine '" + *settings_.refine_path + "': covers no DEM cell of the terrain");
      inputs.summary["refine"]["cells"] = refined;
    }
    NodataPolicy policy;
    policy.max_hole_cells = settings_.nodata_max_hole_cells;
    policy.max_nodata_fraction = settings_.nodata_max_fraction;
    const NodataReport report = fill_nodata_holes(dem, build.cell_class, policy, filled, "dem '" + *settings_.dem_path + "'");
    nodata_summary = {{"domain_cells", report.region_cells},
                      {"nodata_cells", report.nodata_cells},
                      {"holes_filled", report.holes_filled},
                      {"cells_filled", report.cells_filled},
                      {"largest_hole_cells", report.largest_hole_cells},
                      {"fill_method", "Laplace (harmonic) interpolation from the hole's valid neighbours"}};
    if (report.holes_filled > 0)
      log.info("terrain: filled " + std::to_string(report.holes_filled) + " NoData hole(s), " +
               std::to_string(report.cells_filled) + " cells (largest " + std::to_string(report.largest_hole_cells) + ")");
    for (auto& line : inputs.breaklines)
      for (auto& p : line.points)
        if (std::isnan(p[2])) p[2] = sample_bilinear(dem, p[0], p[1]);
    build.dem = &dem;
    build.cell_filled = filled;
  } else {
    build.domain_rings = inputs.aoi_rings;
  }
  build.constraints = inputs.contours;
  build.constraints.insert(build.constraints.end(), inputs.breaklines.begin(), inputs.breaklines.end());
  for (const auto& line : build.constraints)
    for (const auto& p : line.points)
      if (!std::isfinite(p[2]))
        throw InputDataError("terrain: " + std::string(line.source == VertexSource::breakline ? "breakline" : "contour") +
                             " feature " + std::to_string(line.feature_id) + " has a vertex without height (outside the DEM?)");
  return build;
}

json TerrainPlan::execute(core::RunContext& context, core::OutputFolder& folder) {
  core::Log& log = context.log;
  TerrainInputs inputs;
  read_dem(inputs, log);
  read_contours(inputs, log);
  read_points_lines_and_polygons(inputs);
  const std::array<double, 3> origin = local_origin(inputs);
  shift_to_local_frame(inputs, origin);
  std::vector<std::uint8_t> filled;
  json nodata_summary = nullptr;
  const TinBuildInput build = prepare_build(inputs, filled, nodata_summary, log);
  const std::optional<io::Raster>& dem = inputs.dem;
  {
    std::ostringstream message;
    message << "terrain: building TIN ";
    if (dem) message << "within " << settings_.tolerance_m << " m of the DEM (" << dem->grid.columns << " x " << dem->grid.rows << " cells)";
    else message << "from " << inputs.contours.size() << " contour lines";
    log.debug(message.str());
  }
  TinBuildResult result = build_tin(build, log);
  result.mesh.origin = origin;
  result.mesh.crs_wkt = inputs.crs_wkt;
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

  log.attach_file(folder.stage("terrain.log").string());
  io::write_terrain_hdf5(folder.stage("terrain.h5"), result.mesh, version_line());
  io::write_vtp(folder.stage("terrain.vtp"), result.mesh, {}, settings_.vtk_frame);
  if (dem && settings_.write_raster) {
    std::vector<float> error(dem->values.size(), std::numeric_limits<float>::quiet_NaN());
    for (std::size_t i = 0; i < error.size(); ++i)
      if (!filled[i] && build.cell_class[i]) error[i] = result.tin_at_cells[i] - dem->values[i];
    io::GridGeometry world_grid = dem->grid;
    world_grid.origin_x += origin[0];
    world_grid.origin_y += origin[1];
    io::write_geotiff(folder.stage("terrain_tin.tif"), world_grid, inputs.crs_wkt, {&result.tin_at_cells, &error},
                      {"TIN elevation [m]", "TIN minus DEM [m]"}, core::stage_provenance("terrain", parameters_));
  }
  const io::CrsInfo crs_info = io::describe_crs(inputs.crs_wkt);
  json summary = {
      {"inputs", inputs.summary},
      {"parameters", parameters_},
      {"crs", {{"name", crs_info.name}, {"epsg", crs_info.epsg ? json(*crs_info.epsg) : json(nullptr)}, {"wkt", inputs.crs_wkt}}},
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
      {"seconds", {{"build", stats.seconds}}}};
  if (dem) {
    summary["figures"]["error"] = {{"cells_evaluated", stats.cells_evaluated},
                                   {"max_m", stats.max_error_m},
                                   {"rms_m", stats.rms_error_m},
                                   {"max_refined_m", inputs.refine_rings.empty() ? json(nullptr) : json(stats.max_error_refined_m)},
                                   {"max_error_over_tolerance", stats.max_error_ratio},
                                   {"cells_not_covered", stats.cells_not_covered},
                                   {"cells_conflicting_with_constraints", stats.cells_conflicting},
                                   {"measured_against", "every DEM cell centre in the domain, NoData-filled cells excluded"}};
  }
  std::ostringstream done;
  done << "terrain: " << stats.triangles << " triangles, " << stats.vertices << " vertices";
  if (inputs.dem_report.reprojected)
    done << " (DEM reprojected from '" << inputs.dem_report.source_crs_name << "' to '" << inputs.dem_report.crs_name << "')";
  if (dem) done << ", max error " << core::format_figure(stats.max_error_m) << " m, RMS " << core::format_figure(stats.rms_error_m) << " m";
  log.info(done.str());
  return summary;
}

}  // namespace

void register_stages(core::StageRegistry& registry) {
  registry.add(std::make_unique<core::PlannedStage<TerrainPlan>>(
      "terrain", "DEM and/or contour lines -> error-bounded triangulated terrain (HDF5, VTP, GeoTIFF check, terrain.json)",
      terrain_options().options()));
}

std::string cgal_version() { return CGAL_VERSION_STR; }

}  // namespace runout::terrain
