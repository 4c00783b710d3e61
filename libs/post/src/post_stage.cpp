#include "runout/post/post_stage.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <memory>
#include <optional>
#include <sstream>
#include <string>

#include "runout/core/error.hpp"
#include "runout/core/files.hpp"
#include "runout/core/json_file.hpp"
#include "runout/core/output_folder.hpp"
#include "runout/core/version.hpp"
#include "runout/io/particle_file.hpp"
#include "runout/io/terrain_file.hpp"
#include "runout/io/vector.hpp"
#include "runout/io/vtk_writer.hpp"
#include "runout/io/crs.hpp"
#include "runout/io/raster.hpp"
#include "runout/post/compare.hpp"
#include "runout/post/deposit.hpp"
#include "runout/post/figure.hpp"
#include "runout/post/outline.hpp"

namespace runout::post {

namespace {

/// The value at rank round(q (n - 1)) of `sorted` (ascending, not empty): the nearest-rank
/// quantile q of a particle field.
double nearest_rank(const std::vector<double>& sorted, double q) {
  return sorted[static_cast<std::size_t>(std::llround(q * static_cast<double>(sorted.size() - 1)))];
}

namespace fs = std::filesystem;
using core::OptionType;
using nlohmann::json;
using Clock = std::chrono::steady_clock;

core::OptionSet declare_options() {
  core::OptionSet options("post");
  options.add("simulate", OptionType::path, "Output folder of a finished `runout simulate` run").set_required();
  options.add("output", OptionType::path, "Output folder (created if missing)").set_required();
  options.add("threshold_m", OptionType::number, "Thickness that bounds the deposit outline and area [m]")
      .set_default(0.5)
      .set_minimum(0.0, true);
  options.add("surveyed_outline", OptionType::path,
              "Vector file of the surveyed deposit (any OGR format, any CRS: reprojected) to compare the outline with");
  options.add("cell_size_m", OptionType::number,
              "Cell size of the deposit rasters [m], on the DEM's lattice; default: the DEM's cell divided into as many parts as "
              "come closest to the particle spacing dx (dx without a terrain)")
      .set_minimum(0.0, true);
  options.add("particle_volume", OptionType::string,
              "Volume each particle places in the rasters: start (the fill's volume: mass at its initial density) or end "
              "(mass over the density the solver ends with)")
      .set_default("start")
      .set_choices({"start", "end"});
  options.add("title", OptionType::string, "Title of the deposit map; default: the simulate run's folder");
  return options;
}

/// The largest final kinetic energy, as a share of the peak, of a flow post calls at rest.
constexpr double kRestEnergyShare = 0.01;

/// The E_k(t) samples of simulate's energy.csv: time, kinetic energy, largest speed.
std::vector<std::array<double, 3>> read_energy(const fs::path& path) {
  std::ifstream file(path);
  if (!file) throw InputDataError("simulate output: '" + path.string() + "' is missing");
  std::string line;
  std::getline(file, line);
  if (line != "time_s,kinetic_energy_J,max_speed_m_s") throw InputDataError("'" + path.string() + "': not simulate's energy.csv");
  std::vector<std::array<double, 3>> samples;
  for (std::size_t row = 2; std::getline(file, line); ++row) {
    std::array<double, 3> sample{};
    std::istringstream fields(line);
    char comma = 0;
    if (!(fields >> sample[0] >> comma >> sample[1] >> comma >> sample[2]) || !std::isfinite(sample[1]) || !std::isfinite(sample[2]))
      throw InputDataError("'" + path.string() + "': line " + std::to_string(row) + " is not three finite numbers");
    samples.push_back(sample);
  }
  if (samples.empty()) throw InputDataError("'" + path.string() + "': holds no sample");
  return samples;
}

class PostStage final : public core::Stage {
 public:
  PostStage() : options_(declare_options()) {}
  std::string name() const override { return "post"; }
  std::string description() const override {
    return "Deposit thickness raster, outline, runout metrics and E_k(t) of a simulate run (GeoTIFF, GeoJSON, GeoPackage, post.json)";
  }
  const core::OptionSet& options() const override { return options_; }
  json run(const json& raw_config, core::RunContext& context) const override;

