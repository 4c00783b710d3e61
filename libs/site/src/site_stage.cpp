#include "runout/site/site_stage.hpp"

#include <gdal_priv.h>
#include <ogrsf_frmts.h>

#include <chrono>
#include <cmath>
#include <memory>
#include <numbers>
#include <string>

#include "runout/core/error.hpp"
#include "runout/io/crs.hpp"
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
  GDALDriver* driver = GetGDALDriverManager()->GetDriverByName(driver_name);
  if (driver == nullptr) throw Error(std::string("site: GDAL has no ") + driver_name + " driver");
  io::MemoryFile memory(std::string(".") + driver_name);
  std::unique_ptr<GDALDataset, void (*)(GDALDataset*)> out(driver->Create(memory.name().c_str(), 0, 0, 0, GDT_Unknown, nullptr),
                                                           [](GDALDataset* d) { GDALClose(d); });
  if (!out) throw Error("site: cannot create '" + path.string() + "'");
  OGRSpatialReference srs;
  srs.SetAxisMappingStrategy(OAMS_TRADITIONAL_GIS_ORDER);
  srs.importFromEPSG(SiteFrame::epsg);
  OGRLayer* layer = out->CreateLayer("deposit_reconstructed", &srs, wkbPolygon, nullptr);
  if (layer == nullptr) throw Error("site: cannot create the outline layer in '" + path.string() + "'");
  OGRFieldDefn reconstruction("reconstruction", OFTInteger), source("source", OFTString), area_field("area_m2", OFTReal);
  layer->CreateField(&reconstruction);
  layer->CreateField(&source);
  layer->CreateField(&area_field);
  OGRFeature feature(layer->GetLayerDefn());
  feature.SetField("reconstruction", 1);
  feature.SetField("source", reconstruction_note);
  feature.SetField("area_m2", area);
  OGRLinearRing linear;
  for (const auto& p : ring) linear.addPoint(SiteFrame::easting + p[0], SiteFrame::northing + p[1]);
  linear.closeRings();
  OGRPolygon polygon;
  polygon.addRing(&linear);
  feature.SetGeometry(&polygon);
  if (layer->CreateFeature(&feature) != OGRERR_NONE) throw Error("site: cannot write the outline to '" + path.string() + "'");
  out.reset();
  memory.publish(path, "site: outline");
}

/// The checks across options: a cell that divides the site and a bench count that makes
/// benches. `pipeline validate` runs them before any stage starts.
/// \throws ConfigError naming the key.
void check_option_combinations(const json& config, const std::string& source) {
  const double cell = config.at("cell_size_m").get<double>();
  const double columns = (SiteFrame::east - SiteFrame::west) / cell, rows = (SiteFrame::north - SiteFrame::south) / cell;
  if (std::abs(columns - std::round(columns)) > 1e-9 * columns || std::abs(rows - std::round(rows)) > 1e-9 * rows)
    throw ConfigError(source + ": /cell_size_m: " + std::to_string(cell) + " does not divide the site's 2000 m x 2500 m");
  if (config.at("terraces").get<int>() == 1) throw ConfigError(source + ": /terraces: 1 bench is a planar face; give 0 or 2 and more");
}

class SiteStage final : public core::Stage {
 public:
  SiteStage() : options_(declare_options()) {}
  std::string name() const override { return "site"; }
  std::string description() const override {
    return "The synthetic Shenzhen-like site (docs/shenzhen_site.md): bedrock, fill thickness and landfill GeoTIFFs in UTM 49N, the "
           "reconstructed deposit outline, site.json";
  }
  const core::OptionSet& options() const override { return options_; }

