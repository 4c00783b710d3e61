#include "runout/fill/fill_stage.hpp"

#include <algorithm>
#include <cmath>
#include <optional>
#include <sstream>

#include "runout/core/progress.hpp"
#include "runout/core/error.hpp"
#include "runout/core/output_folder.hpp"
#include "runout/core/typed_options.hpp"
#include "runout/core/version.hpp"
#include "runout/core/units.hpp"
#include "runout/fill/bed.hpp"
#include "runout/fill/fill_builder.hpp"
#include "runout/fill/height_field.hpp"
#include "runout/io/crs.hpp"
#include "runout/io/particle_file.hpp"
#include "runout/io/raster.hpp"
#include "runout/io/terrain_file.hpp"
#include "runout/io/vector.hpp"
#include "runout/io/vtk_writer.hpp"
#include "runout/material/material_table.hpp"
#include "runout/io/polygons.hpp"
#include "runout/terrain/polygon.hpp"

namespace runout::fill {

namespace {

namespace fs = std::filesystem;
using core::OptionType;
using nlohmann::json;

/// fill's options, each bound to its field (fill_options), and the checks across them.
struct FillSettings {
  fs::path output;
  std::string terrain_path;
  /// The source's files by way (1: top and base; 2: thickness; 3: polygon with a depth or a
  /// failure surface), the zones' and the water table's.
  std::optional<std::string> top_path, base_path, thickness_path, polygon_path, failure_path, zones_path, water_table_raster;
  std::optional<double> depth;    ///< depth_m [m] of way 3
  std::optional<std::string> depth_field;  ///< way 3: the polygons' attribute of each one's depth [m]
  std::string assign_crs_wkt;     ///< the CRS assign_crs names, as WKT; empty when not given
  double dx = 0;                  ///< [m]
  Lattice lattice = Lattice::cubic;
  int sub_samples = 0;
  double min_column_volume_fraction = 0;
  std::vector<material::MaterialEntry> materials;
  std::optional<double> k0;       ///< none: each model's
  std::string k0_on;              ///< "effective" or "total"
  std::string water_table;        ///< fill_surface, elevation, raster or dry
  std::optional<double> water_table_elevation;  ///< [m], the terrain's datum
  double gravity = 0;             ///< |g| [m/s^2]
  bool write_vtk = true;
  io::VtkFrame vtk_frame = io::VtkFrame::local;
  bool thickness_in_dem = false;  ///< way 2: the terrain holds the thickness (its bed is the ground minus it)
  double bed_tolerance_m = 0;     ///< vertical tolerance of bed.h5 [m]
};

using Options = core::TypedOptions<FillSettings>;

void read_assign_crs(FillSettings& fill, const json& value, const core::OptionOrigin& origin) {
  fill.assign_crs_wkt = io::crs_wkt_from_user_input(value.get<std::string>(), origin.where + ": /assign_crs");
}
void read_materials(FillSettings& fill, const json& value, const core::OptionOrigin& origin) {
  fill.materials = material::parse_material_table(value, origin.where, origin.source);
}

Options make_fill_options() {
  Options options("fill");
  options.add("output", OptionType::path, &FillSettings::output, "Output folder (created if missing)").set_required();
  options.add("terrain", OptionType::path, &FillSettings::terrain_path, "terrain.h5 written by `runout terrain`: the CRS, the origin and the ground").set_required();
  options.add("top_surface", OptionType::path, &FillSettings::top_path, "Way 1: raster of the top of the fill (post-fill DEM); fill where it is above the base");
  options.add("base_surface", OptionType::path, &FillSettings::base_path, "Way 1: raster of the base (pre-fill ground); default: the terrain");
  options.add("thickness", OptionType::path, &FillSettings::thickness_path, "Way 2: raster of vertical fill thickness over the terrain [m]; NoData = none");
  options.add("source_polygon", OptionType::path, &FillSettings::polygon_path,
              "Way 3: polygon(s) of the source (with depth_m or failure_surface); with ways 1-2 it clips the fill");
  options.add("depth_m", OptionType::number, &FillSettings::depth, "Way 3: constant vertical depth of the source below the terrain [m]").set_minimum(0.0, true);
  options.add("depth_field", OptionType::string, &FillSettings::depth_field,
              "Way 3: the numeric attribute of source_polygon's features holding each one's depth below the terrain [m] (as "
              "AvaFrame's release thickness attribute), instead of one depth_m for all");
  options.add("failure_surface", OptionType::path, &FillSettings::failure_path, "Way 3: raster of the failure surface below the source");
  options.add_read("assign_crs", OptionType::string, read_assign_crs,
              "CRS of the input files that state none (the rasters, source_polygon, zones), as gdal_translate -a_srs takes "
              "it: \"EPSG:32632\", WKT or PROJ; a file that states its own keeps it");
  options.add("dx_m", OptionType::number, &FillSettings::dx, "Particle spacing dx [m] (Liang et al. 2017: 5 m)").set_default(5.0).set_minimum(0.0, true);
  options.add_choice("lattice", &FillSettings::lattice, {{"cubic", Lattice::cubic}, {"staggered", Lattice::staggered}},
                     "cubic, or staggered (every other column raised by dx/2)")
      .set_default("cubic");
  options.add("sub_samples", OptionType::integer, &FillSettings::sub_samples, "Thickness samples per column side (s x s per column)")
      .set_default(4)
      .set_minimum(1)
      .set_maximum(32);
  options.add("min_column_volume_fraction", OptionType::number, &FillSettings::min_column_volume_fraction,
              "A lattice column holding less than this many dx^3 (a thin rim) is merged into the nearest column holding more, "
              "the volume kept; 0: none merged")
      .set_default(0.1)
      .set_minimum(0.0)
      .set_maximum(1.0);
  options.add_read("materials", OptionType::array, read_materials,
              "The material table, the same entries as simulate's: {\"id\": 0, \"model\": ..., \"parameters\": {...}}; id 0 is "
              "the fill outside every zone, zone k (file order) is id k + 1. Each model gives its density rho0, K0 and m0; the "
              "table goes with the particles into particles.h5")
      .set_required();
  options.add("k0", OptionType::number, &FillSettings::k0,
              "Earth pressure coefficient at rest for every material; default: each model's (1 - sin(phi) of a frictional soil, "
              "nu / (1 - nu) of an elastic one, 1 of a fluid)")
      .set_minimum(0.0, true);
  options.add("k0_on", OptionType::string, &FillSettings::k0_on, "Apply K0 to the effective stress (soil mechanics, docs/model.md) or to the total stress")
      .set_default("effective")
      .set_choices({"total", "effective"});
  options.add("zones", OptionType::path, &FillSettings::zones_path,
              "Polygons of material zones (first match wins): zone k in file order is material id k + 1 of materials; particles "
              "outside every zone are material id 0");
  options.add("water_table", OptionType::string, &FillSettings::water_table, "fill_surface, elevation, raster or dry")
      .set_default("fill_surface")
      .set_choices({"fill_surface", "elevation", "raster", "dry"});
  options.add("water_table_elevation_m", OptionType::number, &FillSettings::water_table_elevation, "Water-table elevation for water_table = elevation [m]");
  options.add("water_table_raster", OptionType::path, &FillSettings::water_table_raster, "Water-table raster for water_table = raster");
  options.add("gravity_m_s2", OptionType::number, &FillSettings::gravity, "Gravitational acceleration |g|").set_default(9.81).set_minimum(0.0, true);
  options.add("write_vtk", OptionType::boolean, &FillSettings::write_vtk, "Also write particles.vtp for ParaView").set_default(true);
  options.add_choice("vtk_frame", &FillSettings::vtk_frame, {{"local", io::VtkFrame::local}, {"world", io::VtkFrame::world}}, core::kVtkFrameDescription)
      .set_default("local");
  options.add("thickness_in_dem", OptionType::boolean, &FillSettings::thickness_in_dem,
              "Way 2: the terrain already holds the mass (a DEM of the slope before it failed): the thickness lies below the "
              "terrain's surface, and bed.h5 is the ground without it")
      .set_default(false);
  options.add("bed_tolerance_m", OptionType::number, &FillSettings::bed_tolerance_m,
              "Largest vertical error of bed.h5 (the terrain with a source below its surface removed) against the bed sampled "
              "every dx / 2 [m]")
      .set_default(0.2)
      .set_minimum(0.0, true);
  // The material's parameters have one home, the material table (docs/stages/fill.md).
  options.retire("m0", "give the material's initial_solid_fraction in /materials (a sweep sets fill.materials.0.parameters.initial_solid_fraction)");
  options.retire("solid_density_kg_m3", "give the material's grain_density_kg_m3 (or density_kg_m3) in /materials");
  options.retire("water_density_kg_m3", "give the material's water_density_kg_m3 in /materials");
  options.retire("friction_angle_deg", "give the material's friction_angle_deg in /materials (K0 follows from it)");
  options.retire("zone_m0_field", "give each zone its own material: zone k is material id k + 1 in /materials");
  options.retire("zone_friction_angle_field", "give each zone its own material: zone k is material id k + 1 in /materials");
  return options;
}

const Options& fill_options() {
  static const Options options = make_fill_options();
  return options;
}

struct Box {
  double min_x = -INFINITY, min_y = -INFINITY, max_x = INFINITY, max_y = INFINITY;
  void intersect(const Box& other) {
    min_x = std::max(min_x, other.min_x);
    min_y = std::max(min_y, other.min_y);
    max_x = std::min(max_x, other.max_x);
    max_y = std::min(max_y, other.max_y);
  }
  bool empty() const { return !(min_x < max_x && min_y < max_y); }
};

Box box_of(const io::GridGeometry& grid) {
  return {grid.centre_x(0), grid.centre_y(grid.rows - 1), grid.centre_x(grid.columns - 1), grid.centre_y(0)};
}

/// Reads a raster onto the terrain's CRS and local frame. \throws InputDataError if it
/// cannot be reprojected or does not overlap the terrain.
/// \param[in] assign_crs_wkt the CRS of a raster that states none (empty: none assigned).
RasterHeightField read_surface(const std::string& path, const std::string& role, const TriangleMesh& terrain,
                               const Box& terrain_box, const std::string& assign_crs_wkt, json& inputs, core::Log& log) {
  io::RasterReadOptions options;
  options.target_crs_wkt = terrain.crs_wkt;
  options.assign_crs_wkt = assign_crs_wkt;
  io::RasterProvenance report;
  io::Raster raster = io::read_elevation_raster(path, role, options, &report);
  if (!report.area_of_use_warning.empty()) log.warning("fill: " + report.area_of_use_warning);
  raster.grid.origin_x -= terrain.origin[0];
  raster.grid.origin_y -= terrain.origin[1];
  Box box = box_of(raster.grid);
  box.intersect(terrain_box);
  if (box.empty()) throw InputDataError(role + " '" + path + "': does not overlap the terrain");
  inputs[role] = {{"path", path}, {"source_crs", report.source_crs_name}, {"crs_assigned", report.crs_assigned}, {"reprojected", report.reprojected},
                  {"size", {raster.grid.columns, raster.grid.rows}}, {"nodata_cells", report.nodata_cells}};
  return RasterHeightField(std::move(raster));
}

/// fill's options read into their fields, after the checks across options that need no input
/// file: exactly one way of giving the source, and what each way and each water table needs.
/// \param[in] config the options with their defaults. \throws ConfigError naming the key.
FillSettings fill_settings(const json& config, const std::string& where, const std::string& source) {
  FillSettings fill = fill_options().read(config, {where, source});
  const int ways = (fill.top_path ? 1 : 0) + (fill.thickness_path ? 1 : 0) + (fill.depth ? 1 : 0) + (fill.depth_field ? 1 : 0) +
                   (fill.failure_path ? 1 : 0);
  if (ways != 1)
    throw ConfigError(where + ": give exactly one of top_surface, thickness, depth_m, depth_field, failure_surface (got " +
                      std::to_string(ways) + ")");
  if (fill.base_path && !fill.top_path) throw ConfigError(where + ": /base_surface: only with top_surface");
  if (fill.thickness_in_dem && !fill.thickness_path) throw ConfigError(where + ": /thickness_in_dem: only with thickness");
  if ((fill.depth || fill.depth_field || fill.failure_path) && !fill.polygon_path)
    throw ConfigError(where + ": /source_polygon: required with " +
                      std::string(fill.depth ? "depth_m" : fill.depth_field ? "depth_field" : "failure_surface"));
  if ((fill.water_table == "elevation") != fill.water_table_elevation.has_value())
    throw ConfigError(where + ": /water_table_elevation_m: needed exactly when water_table = elevation");
  if ((fill.water_table == "raster") != fill.water_table_raster.has_value())
    throw ConfigError(where + ": /water_table_raster: needed exactly when water_table = raster");
  if (std::none_of(fill.materials.begin(), fill.materials.end(), [](const auto& m) { return m.id == 0; }))
    throw ConfigError(where + ": /materials: needs material id 0, the fill outside every zone");
  // A dry fill must be of a dry material: a model with water-filled voids weighs them (the
  // dilatancy model's rho0 = rho_s m0 + rho_w (1 - m0), Eq. 11) and would carry no pore pressure.
  if (fill.water_table == "dry")
    for (const auto& m : fill.materials)
      if (m.model->rest_state().water_density)
        throw ConfigError(where + ": /water_table: dry, but material id " + std::to_string(m.id) + " (" + m.model_name +
                          ") has water-filled voids; a dry granular or rock mass is a drucker_prager material with its bulk "
                          "density (density_kg_m3, or grain_density_kg_m3 and solid_fraction)");
  return fill;
}

/// Pore water of a material whose model has none of its own [kg/m^3].
constexpr double kWaterDensity = 1000.0;

/// The terrain less each source feature's own depth (depth_field): under the feature that holds
/// (x, y), the first listed where they overlap; NaN outside every feature.
class FeatureDepthBase final : public HeightField {
 public:
  FeatureDepthBase(const HeightField& ground, const std::vector<terrain::PolygonSet>& features, const std::vector<double>& depths)
      : ground_(ground), features_(features), depths_(depths) {}
  double height(double x, double y) const override {
    for (std::size_t k = 0; k < features_.size(); ++k)
      if (features_[k].contains(x, y)) return ground_.height(x, y) - depths_[k];
    return std::numeric_limits<double>::quiet_NaN();
  }