 private:
  core::OptionSet options_;
};

json PostStage::run(const json& raw_config, core::RunContext& context) const {
  core::Log& log = context.log;
  const auto start_clock = Clock::now();
  const json config = options_.validate(raw_config, context.config_source);
  io::initialise_gdal();

  // ---- 1. Read and check every input. --------------------------------------------------------
  const fs::path run = config.at("simulate").get<std::string>();
  const std::string in_run = "simulate output '" + run.string() + "'";
  if (!fs::is_directory(run)) throw InputDataError(in_run + ": is not a folder");
  if (!fs::exists(run / "simulate.json")) throw InputDataError(in_run + ": has no simulate.json (not a finished simulate run)");
  const json simulated = core::read_json_file(run / "simulate.json");
  if (simulated.value("stage", "") != "simulate") throw InputDataError(in_run + ": simulate.json is not a simulate summary");
  const fs::path start_path = simulated.at("inputs").at("particles").at("path").get<std::string>();
  if (!fs::exists(start_path))
    throw InputDataError(in_run + ": its start particles '" + start_path.string() + "' are missing (run post where simulate ran)");
  const ParticleSet start = io::read_particles_hdf5(start_path);
  const ParticleSet end = io::read_particles_hdf5(run / "final_particles.h5");
  if (start.size() != end.size() || start.origin != end.origin || start.crs_wkt != end.crs_wkt)
    throw InputDataError(in_run + ": final_particles.h5 is not from the scene of '" + start_path.string() + "' (" +
                         std::to_string(end.size()) + " against " + std::to_string(start.size()) + " particles, or another origin or CRS)");
  if (end.size() == 0) throw InputDataError(in_run + ": holds no particles");
  for (std::size_t n = 0; n < end.size(); ++n)
    for (int d = 0; d < 3; ++d)
      if (!std::isfinite(end.position[n][d]) || !std::isfinite(end.volume[n]))
        throw InputDataError(in_run + ": particle " + std::to_string(n) + " of final_particles.h5 is not finite");
  if (end.crs_wkt.empty()) throw InputDataError(in_run + ": the particles carry no CRS");
  const auto energy = read_energy(run / "energy.csv");
  // The terrain the run used (none for a scene of planes), and the DEM lattice the terrain
  // stage resampled it on (terrain_tin.tif beside terrain.h5), which the rasters nest in.
  std::optional<TriangleMesh> terrain;
  std::optional<io::GridGeometry> dem_grid;
  fs::path terrain_path;
  if (const json& input = simulated.at("inputs").value("terrain", json(nullptr)); input.is_object() && input.contains("path")) {
    terrain_path = input.at("path").get<std::string>();
    if (!fs::exists(terrain_path))
      throw InputDataError(in_run + ": its terrain '" + terrain_path.string() + "' is missing (run post where simulate ran)");
    terrain = io::read_terrain_hdf5(terrain_path);
    if (const fs::path tin = terrain_path.parent_path() / "terrain_tin.tif"; fs::exists(tin)) {
      io::RasterReadOptions read_options;
      read_options.target_crs_wkt = end.crs_wkt;
      dem_grid = io::read_elevation_raster(tin, "terrain stage raster", read_options).grid;
    }
  }
  // The surveyed outline, reprojected to the run's CRS, and the study area (the terrain's
  // plan extent) in which the true negatives of the comparison are counted.
  std::optional<std::string> surveyed_wkt;
  json surveyed_input = nullptr;
  double study_area = 0.0;
  if (const auto path = core::optional_text(config, "surveyed_outline")) {
    io::VectorReadOptions read_options;
    read_options.target_crs_wkt = end.crs_wkt;
    const io::VectorData surveyed = io::read_vector(*path, "surveyed outline", read_options);
    std::vector<std::vector<std::array<double, 3>>> rings;
    for (const auto& feature : surveyed.features) {
      if (feature.kind == io::GeometryKind::point)
        throw InputDataError("surveyed outline '" + *path + "': feature " + std::to_string(feature.feature_id) + " is a point");
      for (const auto& part : feature.parts)
        if (feature.kind == io::GeometryKind::polygon || (part.size() > 3 && part.front() == part.back())) rings.push_back(part);
    }
    if (rings.empty()) throw InputDataError("surveyed outline '" + *path + "': holds no polygon or closed line");
    try {
      surveyed_wkt = rings_to_wkt(rings);
    } catch (const std::invalid_argument& e) {
      throw InputDataError("surveyed outline '" + *path + "': " + e.what());
    }
    surveyed_input = {{"path", *path}, {"layer", surveyed.layer_name}, {"rings", rings.size()}};
    if (terrain) {
      double min_x = INFINITY, max_x = -INFINITY, min_y = INFINITY, max_y = -INFINITY;
      for (const auto& v : terrain->vertices) {
        min_x = std::min(min_x, v[0]);
        max_x = std::max(max_x, v[0]);
        min_y = std::min(min_y, v[1]);
        max_y = std::max(max_y, v[1]);
      }
      study_area = (max_x - min_x) * (max_y - min_y);
    }
  }
  const double threshold = config.at("threshold_m").get<double>();
  const double dx = end.lattice_spacing;
  if (!(dx > 0)) throw InputDataError(in_run + ": the particles' spacing is not positive");
  double cell = dx, anchor_x = 0.0, anchor_y = 0.0;
  if (dem_grid) {
    const double dem_cell = std::min(dem_grid->cell_width, dem_grid->cell_height);
    cell = dem_cell / std::max(1.0, std::round(dem_cell / dx));
    anchor_x = dem_grid->origin_x;
    anchor_y = dem_grid->origin_y;
  }
  cell = config.value("cell_size_m", cell);

  // ---- 2. The deposit raster, in world coordinates. -----------------------------------------
  std::vector<Point3> world_start(start.size()), world_end(end.size());
  for (std::size_t n = 0; n < end.size(); ++n)
    for (int d = 0; d < 3; ++d) {
      world_start[n][d] = start.position[n][d] + start.origin[d];
      world_end[n][d] = end.position[n][d] + end.origin[d];
    }
  // Every snapshot, for the maximum-over-time rasters; the grid covers them all.
  // Only the snapshots that run published (its summary's files), never whatever else lies in
  // the folder: a shorter run into the folder of a longer one left the longer one's later
  // snapshots beside it, and they were read as this run's.
  std::vector<fs::path> snapshot_paths;
  if (!simulated.contains("files") || !simulated.at("files").is_array())
    throw InputDataError(in_run + ": simulate.json lists no files (rerun simulate)");
  for (const auto& entry : simulated.at("files")) {
    if (!entry.is_string()) throw InputDataError(in_run + ": simulate.json: a file entry is not a string");
    const fs::path name = fs::path(entry.get<std::string>()).filename();
    if (name.string().rfind("snapshot_", 0) == 0 && name.extension() == ".vtu") snapshot_paths.push_back(run / name);
  }
  std::sort(snapshot_paths.begin(), snapshot_paths.end());
  struct Frame {
    double time_s = 0.0;
    std::vector<Point3> position;
    std::vector<double> volume, speed;
    std::vector<io::PointScalars> scalars;
  };
  std::vector<Frame> frames;
  const bool volume_from_start = config.at("particle_volume").get<std::string>() == "start";
  std::vector<Point3> everywhere = world_end;
  for (const auto& path : snapshot_paths) {
    const io::SolverSnapshot snapshot = io::read_solver_snapshot_vtu(path);
    Frame frame;
    for (std::size_t k = 0; k < snapshot.id.size(); ++k) {
      const std::uint32_t n = snapshot.id[k];
      if (n >= start.size() || !(snapshot.density[k] > 0) || !std::isfinite(snapshot.speed[k]))
        throw InputDataError("snapshot '" + path.string() + "': particle " + std::to_string(n) + " is not one of the scene's or not finite");
      frame.position.push_back({snapshot.position[k][0] + snapshot.origin[0], snapshot.position[k][1] + snapshot.origin[1],
                                snapshot.position[k][2] + snapshot.origin[2]});
      frame.volume.push_back(volume_from_start ? start.volume[n] : start.mass[n] / snapshot.density[k]);
      frame.speed.push_back(snapshot.speed[k]);
    }
    frame.time_s = snapshot.time_s;
    frame.scalars = snapshot.scalars;
    for (const auto& [name, values] : frame.scalars)
      for (const double v : values)
        if (!std::isfinite(v)) throw InputDataError("snapshot '" + path.string() + "': field " + name + " is not finite");
    everywhere.insert(everywhere.end(), frame.position.begin(), frame.position.end());
    frames.push_back(std::move(frame));
  }
  const io::GridGeometry grid = grid_around(everywhere, dx, cell, anchor_x, anchor_y);
  if (grid.cell_count() > 4e8) throw InputDataError("post: the deposit spans over 4e8 cells of " + std::to_string(cell) + " m");
  double outside = 0.0;
  const std::vector<double>& volume = volume_from_start ? start.volume : end.volume;
  const std::vector<double> thickness = deposit_thickness(world_end, volume, dx, grid, &outside);
  double particle_volume = 0.0, raster_volume = 0.0, thickest = 0.0, deposit_volume = 0.0;
  std::size_t deposit_cells = 0;
  double end_volume = 0.0, start_volume = 0.0;
  for (const double v : start.volume) start_volume += v;
  for (const double v : volume) particle_volume += v;
  for (const double v : end.volume) end_volume += v;
  const double cell_area = grid.cell_width * grid.cell_height;
  for (const double t : thickness) {
    raster_volume += t * cell_area;
    thickest = std::max(thickest, t);
    if (t >= threshold) {
      ++deposit_cells;
      deposit_volume += t * cell_area;
    }
  }
  if (deposit_cells == 0) {
    std::ostringstream message;
    message << "post: no cell of the deposit reaches threshold_m = " << threshold << " m (the thickest holds " << thickest
            << " m); lower threshold_m";
    throw InputDataError(message.str());
  }
  // The cell a plan position stands on, or none off the grid.
  const auto cell_at = [&](const Point3& p) -> std::optional<std::size_t> {
    const double column = std::floor((p[0] - grid.origin_x) / grid.cell_width), row = std::floor((grid.origin_y - p[1]) / grid.cell_height);
    if (!(column >= 0 && column < grid.columns && row >= 0 && row < grid.rows)) return std::nullopt;
    return grid.index(static_cast<int>(column), static_cast<int>(row));
  };
  // Maximum over the snapshots (and the end) of the thickness, and of the speed of the
  // particles standing on each cell.
  std::vector<double> max_thickness = thickness, max_speed(thickness.size(), 0.0);
  for (const auto& frame : frames) {
    const std::vector<double> now = deposit_thickness(frame.position, frame.volume, dx, grid);
    for (std::size_t k = 0; k < now.size(); ++k) max_thickness[k] = std::max(max_thickness[k], now[k]);
    for (std::size_t n = 0; n < frame.position.size(); ++n)
      if (const auto k = cell_at(frame.position[n])) max_speed[*k] = std::max(max_speed[*k], frame.speed[n]);
  }
  double thickest_ever = 0.0, fastest_cell = 0.0;
  for (std::size_t k = 0; k < max_thickness.size(); ++k) {
    thickest_ever = std::max(thickest_ever, max_thickness[k]);
    fastest_cell = std::max(fastest_cell, max_speed[k]);
  }
  // The toe is taken among particles standing on a cell above the threshold.
  std::vector<char> in_deposit(end.size(), 0);
  for (std::size_t n = 0; n < end.size(); ++n) {
    const auto k = cell_at(world_end[n]);
    in_deposit[n] = k && thickness[*k] >= threshold;
  }
  const RunoutMetrics metrics = runout_metrics(world_start, world_end, end.mass, in_deposit);
  // L_M over the particles of the main deposit only (the connected cells above the threshold
  // holding the most volume): a lone particle thrown far, which sets docs/model.md's L_M, is then
  // visible as the difference of the two.
  std::vector<int> component(thickness.size(), -1);
  std::vector<double> component_volume;
  for (std::size_t seed = 0; seed < thickness.size(); ++seed) {
    if (thickness[seed] < threshold || component[seed] >= 0) continue;
    const int label = static_cast<int>(component_volume.size());
    component_volume.push_back(0.0);
    std::vector<std::size_t> stack{seed};
    component[seed] = label;
    while (!stack.empty()) {
      const std::size_t k = stack.back();
      stack.pop_back();
      component_volume[label] += thickness[k] * cell_area;
      const int column = static_cast<int>(k % grid.columns), row = static_cast<int>(k / grid.columns);
      for (const auto& [dc, dr] : std::array<std::array<int, 2>, 4>{{{1, 0}, {-1, 0}, {0, 1}, {0, -1}}}) {
        const int c = column + dc, r = row + dr;
        if (c < 0 || r < 0 || c >= grid.columns || r >= grid.rows) continue;
        const std::size_t next = grid.index(c, r);
        if (thickness[next] >= threshold && component[next] < 0) {
          component[next] = label;
          stack.push_back(next);
        }
      }
    }
  }
  const int main_component = static_cast<int>(std::max_element(component_volume.begin(), component_volume.end()) - component_volume.begin());
  double deposit_displacement = 0.0;
  for (std::size_t n = 0; n < end.size(); ++n)
    if (const auto k = cell_at(world_end[n]); k && component[*k] == main_component)
      deposit_displacement = std::max(deposit_displacement, std::sqrt(std::pow(world_end[n][0] - world_start[n][0], 2) +
                                                                      std::pow(world_end[n][1] - world_start[n][1], 2) +
                                                                      std::pow(world_end[n][2] - world_start[n][2], 2)));
  std::array<double, 3> peak_energy{}, peak_speed{};
  for (const auto& sample : energy) {
    if (sample[1] > peak_energy[1]) peak_energy = sample;
    if (sample[2] > peak_speed[2]) peak_speed = sample;
  }

  // ---- 3. Outputs, staged then renamed. ------------------------------------------------------
  core::OutputFolder folder(config.at("output").get<std::string>());
  log.attach_file(folder.stage("post.log").string());
  std::vector<float> band(thickness.begin(), thickness.end());
  io::write_geotiff(folder.stage("deposit_thickness.tif"), grid, end.crs_wkt, {&band}, {"deposit thickness [m]"});
  // Per-particle fields at the end as rasters (volume-weighted cell means, NoData off the deposit).
  std::vector<std::string> final_field_names{"displacement_m", "pore_pressure_Pa"};
  {
    std::vector<double> displacement(end.size());
    for (std::size_t n = 0; n < end.size(); ++n)
      displacement[n] = std::sqrt(std::pow(world_end[n][0] - world_start[n][0], 2) + std::pow(world_end[n][1] - world_start[n][1], 2) +
                                  std::pow(world_end[n][2] - world_start[n][2], 2));
    const auto as_float = [](const std::vector<double>& v) { return std::vector<float>(v.begin(), v.end()); };
    std::vector<std::vector<float>> bands{as_float(volume_weighted_mean(world_end, volume, displacement, dx, grid)),
                                          as_float(volume_weighted_mean(world_end, volume, end.pore_pressure, dx, grid))};
    std::vector<std::string> names{"displacement since the start [m]", "pore pressure u_f [Pa] (compression negative)"};
    // The snapshot at the end (when the run wrote one) adds every other field of the particles,
    // the constitutive model's derived ones (tan_psi, effective_mean_stress_Pa, ...) included.
    if (!frames.empty() && std::abs(frames.back().time_s - simulated.value("parameters", json::object()).value("end_time_s", energy.back()[0])) <
                               1e-9 * std::max(1.0, frames.back().time_s)) {
      const Frame& last = frames.back();
      for (const auto& [name, values] : last.scalars) {
        // Band 2 already holds the pore pressure; mass and volume are no field to average.
        if (name == "pore_pressure_Pa" || name == "mass_kg" || name == "volume_m3") continue;
        bands.push_back(as_float(volume_weighted_mean(last.position, last.volume, values, dx, grid)));
        names.push_back(name + " (snapshot at the end)");
        final_field_names.push_back(name);
      }
    }
    std::vector<const std::vector<float>*> band_pointers;
    for (const auto& field_band : bands) band_pointers.push_back(&field_band);
    io::write_geotiff(folder.stage("final_fields.tif"), grid, end.crs_wkt, band_pointers, names);
  }
  if (!frames.empty()) {
    const std::vector<float> thickest_band(max_thickness.begin(), max_thickness.end()), speed_band(max_speed.begin(), max_speed.end());
    io::write_geotiff(folder.stage("max_thickness.tif"), grid, end.crs_wkt, {&thickest_band}, {"largest thickness over the snapshots [m]"});
    io::write_geotiff(folder.stage("max_speed.tif"), grid, end.crs_wkt, {&speed_band}, {"largest particle speed over the snapshots [m/s]"});
  }
  // GeoPackage counts its features while open (the GeoJSON writer reports none until closed).
  std::string simulated_wkt;
  const std::size_t polygons =
      write_outline(folder.stage("deposit_outline.gpkg"), "GPKG", grid, end.crs_wkt, thickness, threshold, &simulated_wkt);
  json comparison = nullptr;
  if (surveyed_wkt) {
    const OutlineComparison c = compare_outlines(simulated_wkt, *surveyed_wkt, study_area, cell / 4.0);
    const auto number = [](double v) { return std::isfinite(v) ? json(v) : json(nullptr); };
    comparison = {{"surveyed_outline", surveyed_input},
                  {"simulated_area_m2", c.simulated_area},
                  {"surveyed_area_m2", c.surveyed_area},
                  {"area_ratio", number(c.area_ratio)},
                  {"true_positive_m2", c.true_positive},
                  {"false_positive_m2", c.false_positive},
                  {"false_negative_m2", c.false_negative},
                  {"study_area_m2", study_area > 0 ? json(study_area) : json(nullptr)},
                  {"intersection_over_union", c.intersection_over_union},
                  {"critical_success_index", c.critical_success_index},
                  {"precision", c.precision},
                  {"recall", c.recall},
                  {"false_positive_rate", number(c.false_positive_rate)},
                  {"distance_to_perfect_classification", number(c.distance_to_perfect_classification)},
                  {"factor_of_conservativeness", number(c.factor_of_conservativeness)},
                  {"hausdorff_distance_m", c.hausdorff_distance},
                  {"mean_distance_m", c.mean_distance}};
    log.info("post: against the surveyed outline: IoU " + std::to_string(c.intersection_over_union) + ", Hausdorff " +
             std::to_string(c.hausdorff_distance) + " m");
  }
  write_outline(folder.stage("deposit_outline.geojson"), "GeoJSON", grid, end.crs_wkt, thickness, threshold);

  // ---- 4. Pictures, ParaView and XDMF files. -------------------------------------------------
  const std::vector<double> start_thickness = deposit_thickness(world_start, start.volume, dx, grid);
  {
    DepositMap map;
    map.title = core::optional_text(config, "title").value_or("runout: deposit of " + fs::absolute(run).lexically_normal().parent_path().filename().string() +
                                                                 "/" + fs::absolute(run).lexically_normal().filename().string());
    map.crs_name = io::describe_crs(end.crs_wkt).name + " (grid north up)";
    map.thickness_grid = grid;
    map.thickness = thickness;
    map.threshold_m = threshold;
    map.simulated_outline = rings_of_wkt(simulated_wkt);
    std::string source_wkt;
    write_outline("", "Memory", grid, end.crs_wkt, start_thickness, threshold, &source_wkt);
    map.source_outline = rings_of_wkt(source_wkt);
    if (surveyed_wkt) map.surveyed_outline = rings_of_wkt(*surveyed_wkt);
    // The map shows the deposit grid and the surveyed outline with a margin, the terrain
    // hillshaded beneath on cells of about 1/900 of the width.
    double west = grid.origin_x, east = grid.origin_x + grid.columns * grid.cell_width;
    double north = grid.origin_y, south = grid.origin_y - grid.rows * grid.cell_height;
    for (const Ring& ring : map.surveyed_outline)
      for (const auto& p : ring) {
        west = std::min(west, p[0]);
        east = std::max(east, p[0]);
        south = std::min(south, p[1]);
        north = std::max(north, p[1]);
      }
    const double margin = 0.08 * std::max(east - west, north - south);
    const double shade_cell = std::max(cell / 2.0, (east - west + 2 * margin) / 900.0);
    io::GridGeometry& area = map.terrain_grid;
    area.cell_width = area.cell_height = shade_cell;
    area.origin_x = west - margin;
    area.origin_y = north + margin;
    area.columns = static_cast<int>(std::ceil((east - west + 2 * margin) / shade_cell));
    area.rows = static_cast<int>(std::ceil((north - south + 2 * margin) / shade_cell));
    map.elevation = terrain ? terrain_elevation(*terrain, area) : std::vector<double>(area.cell_count(), std::nan(""));
    write_deposit_map_png(folder.stage("deposit_map.png"), map);
  }
  {
    LinePlot plot;
    plot.title = "Kinetic energy of the soil";
    plot.x_label = "time [s]";
    plot.y_label = "kinetic energy E_k [J]";
    PlotSeries series;
    for (const auto& sample : energy) {
      series.x.push_back(sample[0]);
      series.y.push_back(sample[1]);
    }
    plot.series.push_back(std::move(series));
    char note[96];
    std::snprintf(note, sizeof note, "peak %.3g J at %.3g s", peak_energy[1], peak_energy[0]);
    plot.notes.push_back({peak_energy[0], peak_energy[1], note});
    write_line_plot_png(folder.stage("kinetic_energy.png"), plot);
  }
  {
    std::vector<io::PointScalars> fields{{"deposit_thickness_m", thickness}, {"start_thickness_m", start_thickness}};
    if (!frames.empty()) {
      fields.emplace_back("max_thickness_m", max_thickness);
      fields.emplace_back("max_speed_m_s", max_speed);
    }
    if (terrain) fields.emplace_back("terrain_elevation_m", terrain_elevation(*terrain, grid));
    io::write_image_data_vti(folder.stage("deposit.vti"), grid, end.origin, fields);
  }
  {
    // Paths relative to the .xmf, so that the run folder can move as a whole.
    const fs::path out_folder = fs::absolute(config.at("output").get<std::string>());
    const auto relative = [&](const fs::path& file) { return fs::absolute(file).lexically_normal().lexically_relative(out_folder.lexically_normal()).string(); };
    io::write_particles_xdmf(folder.stage("particles.xmf"),
                             {{0.0, relative(start_path), start.size()},
                              {simulated.value("parameters", json::object()).value("end_time_s", energy.back()[0]), relative(run / "final_particles.h5"), end.size()}});
  }
  {
    std::ostringstream csv;
    csv.precision(10);
    csv << "name,value,unit\n"
        << "L_M," << metrics.largest_displacement << ",m\n"
        << "L_M_deposit," << deposit_displacement << ",m\n"
        << "H_M," << metrics.largest_drop << ",m\n"
        << "equivalent_friction_angle," << metrics.equivalent_friction_angle_deg << ",deg\n"
        << "fahrboeschung," << metrics.fahrboeschung << ",-\n"
        << "deposit_area," << deposit_cells * cell_area << ",m2\n"
        << "deposit_volume," << deposit_volume << ",m3\n"
        << "peak_kinetic_energy," << peak_energy[1] << ",J\n"
        << "peak_speed," << peak_speed[2] << ",m/s\n";
    if (!comparison.is_null())
      csv << "intersection_over_union," << comparison["intersection_over_union"].get<double>() << ",-\n"
          << "critical_success_index," << comparison["critical_success_index"].get<double>() << ",-\n"
          << "hausdorff_distance," << comparison["hausdorff_distance_m"].get<double>() << ",m\n"
          << "mean_distance," << comparison["mean_distance_m"].get<double>() << ",m\n";
    core::write_file(folder.stage("metrics.csv"), csv.str(), "post: table");
  }
  if (!frames.empty()) {
    // How each particle field is distributed at each snapshot (e.g. whether the median tan psi
    // of a dense fill turns negative as it spreads), without opening the snapshots.
    std::ostringstream csv;
    csv.precision(10);
    csv << "time_s,field,particles,mean,min,p10,p50,p90,max\n";
    const auto write_row = [&](double time, const std::string& name, std::vector<double> values) {
      if (values.empty()) return;
      std::sort(values.begin(), values.end());
      double sum = 0.0;
      for (const double v : values) sum += v;
      csv << time << "," << name << "," << values.size() << "," << sum / static_cast<double>(values.size()) << "," << values.front()
          << "," << nearest_rank(values, 0.1) << "," << nearest_rank(values, 0.5) << "," << nearest_rank(values, 0.9) << ","
          << values.back() << "\n";
    };
    for (const Frame& frame : frames) {
      write_row(frame.time_s, "speed_m_s", frame.speed);
      // The snapshot's other fields (the reader leaves out speed, density, id and material).
      for (const auto& [name, values] : frame.scalars) write_row(frame.time_s, name, values);
    }
    core::write_file(folder.stage("field_statistics.csv"), csv.str(), "post: table");
  }
  const auto point = [](const Point3& p) { return json::array({p[0], p[1], p[2]}); };
  // Whether the flow has come to rest by the end: the deposit maps are of the
  // last snapshot, which is a deposit only once the kinetic energy has fallen to a small part of
  // its peak. The bound, 1% of the peak, is a convention of this project (the paper's runs end at
  // 0.2% or less, docs/shenzhen.md); the largest speed is given beside it, since a few thrown
  // particles can keep it high in a deposit at rest.
  const double final_energy_share = peak_energy[1] > 0 ? energy.back()[1] / peak_energy[1] : 0.0;
  const bool at_rest = final_energy_share <= kRestEnergyShare;
  const json rest = {{"final_to_peak_kinetic_energy", final_energy_share},
                     {"final_max_speed_m_s", energy.back()[2]},
                     {"bound_final_to_peak", kRestEnergyShare},
                     {"at_rest", at_rest}};
  if (!at_rest) {
    std::ostringstream warning;
    warning << "post: the flow has not come to rest at t = " << energy.back()[0] << " s (E_k " << 100.0 * final_energy_share
            << "% of its peak, largest speed " << energy.back()[2]
            << " m/s): the maps show where it is then, not its deposit; run simulate longer";
    log.warning(warning.str());
  }
  json summary = core::summary_header("post", context);
  summary.update(
      {{"inputs", {{"simulate", run.string()}, {"start_particles", start_path.string()}, {"particles", end.size()}}},
       {"parameters", config},
       {"grid",
        {{"west_m", grid.origin_x}, {"north_m", grid.origin_y}, {"cell_m", cell}, {"columns", grid.columns}, {"rows", grid.rows},
         {"crs_wkt", end.crs_wkt}}},
       {"figures",
        {{"L_M_m", metrics.largest_displacement},
         {"L_M_deposit_m", deposit_displacement},
         {"main_deposit_share", component_volume[main_component] / deposit_volume},
         {"H_M_m", metrics.largest_drop},
         {"equivalent_friction_angle_deg", metrics.equivalent_friction_angle_deg},
         {"fahrboeschung", metrics.fahrboeschung},
         {"fahrboeschung_angle_deg", metrics.fahrboeschung_angle_deg},
         {"crown_m", point(metrics.crown)},
         {"toe_m", point(metrics.toe)},
         {"centre_of_mass_m", {{"start", point(metrics.centre_start)}, {"end", point(metrics.centre_end)}}},
         {"centre_displacement_m", metrics.centre_displacement},
         {"deposit",
          {{"threshold_m", threshold},
           {"area_m2", deposit_cells * cell_area},
           {"volume_m3", deposit_volume},
           {"outline_polygons", polygons},
           {"max_thickness_m", thickest}}},
         {"volume_m3",
          {{"particles", particle_volume}, {"raster", raster_volume}, {"beyond_raster", outside}, {"start", start_volume},
           {"end_mass_over_density", end_volume}}},
         {"peak_kinetic_energy", {{"kinetic_energy_J", peak_energy[1]}, {"time_s", peak_energy[0]}}},
         {"peak_speed", {{"speed_m_s", peak_speed[2]}, {"time_s", peak_speed[0]}}},
         {"final_kinetic_energy_J", energy.back()[1]},
         {"rest", rest},
         {"final_field_bands", final_field_names},
         {"over_time", {{"snapshots", frames.size()}, {"max_thickness_m", thickest_ever}, {"max_cell_speed_m_s", fastest_cell}}},
         {"comparison", comparison}}}});
  std::ostringstream done;
  done << "post: L_M " << metrics.largest_displacement << " m, H_M " << metrics.largest_drop << " m, deposit " << deposit_cells * cell_area
       << " m^2 at " << threshold << " m (" << polygons << " polygons), peak E_k " << peak_energy[1] << " J";
  log.info(done.str());
  core::finish_stage(folder, summary, log, "post", start_clock);
  return summary;
}

}  // namespace

void register_stages(core::StageRegistry& registry) { registry.add(std::make_unique<PostStage>()); }

}  // namespace runout::post
