#include "runout/site/site_stage.hpp"

#include <cmath>
#include <memory>
#include <numbers>
#include <string>

#include "runout/core/progress.hpp"
#include "runout/core/error.hpp"
#include "runout/core/json_file.hpp"
#include "runout/io/crs.hpp"
#include "runout/io/polygons.hpp"
#include "runout/io/raster.hpp"
#include "runout/site/shenzhen_site.hpp"

namespace runout::site {

namespace {

using core::OptionType;
using nlohmann::json;
namespace fs = std::filesystem;

const char* const reconstruction_note =
    "reconstructed from the published length 1100 m, width 150-630 m and area 0.38 km2 (Yin et al. 2016; Gao et al. 2017); NOT a survey";

core::OptionSet declare_options() {
  core::OptionSet options("site");
  options.add("output", OptionType::path, "Output folder (created if missing)").set_required();
  options.add("cell_size_m", OptionType::number, "Raster cell size [m]; must divide the 2000 m x 2500 m extent")
      .set_default(5.0)
      .set_minimum(0.0, true);
  options.add("terraces", OptionType::integer, "Benches of the landfill face (0: a planar 40 % face; the paper's 'ten storeys': 10)")
      .set_default(0)
      .set_minimum(0.0)
      .set_maximum(20.0);
  options.add("plain_fall", OptionType::number,
              "Fall of the plain north of the slope below the lip [-] (an assumption of docs/shenzhen_site.md; a probe of how much "
              "the plain decides the runout)")
      .set_default(kDefaultPlainFall)
      .set_minimum(-0.05)
      .set_maximum(0.1);
  return options;
}

/// Writes the outline ring (local frame) as one polygon feature in EPSG:32649 with its
/// provenance attributes.
void write_outline(const fs::path& path, const char* driver_name, const std::vector<std::array<double, 2>>& ring, double area) {
  io::PolygonFeature feature;
  io::PlanRing world;
  for (const auto& p : ring) world.push_back({SiteFrame::easting + p[0], SiteFrame::northing + p[1]});
  feature.rings = {world};
  feature.attributes = {{"reconstruction", 1LL}, {"source", std::string(reconstruction_note)}, {"area_m2", area}};
  io::write_polygon_features(path, driver_name, "deposit_reconstructed", "EPSG:" + std::to_string(SiteFrame::epsg), {feature},
                             "site: outline");
}

/// The site's options, parsed and checked: a cell that divides the site and a bench count that
/// makes benches.
class SitePlan final : public core::StagePlan {
 public:
  SitePlan(const json& config, const std::string& source)
      : config_(config),
        output_(config.at("output").get<std::string>()),
        cell_(config.at("cell_size_m").get<double>()),
        terraces_(config.at("terraces").get<int>()),
        plain_fall_(config.at("plain_fall").get<double>()) {
    const double columns = (SiteFrame::east - SiteFrame::west) / cell_, rows = (SiteFrame::north - SiteFrame::south) / cell_;
    if (std::abs(columns - std::round(columns)) > 1e-9 * columns || std::abs(rows - std::round(rows)) > 1e-9 * rows)
      throw ConfigError(source + ": /cell_size_m: " + core::format_figure(cell_) + " does not divide the site's 2000 m x 2500 m");
    if (terraces_ == 1) throw ConfigError(source + ": /terraces: 1 bench is a planar face; give 0 or 2 and more");
  }
  fs::path output_folder() const override { return output_; }
  json execute(core::RunContext& context, core::OutputFolder& folder) override;