 private:
  const HeightField& ground_;
  const std::vector<terrain::PolygonSet>& features_;
  const std::vector<double>& depths_;
};

/// The source as read: the surfaces that bound it (FillInput points into them, so this stays
/// where it is made), the way it was given and the volume to check the particles against.
struct SourceGeometry {
  SourceGeometry() = default;
  SourceGeometry(const SourceGeometry&) = delete;
  SourceGeometry& operator=(const SourceGeometry&) = delete;
  std::optional<TinHeightField> ground;
  std::optional<terrain::PolygonSet> polygon;
  std::optional<RasterHeightField> top_raster, base_raster, thickness_raster, failure_raster, water_raster;
  std::optional<OffsetHeightField> offset_base;
  std::optional<ThickenedHeightField> thickened_ground;
  std::vector<terrain::PolygonSet> features;  ///< the source's features, each with its own depth (depth_field)
  std::vector<double> feature_depths;         ///< [m]
  std::optional<FeatureDepthBase> feature_base;
  std::vector<terrain::PolygonSet> zones;
  std::vector<std::string> material_sources;  ///< where each of the fill's materials comes from
  Box extent;
  FillInput fill;
  std::string way;
  std::optional<double> reference_volume;
  std::string reference_method;
};

/// The fill's options, parsed and checked as a whole.
class FillPlan final : public core::StagePlan {
 public:
  FillPlan(const json& config, const std::string& source);
  fs::path output_folder() const override { return settings_.output; }
  json execute(core::RunContext& context, core::OutputFolder& folder) override;