  void check_configuration(const json& config, const std::string& source) const override {
    check_option_combinations(options_.validate(config, source), source);
  }
  json run(const json& raw_config, core::RunContext& context) const override {
    const auto start_clock = std::chrono::steady_clock::now();
    const json config = options_.validate(raw_config, context.config_source);
    io::initialise_gdal();
    const double cell = config.at("cell_size_m").get<double>();
    const int terraces = config.at("terraces").get<int>();
    const double plain_fall = config.at("plain_fall").get<double>();
    check_option_combinations(config, context.config_source);
    const double width = SiteFrame::east - SiteFrame::west, height = SiteFrame::north - SiteFrame::south;
    const double columns = width / cell, rows = height / cell;

    io::GridGeometry grid;
    grid.columns = static_cast<int>(std::round(columns));
    grid.rows = static_cast<int>(std::round(rows));
    grid.cell_width = grid.cell_height = cell;
    grid.origin_x = SiteFrame::easting + SiteFrame::west;
    grid.origin_y = SiteFrame::northing + SiteFrame::north;
    std::vector<float> bedrock(grid.cell_count()), thickness(grid.cell_count()), surface(grid.cell_count());
    double volume = 0.0, thickest = 0.0, steepest_deg = 0.0;
    std::size_t filled = 0;
    for (int r = 0; r < grid.rows; ++r)
      for (int c = 0; c < grid.columns; ++c) {
        // Cell centres in the local frame: each cell holds the surfaces' value at its centre.
        const double x = grid.centre_x(c) - SiteFrame::easting, y = grid.centre_y(r) - SiteFrame::northing;
        const double b = bedrock_elevation(x, y, plain_fall), t = fill_thickness(x, y, terraces);
        const std::size_t k = grid.index(c, r);
        bedrock[k] = static_cast<float>(b);
        thickness[k] = static_cast<float>(t);
        surface[k] = static_cast<float>(b + t);
        volume += t * cell * cell;
        thickest = std::max(thickest, t);
        filled += t > 0 ? 1 : 0;
      }
    // The steepest slope along the flow path (x = 0 north of the lip crest), at 0.5 m steps.
    for (double y = 0.0; y < SiteFrame::north; y += 0.5)
      steepest_deg = std::max(steepest_deg, std::atan((centreline_elevation(y, plain_fall) - centreline_elevation(y + 0.5, plain_fall)) / 0.5) * 180.0 / std::numbers::pi);
    const auto ring = reconstructed_deposit_outline();
    double area = 0.0;
    for (std::size_t k = 0; k < ring.size(); ++k) {
      const auto& p = ring[k];
      const auto& q = ring[(k + 1) % ring.size()];
      area += 0.5 * (p[0] * q[1] - q[0] * p[1]);
    }

    core::OutputFolder folder(config.at("output").get<std::string>());
    context.log.attach_file(folder.stage("site.log").string());
    const std::string crs = io::crs_wkt_from_epsg(SiteFrame::epsg);
    io::write_geotiff(folder.stage("bedrock.tif"), grid, crs, {&bedrock}, {"bedrock: the ground before filling [m]"});
    io::write_geotiff(folder.stage("fill_thickness.tif"), grid, crs, {&thickness}, {"landfill thickness [m]"});
    io::write_geotiff(folder.stage("landfill_surface.tif"), grid, crs, {&surface}, {"ground before the failure [m]"});
    write_outline(folder.stage("deposit_outline_reconstructed.gpkg"), "GPKG", ring, area);
    write_outline(folder.stage("deposit_outline_reconstructed.geojson"), "GeoJSON", ring, area);
    json summary = core::summary_header("site", context);
    summary.update({{"inputs", json::object()},
                    {"parameters", config},
                    {"reconstruction", true},
                    {"documentation", "docs/shenzhen_site.md"},
                    {"frame", {{"epsg", SiteFrame::epsg}, {"origin_easting_m", SiteFrame::easting}, {"origin_northing_m", SiteFrame::northing},
                               {"x_m", {SiteFrame::west, SiteFrame::east}}, {"y_m", {SiteFrame::south, SiteFrame::north}}}},
                    {"grid", {{"columns", grid.columns}, {"rows", grid.rows}, {"cell_m", cell}, {"west_m", grid.origin_x}, {"north_m", grid.origin_y}}},
                    {"figures",
                     {{"fill_volume_m3", volume},
                      {"fill_cells", filled},
                      {"fill_max_thickness_m", thickest},
                      {"landfill_toe_y_m", landfill_toe_y()},
                      {"lip_crest_m", bedrock_elevation(0, 0)},
                      {"pit_floor_m", bedrock_elevation(0, -100)},
                      {"plain_at_outline_toe_m", bedrock_elevation(0, 940, plain_fall)},
                      {"steepest_flow_path_slope_deg", steepest_deg},
                      {"outline", {{"vertices", ring.size()}, {"area_m2", area}, {"note", reconstruction_note}}}}}});
    context.log.info("site: fill " + std::to_string(volume / 1e6) + " million m^3 on " + std::to_string(grid.columns) + " x " +
                     std::to_string(grid.rows) + " cells of " + std::to_string(cell) + " m");
    core::finish_stage(folder, summary, context.log, "site", start_clock);
    return summary;
  }

 private:
  core::OptionSet options_;
};

}  // namespace

void register_stages(core::StageRegistry& registry) { registry.add(std::make_unique<SiteStage>()); }

}  // namespace runout::site