 private:
  json config_;
  fs::path output_;
  double cell_;
  int terraces_;
  double plain_fall_;
};

json SitePlan::execute(core::RunContext& context, core::OutputFolder& folder) {
  io::initialise_gdal();
  io::GridGeometry grid;
  grid.columns = static_cast<int>(std::round((SiteFrame::east - SiteFrame::west) / cell_));
  grid.rows = static_cast<int>(std::round((SiteFrame::north - SiteFrame::south) / cell_));
  grid.cell_width = grid.cell_height = cell_;
  grid.origin_x = SiteFrame::easting + SiteFrame::west;
  grid.origin_y = SiteFrame::northing + SiteFrame::north;
  std::vector<float> bedrock(grid.cell_count()), thickness(grid.cell_count()), surface(grid.cell_count());
  double volume = 0.0, thickest = 0.0, steepest_deg = 0.0;
  std::size_t filled = 0;
  for (int r = 0; r < grid.rows; ++r)
    for (int c = 0; c < grid.columns; ++c) {
      // Cell centres in the local frame: each cell holds the surfaces' value at its centre.
      const double x = grid.centre_x(c) - SiteFrame::easting, y = grid.centre_y(r) - SiteFrame::northing;
      const double b = bedrock_elevation(x, y, plain_fall_), t = fill_thickness(x, y, terraces_);
      const std::size_t k = grid.index(c, r);
      bedrock[k] = static_cast<float>(b);
      thickness[k] = static_cast<float>(t);
      surface[k] = static_cast<float>(b + t);
      volume += t * cell_ * cell_;
      thickest = std::max(thickest, t);
      filled += t > 0 ? 1 : 0;
    }
  // The steepest slope along the flow path (x = 0 north of the lip crest), at 0.5 m steps.
  for (double y = 0.0; y < SiteFrame::north; y += 0.5)
    steepest_deg = std::max(steepest_deg, std::atan((centreline_elevation(y, plain_fall_) - centreline_elevation(y + 0.5, plain_fall_)) / 0.5) *
                                              180.0 / std::numbers::pi);
  const auto ring = reconstructed_deposit_outline();
  double area = 0.0;
  for (std::size_t k = 0; k < ring.size(); ++k) {
    const auto& p = ring[k];
    const auto& q = ring[(k + 1) % ring.size()];
    area += 0.5 * (p[0] * q[1] - q[0] * p[1]);
  }

  context.log.attach_file(folder.stage("site.log").string());
  const std::string crs = io::crs_wkt_from_epsg(SiteFrame::epsg);
  const io::RasterMetadata metadata = core::stage_provenance("site", config_);
  io::write_geotiff(folder.stage("bedrock.tif"), grid, crs, {&bedrock}, {"bedrock: the ground before filling [m]"}, metadata);
  io::write_geotiff(folder.stage("fill_thickness.tif"), grid, crs, {&thickness}, {"landfill thickness [m]"}, metadata);
  io::write_geotiff(folder.stage("landfill_surface.tif"), grid, crs, {&surface}, {"ground before the failure [m]"}, metadata);
  write_outline(folder.stage("deposit_outline_reconstructed.gpkg"), "GPKG", ring, area);
  write_outline(folder.stage("deposit_outline_reconstructed.geojson"), "GeoJSON", ring, area);
  context.log.info("site: fill " + core::format_figure(volume / 1e6) + " million m^3 on " + std::to_string(grid.columns) + " x " +
                   std::to_string(grid.rows) + " cells of " + core::format_figure(cell_) + " m");
  return {{"inputs", json::object()},
          {"parameters", config_},
          {"reconstruction", true},
          {"documentation", "docs/shenzhen_site.md"},
          {"frame", {{"epsg", SiteFrame::epsg}, {"origin_easting_m", SiteFrame::easting}, {"origin_northing_m", SiteFrame::northing},
                     {"x_m", {SiteFrame::west, SiteFrame::east}}, {"y_m", {SiteFrame::south, SiteFrame::north}}}},
          {"grid", {{"columns", grid.columns}, {"rows", grid.rows}, {"cell_m", cell_}, {"west_m", grid.origin_x}, {"north_m", grid.origin_y}}},
          {"figures",
           {{"fill_volume_m3", volume},
            {"fill_cells", filled},
            {"fill_max_thickness_m", thickest},
            {"landfill_toe_y_m", landfill_toe_y()},
            {"lip_crest_m", bedrock_elevation(0, 0)},
            {"pit_floor_m", bedrock_elevation(0, -100)},
            {"plain_at_outline_toe_m", bedrock_elevation(0, 940, plain_fall_)},
            {"steepest_flow_path_slope_deg", steepest_deg},
            {"outline", {{"vertices", ring.size()}, {"area_m2", area}, {"note", reconstruction_note}}}}}};
}

}  // namespace

void register_stages(core::StageRegistry& registry) {
  registry.add(std::make_unique<core::PlannedStage<SitePlan>>(
      "site", "The synthetic Shenzhen-like site (docs/shenzhen_site.md): bedrock, fill thickness and landfill GeoTIFFs in UTM 49N, the "
                                                        "reconstructed deposit outline, site.json",
      declare_options()));
}

}  // namespace runout::site
