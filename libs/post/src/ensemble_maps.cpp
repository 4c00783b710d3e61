#include "runout/post/ensemble_maps.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <optional>

#include "runout/core/progress.hpp"
#include "runout/core/triangle_mesh.hpp"
#include "runout/io/crs.hpp"
#include "runout/io/polygons.hpp"
#include "runout/io/raster.hpp"
#include "runout/io/terrain_file.hpp"
#include "runout/post/figure.hpp"
#include "runout/post/probability.hpp"

namespace runout::post {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

/// One PNG map of an ensemble: a band of its rasters in viridis, cells below `clear_below`
/// left clear, the outline of the cells at or above it in black.
struct EnsembleMap {
  std::string file, title, band_label, outline_label, clear_note;
  std::vector<float> values;
  double clear_below = 0.0;
};

/// Draws `maps` (all on `grid`) over the terrain hillshade of the members' post stage, with its
/// surveyed outline and `surveyed_label` when it has one; the terrain is sampled once for all.
void draw_maps(const EnsembleMapsRequest& request, const io::GridGeometry& grid, const std::string& crs_wkt, const std::vector<EnsembleMap>& maps) {
  const json& options = request.post_options;
  DepositMap frame;
  frame.crs_name = io::describe_crs(crs_wkt).name + " (grid north up)";
  frame.thickness_grid = grid;
  std::optional<TriangleMesh> terrain;
  if (options.is_object() && options.contains("terrain")) terrain = io::read_terrain_hdf5(options.at("terrain").get<std::string>());
  if (options.is_object() && options.contains("surveyed_outline")) {
    const std::string assign_crs =
        options.contains("assign_crs") ? io::crs_wkt_from_user_input(options.at("assign_crs").get<std::string>(), "post: /assign_crs") : "";
    frame.surveyed_outline = io::read_polygon_rings(options.at("surveyed_outline").get<std::string>(), "surveyed outline", crs_wkt, assign_crs);
    frame.surveyed_label = options.value("surveyed_label", std::string("surveyed outline"));
  }
  frame_map_over_terrain(frame, terrain ? &*terrain : nullptr);
  for (const auto& drawn : maps) {
    DepositMap map = frame;
    map.title = drawn.title;
    map.thickness.assign(drawn.values.begin(), drawn.values.end());
    map.threshold_m = drawn.clear_below;
    map.thickness_label = drawn.band_label;
    map.clear_note = drawn.clear_note;
    map.outline_label = drawn.outline_label;
    map.simulated_outline = threshold_rings(grid, crs_wkt, map.thickness, map.threshold_m);
    write_deposit_map_png(request.claim(request.folder / drawn.file), map);
  }
}

}  // namespace