 private:
  void read_source_polygon(SourceGeometry& source, const TriangleMesh& terrain, json& inputs) const;
  /// The top and base of the source by the way the options give them, and the water table's
  /// raster.
  void read_surfaces(SourceGeometry& source, const TriangleMesh& terrain, json& inputs, core::Log& log) const;
  /// The source's zones: each a polygon whose particles take the material id k + 1 (their m0
  /// and friction come from that material's entry in the table).
  void read_zones(SourceGeometry& source, const TriangleMesh& terrain, json& inputs) const;
  void set_lattice_and_water(SourceGeometry& source, const TriangleMesh& terrain) const;
  json summary(const SourceGeometry& source, const FillStatistics& stats, const ParticleSet& particles, const json& inputs,
               double difference_percent) const;
  /// bed.h5 when the source lies below the terrain's surface (bed.hpp); its figures, or null.
  json write_bed(const SourceGeometry& source, const TriangleMesh& terrain, const FillStatistics& stats, const ParticleSet& particles,
                 core::OutputFolder& folder, core::Log& log) const;

  /// The fill's material of table entry `k`, as its model gives it.
  FillMaterial fill_material(std::size_t k) const;

  /// The configuration as validated (defaults filled in), echoed in the summary, never read.
  json parameters_;
  FillSettings settings_;
};

FillPlan::FillPlan(const json& config, const std::string& source)
    : parameters_(config), settings_(fill_settings(config, source + ": fill", source)) {}

FillMaterial FillPlan::fill_material(std::size_t k) const {
  const material::MaterialEntry& entry = settings_.materials[k];
  const material::RestState rest = entry.model->rest_state();
  FillMaterial material;
  material.material_id = entry.id;
  material.density = entry.model->reference_density();
  material.water_density = rest.water_density.value_or(kWaterDensity);
  material.k0 = settings_.k0.value_or(rest.k0);
  material.k0_on_effective_stress = settings_.k0_on == "effective";
  return material;
}

/// The features of source_polygon, each its rings (the file's CRS reprojected to the terrain's,
/// world coordinates) and its depth from `depth_field` [m].
/// \throws InputDataError naming the feature: not a polygon, a depth not above 0.
std::vector<std::pair<std::vector<terrain::Ring>, double>> read_feature_depths(const std::string& path, const std::string& field,
                                                                              const std::string& crs_wkt, const std::string& assign_crs_wkt) {
  io::VectorReadOptions options;
  options.value_field = field;
  options.target_crs_wkt = crs_wkt;
  options.assign_crs_wkt = assign_crs_wkt;
  const io::VectorData data = io::read_vector(path, "source_polygon", options);
  std::vector<std::pair<std::vector<terrain::Ring>, double>> features;
  for (const auto& feature : data.features) {
    const std::string which = "source_polygon '" + path + "': feature " + std::to_string(feature.feature_id);
    if (feature.kind != io::GeometryKind::polygon) throw InputDataError(which + " is not a polygon (depth_field needs polygons)");
    const double depth = feature.value.value_or(std::numeric_limits<double>::quiet_NaN());
    if (!(depth > 0.0) || !std::isfinite(depth))
      throw InputDataError(which + ": its " + field + " is " + std::to_string(depth) + "; a depth must be a finite number above 0 m");
    std::vector<terrain::Ring> rings;
    for (const auto& part : feature.parts) {
      terrain::Ring ring;
      for (const auto& p : part) ring.push_back({p[0], p[1]});
      if (ring.size() > 1 && ring.front() == ring.back()) ring.pop_back();
      rings.push_back(std::move(ring));
    }
    features.emplace_back(std::move(rings), depth);
  }
  return features;
}

void FillPlan::read_source_polygon(SourceGeometry& source, const TriangleMesh& terrain, json& inputs) const {
  if (!settings_.polygon_path) return;
  const std::string& path = *settings_.polygon_path;
  Box box{INFINITY, INFINITY, -INFINITY, -INFINITY};
  const auto to_local = [&](terrain::Ring& ring) {
    for (auto& p : ring) {
      p = {p[0] - terrain.origin[0], p[1] - terrain.origin[1]};
      box.min_x = std::min(box.min_x, p[0]);
      box.min_y = std::min(box.min_y, p[1]);
      box.max_x = std::max(box.max_x, p[0]);
      box.max_y = std::max(box.max_y, p[1]);
    }
  };
  std::vector<terrain::Ring> rings;
  if (settings_.depth_field) {
    for (auto& [feature_rings, depth] : read_feature_depths(path, *settings_.depth_field, terrain.crs_wkt, settings_.assign_crs_wkt)) {
      for (auto& ring : feature_rings) {
        to_local(ring);
        rings.push_back(ring);
      }
      source.features.emplace_back(std::move(feature_rings));
      source.feature_depths.push_back(depth);
    }
  } else {
    rings = io::read_polygon_rings(path, "source_polygon", terrain.crs_wkt, settings_.assign_crs_wkt);
    for (auto& ring : rings) to_local(ring);
  }
  source.polygon.emplace(std::move(rings));
  source.extent.intersect(box);
  if (source.extent.empty()) throw InputDataError("source_polygon '" + path + "': lies outside the terrain");
  inputs["source_polygon"] = {{"path", path}, {"rings", source.polygon->rings().size()}, {"area_m2", source.polygon->area()}};
  if (settings_.depth_field) {
    inputs["source_polygon"]["depth_field"] = *settings_.depth_field;
    inputs["source_polygon"]["depths_m"] = source.feature_depths;
  }
}

void FillPlan::read_surfaces(SourceGeometry& source, const TriangleMesh& terrain, json& inputs, core::Log& log) const {
  const TinHeightField& ground = *source.ground;
  const Box terrain_box{ground.min_x(), ground.min_y(), ground.max_x(), ground.max_y()};
  FillInput& fill = source.fill;
  if (settings_.top_path) {
    source.way = "top and base surfaces";
    source.top_raster.emplace(read_surface(*settings_.top_path, "top_surface", terrain, terrain_box, settings_.assign_crs_wkt, inputs, log));
    if (settings_.base_path) source.base_raster.emplace(read_surface(*settings_.base_path, "base_surface", terrain, terrain_box, settings_.assign_crs_wkt, inputs, log));
    fill.top = &*source.top_raster;
    fill.base = source.base_raster ? static_cast<const HeightField*>(&*source.base_raster) : &ground;
    source.extent.intersect(box_of(source.top_raster->raster().grid));
  } else if (settings_.thickness_path) {
    source.way = "thickness raster";
    source.thickness_raster.emplace(read_surface(*settings_.thickness_path, "thickness", terrain, terrain_box, settings_.assign_crs_wkt, inputs, log));
    std::size_t negative = 0;
    for (const float value : source.thickness_raster->raster().values) negative += value < 0.0f;
    if (negative > 0)
      throw InputDataError("thickness '" + *settings_.thickness_path + "': " + std::to_string(negative) +
                           " cells hold a negative thickness");
    if (settings_.thickness_in_dem) {
      source.way = "thickness raster held in the terrain";
      source.thickened_ground.emplace(ground, *source.thickness_raster, -1.0);
      fill.base = &*source.thickened_ground;
      fill.top = &ground;
    } else {
      source.thickened_ground.emplace(ground, *source.thickness_raster);
      fill.base = &ground;
      fill.top = &*source.thickened_ground;
    }
    const RasterHeightField* thickness = &*source.thickness_raster;
    fill.claims_fill = [thickness](double x, double y) { return thickness->height(x, y) > 0.0; };
    source.extent.intersect(box_of(source.thickness_raster->raster().grid));
    if (!source.polygon) {
      source.reference_volume = source.thickness_raster->positive_volume();
      source.reference_method = "exact integral of the thickness raster as a piecewise-linear surface";
    }
  } else if (settings_.depth) {
    source.way = "source polygon with constant depth";
    source.offset_base.emplace(ground, -*settings_.depth);
    fill.base = &*source.offset_base;
    fill.top = &ground;
    source.reference_volume = *settings_.depth * source.polygon->area();
    source.reference_method = "depth_m times the polygon's area";
  } else if (settings_.depth_field) {
    source.way = "source polygons with a depth each";
    source.feature_base.emplace(ground, source.features, source.feature_depths);
    fill.base = &*source.feature_base;
    fill.top = &ground;
  } else {
    source.way = "source polygon over a failure surface";
    source.failure_raster.emplace(read_surface(*settings_.failure_path, "failure_surface", terrain, terrain_box, settings_.assign_crs_wkt, inputs, log));
    fill.base = &*source.failure_raster;
    fill.top = &ground;
  }
  if (source.polygon) {
    const terrain::PolygonSet* shape = &*source.polygon;
    fill.inside = [shape](double x, double y) { return shape->contains(x, y); };
    if (settings_.depth || settings_.depth_field || settings_.failure_path) fill.claims_fill = [](double, double) { return true; };
  }
  if (settings_.water_table == "raster") {
    source.water_raster.emplace(read_surface(*settings_.water_table_raster, "water_table_raster", terrain,
                                             terrain_box, settings_.assign_crs_wkt, inputs, log));
    fill.water_surface = &*source.water_raster;
  }
  if (source.extent.empty()) throw InputDataError("fill: the source does not overlap the terrain");
}

void FillPlan::read_zones(SourceGeometry& source, const TriangleMesh& terrain, json& inputs) const {
  FillInput& fill = source.fill;
  // The material of zone index z (0: outside every zone) is the table's id z.
  const auto material_of_id = [&](std::int32_t id, const std::string& which) {
    for (std::size_t k = 0; k < settings_.materials.size(); ++k)
      if (settings_.materials[k].id == id) return fill_material(k);
    throw InputDataError(which + " is material id " + std::to_string(id) + ", which /materials does not list");
  };
  fill.materials = {material_of_id(0, "the fill outside every zone")};
  source.material_sources = {"outside every zone"};
  if (!settings_.zones_path) return;
  const std::string& path = *settings_.zones_path;
  io::VectorReadOptions read_options;
  read_options.target_crs_wkt = terrain.crs_wkt;
  read_options.assign_crs_wkt = settings_.assign_crs_wkt;
  const io::VectorData zones = io::read_vector(path, "zones", read_options);
  for (std::size_t k = 0; k < zones.features.size(); ++k) {
    const auto& feature = zones.features[k];
    const std::string which = "zones '" + path + "': feature " + std::to_string(feature.feature_id);
    if (feature.kind != io::GeometryKind::polygon) throw InputDataError(which + " is not a polygon");
    std::vector<terrain::Ring> rings;
    for (const auto& part : feature.parts) {
      terrain::Ring ring;
      for (const auto& p : part) ring.push_back({p[0] - terrain.origin[0], p[1] - terrain.origin[1]});
      rings.push_back(std::move(ring));
    }
    source.zones.emplace_back(std::move(rings));
    fill.materials.push_back(material_of_id(static_cast<std::int32_t>(k + 1), which + " (zone " + std::to_string(k) + ")"));
    source.material_sources.push_back("zone feature " + std::to_string(feature.feature_id));
  }
  const std::vector<terrain::PolygonSet>* zone_shapes = &source.zones;
  fill.zone_at = [zone_shapes](double x, double y) -> std::size_t {
    for (std::size_t k = 0; k < zone_shapes->size(); ++k)
      if ((*zone_shapes)[k].contains(x, y)) return k + 1;
    return 0;
  };
  inputs["zones"] = {{"path", path}, {"zones", source.zones.size()}};
}

void FillPlan::set_lattice_and_water(SourceGeometry& source, const TriangleMesh& terrain) const {
  FillInput& fill = source.fill;
  fill.min_x = source.extent.min_x;
  fill.min_y = source.extent.min_y;
  fill.max_x = source.extent.max_x;
  fill.max_y = source.extent.max_y;
  fill.spacing = settings_.dx;
  fill.lattice = settings_.lattice;
  fill.sub_samples = settings_.sub_samples;
  fill.min_column_volume_fraction = settings_.min_column_volume_fraction;
  fill.gravity = settings_.gravity;
  const std::string& water = settings_.water_table;
  fill.water_table = water == "fill_surface" ? WaterTable::fill_surface
                     : water == "elevation"  ? WaterTable::elevation
                     : water == "raster"     ? WaterTable::raster
                                             : WaterTable::dry;
  if (fill.water_table == WaterTable::elevation)
    fill.water_elevation = *settings_.water_table_elevation - terrain.origin[2];
}

/// The volume between the source's top and base by midpoint quadrature, independent of the
/// particles' 4 x 4 per-column sampling: 16 x 16 per dx^2, capped at 5e7 samples over the
/// lattice extent. Returns the volume [m^3] and says how in `method`.
double quadrature_volume(const FillInput& fill, const Box& extent, double dx, std::string& method) {
  const double area = (extent.max_x - extent.min_x) * (extent.max_y - extent.min_y);
  const double step = std::max(dx / 16.0, std::sqrt(area / 5e7));
  double sum = 0.0;
  for (double y = extent.min_y - dx + 0.5 * step; y < extent.max_y + dx; y += step)
    for (double x = extent.min_x - dx + 0.5 * step; x < extent.max_x + dx; x += step) {
      if (fill.inside && !fill.inside(x, y)) continue;
      const double bottom = fill.base->height(x, y), top = fill.top->height(x, y);
      if (!std::isnan(bottom) && !std::isnan(top)) sum += std::max(top - bottom, 0.0);
    }
  std::ostringstream text;
  text << "midpoint quadrature of max(top - base, 0) on a " << step << " m grid";
  method = text.str();
  return sum * step * step;
}

json FillPlan::summary(const SourceGeometry& source, const FillStatistics& stats, const ParticleSet& particles, const json& inputs,
                       double difference_percent) const {
  double min_z = INFINITY, max_z = -INFINITY;
  double min_x = INFINITY, max_x = -INFINITY, min_y = INFINITY, max_y = -INFINITY;
  for (const auto& p : particles.position) {
    min_x = std::min(min_x, p[0] + particles.origin[0]);
    max_x = std::max(max_x, p[0] + particles.origin[0]);
    min_y = std::min(min_y, p[1] + particles.origin[1]);
    max_y = std::max(max_y, p[1] + particles.origin[1]);
    min_z = std::min(min_z, p[2]);
    max_z = std::max(max_z, p[2]);
  }
  json materials = json::array();
  for (std::size_t k = 0; k < source.fill.materials.size(); ++k) {
    const FillMaterial& material = source.fill.materials[k];
    const material::MaterialEntry& entry = *std::find_if(settings_.materials.begin(), settings_.materials.end(), [&](const auto& m) { return m.id == material.material_id; });
    materials.push_back({{"id", material.material_id},
                         {"source", source.material_sources[k]},
                         {"model", entry.model_name},
                         {"m0", entry.model->rest_state().solid_fraction.value_or(0.0)},
                         {"density_kg_m3", material.density},
                         {"water_density_kg_m3", material.water_density},
                         {"k0", material.k0},
                         {"k0_rule", settings_.k0 ? std::string("given (k0)") : entry.model->rest_state().k0_rule},
                         {"particles", stats.particles_per_material[k]},
                         {"volume_m3", stats.volume_per_material_m3[k]}});
  }
  return {{"inputs", inputs},
          {"parameters", parameters_},
          {"way", source.way},
          {"materials", materials},
          {"initial_state", {{"k0_on", settings_.k0_on}, {"water_table", settings_.water_table}}},
          {"figures",
           {{"particles", stats.particles},
            {"columns", stats.columns},
            {"max_layers", stats.max_layers},
            {"max_thickness_m", stats.max_thickness_m},
            {"thin_columns_merged",
             {{"columns", stats.merged_columns},
              {"volume_m3", stats.merged_volume_m3},
              {"farthest_m", stats.merge_distance_m},
              {"below_m3", settings_.min_column_volume_fraction * settings_.dx * settings_.dx * settings_.dx}}},
            {"volume_particles_m3", stats.volume_m3},
            {"volume_reference_m3", *source.reference_volume},
            {"volume_reference_method", source.reference_method},
            {"volume_difference_percent", difference_percent},
            {"mass_kg", stats.mass_kg},
            {"particle_volume_m3", {{"min", stats.min_particle_volume_m3}, {"max", stats.max_particle_volume_m3}, {"lattice", settings_.dx * settings_.dx * settings_.dx}}},
            {"bounds_m", {{"min_x", min_x}, {"max_x", max_x}, {"min_y", min_y}, {"max_y", max_y}, {"min_z", min_z}, {"max_z", max_z}}}}},
          {"seconds", {{"build", stats.seconds}}}};
}

json FillPlan::execute(core::RunContext& context, core::OutputFolder& folder) {
  core::Log& log = context.log;
  json inputs = json::object();
  const std::string& terrain_path = settings_.terrain_path;
  const TriangleMesh terrain = io::read_terrain_hdf5(terrain_path);
  inputs["terrain"] = {{"path", terrain_path}, {"triangles", terrain.triangles.size()}, {"crs", io::describe_crs(terrain.crs_wkt).name}};
  SourceGeometry source;
  source.ground.emplace(terrain);
  source.extent = {source.ground->min_x(), source.ground->min_y(), source.ground->max_x(), source.ground->max_y()};
  read_source_polygon(source, terrain, inputs);
  read_surfaces(source, terrain, inputs, log);
  read_zones(source, terrain, inputs);
  set_lattice_and_water(source, terrain);

  log.debug("fill: " + source.way + ", dx = " + core::format_figure(settings_.dx) + " m");
  FillStatistics stats;
  ParticleSet particles = build_fill(source.fill, stats, log);
  particles.origin = terrain.origin;
  particles.crs_wkt = terrain.crs_wkt;
  particles.material_table = material::material_table_json(settings_.materials).dump();
  if (!source.reference_volume) source.reference_volume = quadrature_volume(source.fill, source.extent, settings_.dx, source.reference_method);
  const double reference_volume = *source.reference_volume;
  const double difference_percent = 100.0 * (stats.volume_m3 - reference_volume) / reference_volume;
  if (std::abs(difference_percent) > 1.0)
    log.warning("fill: particle volume differs from the reference by " + core::format_figure(difference_percent) +
                "% (thin fill or coarse dx: the bound holds from 5 dx of thickness)");

  log.attach_file(folder.stage("fill.log").string());
  io::write_particles_hdf5(folder.stage("particles.h5"), particles, version_line());
  if (settings_.write_vtk) io::write_particles_vtp(folder.stage("particles.vtp"), particles, settings_.vtk_frame);
  if (stats.merged_columns > 0) {
    std::ostringstream merged;
    merged << "fill: " << stats.merged_columns << " thin columns (" << core::format_figure(stats.merged_volume_m3) << " m^3, below "
           << core::format_figure(settings_.min_column_volume_fraction) << " dx^3 each) merged into their nearest neighbours, at most "
           << core::format_figure(stats.merge_distance_m) << " m away";
    log.info(merged.str());
  }
  std::ostringstream done;
  done << "fill: " << source.way << ", dx " << core::format_figure(settings_.dx) << " m: " << stats.particles << " particles, volume "
       << core::format_figure(stats.volume_m3) << " m^3 (reference " << core::format_figure(reference_volume) << ", "
       << core::format_figure(difference_percent) << "%), mass " << core::format_figure(stats.mass_kg) << " kg";
  log.info(done.str());
  json result = summary(source, stats, particles, inputs, difference_percent);
  result["bed"] = write_bed(source, terrain, stats, particles, folder, log);
  return result;
}

/// Where the particles' columns stand: their distinct (x, y) [m].
std::vector<std::array<double, 2>> column_positions(const ParticleSet& particles) {
  std::vector<std::array<double, 2>> columns;
  columns.reserve(particles.size());
  for (const auto& p : particles.position) columns.push_back({p[0], p[1]});
  std::sort(columns.begin(), columns.end());
  columns.erase(std::unique(columns.begin(), columns.end()), columns.end());
  return columns;
}

json FillPlan::write_bed(const SourceGeometry& source, const TriangleMesh& terrain, const FillStatistics& stats, const ParticleSet& particles,
                         core::OutputFolder& folder, core::Log& log) const {
  const PlanBox extent{source.extent.min_x, source.extent.min_y, source.extent.max_x, source.extent.max_y};
  const Bed bed = make_bed(terrain, source.fill, extent, column_positions(particles), settings_.dx / 2.0, settings_.bed_tolerance_m, log);
  if (bed.mesh.triangles.empty()) return nullptr;
  io::write_terrain_hdf5(folder.stage("bed.h5"), bed.mesh, version_line());
  const double difference_percent = 100.0 * (bed.volume_removed_m3 - stats.volume_m3) / stats.volume_m3;
  std::ostringstream text;
  text << "fill: the source lies below the terrain's surface: bed.h5 is the terrain with it removed (" << bed.mesh.triangles.size()
       << " triangles, " << core::format_figure(bed.volume_removed_m3) << " m^3 removed, " << core::format_figure(difference_percent)
       << "% from the particles'); give it to simulate and post as their terrain";
  log.info(text.str());
  if (std::abs(difference_percent) > 1.0)
    log.warning("fill: the volume between the terrain and bed.h5 differs from the particles' by " + core::format_figure(difference_percent) +
                "% (a source thin against dx, or a bed_tolerance_m large against its depth)");
  return {{"path", "bed.h5"},
          {"triangles", bed.mesh.triangles.size()},
          {"vertices", bed.mesh.vertices.size()},
          {"cell_m", bed.cell_m},
          {"tolerance_m", bed.tolerance_m},
          {"max_error_m", bed.max_error_m},
          {"lowered_cells", bed.lowered_cells},
          {"volume_removed_m3", bed.volume_removed_m3},
          {"volume_difference_percent", difference_percent},
          {"seconds", bed.seconds}};
}

}  // namespace

void register_stages(core::StageRegistry& registry) {
  registry.add(std::make_unique<core::PlannedStage<FillPlan>>(
      "fill", "Source volume -> SPH particles with a geostatic initial state (particles.h5, particles.vtp, fill.json)",
      fill_options().options()));
}

}  // namespace runout::fill