json write_ensemble_maps(const EnsembleMapsRequest& request) {
  const std::vector<fs::path>& post_folders = request.member_folders;
  if (post_folders.empty()) return {{"maps", nullptr}, {"why_none", "no member's chain ended in a post stage that ran"}};
  // The members' own rasters: thickness in metres, speed in m/s, pressure in kPa, as stored.
  io::RasterReadOptions as_stored;
  as_stored.values_are_heights = false;
  const auto read = [&](const fs::path& file) { return io::read_elevation_raster(file, "ensemble member raster", as_stored); };
  const io::Raster first = read(post_folders.front() / "deposit_thickness.tif");
  io::GridGeometry grid = first.grid;
  double east = grid.origin_x + grid.columns * grid.cell_width, south = grid.origin_y - grid.rows * grid.cell_height;
  std::vector<std::map<std::string, io::Raster>> rasters(post_folders.size());
  bool with_max = true, with_pressure = true;  // snapshots' rasters in every member; peak pressure (since 2026-12-22) too
  for (std::size_t m = 0; m < post_folders.size(); ++m) {
    for (const char* name : {"deposit_thickness", "max_thickness", "max_speed", "max_pressure"}) {
      const fs::path file = post_folders[m] / (std::string(name) + ".tif");
      if (!fs::exists(file)) {
        (std::string(name) == "max_pressure" ? with_pressure : with_max) = false;
        continue;
      }
      const io::Raster& raster = rasters[m].emplace(name, read(file)).first->second;
      grid.origin_x = std::min(grid.origin_x, raster.grid.origin_x);
      grid.origin_y = std::max(grid.origin_y, raster.grid.origin_y);
      east = std::max(east, raster.grid.origin_x + raster.grid.columns * raster.grid.cell_width);
      south = std::min(south, raster.grid.origin_y - raster.grid.rows * raster.grid.cell_height);
    }
  }
  grid.columns = static_cast<int>(std::ceil((east - grid.origin_x) / grid.cell_width - 1e-6));
  grid.rows = static_cast<int>(std::ceil((grid.origin_y - south) / grid.cell_height - 1e-6));
  const auto aligned = [&](const char* name) {
    std::vector<std::vector<float>> members;
    for (auto& member : rasters) members.push_back(io::resample_onto_grid(member.at(name), grid));
    return members;
  };
  json files = json::array();
  const auto write = [&](const char* file, const std::vector<std::vector<float>>& bands, const std::vector<std::string>& names) {
    std::vector<const std::vector<float>*> pointers;
    for (const auto& band : bands) pointers.push_back(&band);
    io::write_geotiff(request.claim(request.folder / file), grid, first.crs_wkt, pointers, names,
                      {{"stage", "ensemble"}, {"ensemble.name", request.name}, {"ensemble.members", std::to_string(post_folders.size())}});
    files.push_back((request.folder / file).string());
  };
  // Each band is drawn too: the exceedances as probabilities (clear where no member passed the
  // threshold), the percentiles as thicknesses (clear below the first thickness threshold).
  const std::size_t members = post_folders.size();
  const std::string of_members = " (" + std::to_string(members) + " members)";
  std::vector<EnsembleMap> maps;
  const auto exceedance = [&](const char* file, const char* what, const char* unit, const std::vector<std::vector<float>>& values,
                              const std::vector<double>& thresholds) {
    std::vector<std::vector<float>> bands;
    std::vector<std::string> names;
    for (const double t : thresholds) {
      bands.push_back(exceedance_probability(values, t));
      names.push_back(std::string("P(") + what + " > " + core::format_figure(t) + " " + unit + ")");
      std::string picture = fs::path(file).stem().string() + "_" + core::format_figure(t) + unit + ".png";
      std::replace(picture.begin(), picture.end(), '/', '_');
      maps.push_back({picture, request.name + ": " + names.back() + of_members, names.back(), "some member above " + core::format_figure(t) + " " + unit,
                      "clear where no member is above it", bands.back(), 0.5 / static_cast<double>(members)});
    }
    write(file, bands, names);
  };
  const std::vector<std::vector<float>> final_thickness = aligned("deposit_thickness");
  exceedance("exceedance_final_thickness.tif", "final thickness", "m", final_thickness, request.thickness_thresholds);
  const std::vector<std::pair<double, const char*>> percentiles = {{0.1, "p10"}, {0.5, "p50"}, {0.9, "p90"}};
  std::vector<std::vector<float>> percentile_bands;
  std::vector<std::string> percentile_names;
  const double thin = request.thickness_thresholds.front();
  for (const auto& [share, name] : percentiles) {
    percentile_bands.push_back(member_percentile(final_thickness, share));
    percentile_names.push_back(std::string(name) + " of the final thickness [m]");
    maps.push_back({std::string("thickness_") + name + ".png", request.name + ": " + name + " of the final thickness" + of_members,
                    percentile_names.back(), std::string(name) + " above " + core::format_figure(thin) + " m", "", percentile_bands.back(), thin});
  }
  write("thickness_percentiles.tif", percentile_bands, percentile_names);
  std::vector<float> reached = exceedance_probability(final_thickness, thin);
  std::string reached_what = "final thickness";  // short: the colour bar's title
  if (with_max) {
    const std::vector<std::vector<float>> max_thickness = aligned("max_thickness");
    exceedance("exceedance_max_thickness.tif", "largest thickness over time", "m", max_thickness, request.thickness_thresholds);
    exceedance("exceedance_max_speed.tif", "largest speed", "m/s", aligned("max_speed"), request.speed_thresholds);
    if (with_pressure)
      exceedance("exceedance_max_pressure.tif", "peak pressure", "kPa", aligned("max_pressure"), request.pressure_thresholds);
    reached = exceedance_probability(max_thickness, thin);
    reached_what = "max. thickness";
  }
  // The headline map: the probability that a place is reached (the band of the first
  // threshold, drawn under its own name in place of that band's picture).
  const std::string reached_band = with_max ? "exceedance_max_thickness_" : "exceedance_final_thickness_";
  maps.erase(std::remove_if(maps.begin(), maps.end(), [&](const EnsembleMap& m) { return m.file == reached_band + core::format_figure(thin) + "m.png"; }),
             maps.end());
  maps.insert(maps.begin(), EnsembleMap{"probability_reached.png", request.name + ": probability of being reached" + of_members,
                                        "P(" + reached_what + " > " + core::format_figure(thin) + " m)", "reached by any member", "clear where no member reached",
                                        reached, 0.5 / static_cast<double>(members)});
  draw_maps(request, grid, first.crs_wkt, maps);
  for (const auto& map : maps) files.push_back((request.folder / map.file).string());
  return {{"maps", files},
          {"members", members},
          {"grid", {{"west_m", grid.origin_x}, {"north_m", grid.origin_y}, {"cell_m", grid.cell_width}, {"columns", grid.columns}, {"rows", grid.rows}}},
          {"thickness_thresholds_m", request.thickness_thresholds}, {"speed_thresholds_m_s", request.speed_thresholds},
          {"over_time", with_max}};
}

}  // namespace runout::post
