#include "runout/post/post_stage.hpp"

#include <algorithm>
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
#include "runout/core/progress.hpp"
#include "runout/core/typed_options.hpp"
#include "runout/core/version.hpp"
#include "runout/io/particle_file.hpp"
#include "runout/io/terrain_file.hpp"
#include "runout/io/vector.hpp"
#include "runout/io/vtk_writer.hpp"
#include "runout/io/crs.hpp"
#include "runout/io/polygons.hpp"
#include "runout/io/raster.hpp"
#include "runout/io/relief.hpp"
#include "runout/post/compare.hpp"
#include "runout/post/deposit.hpp"
#include "runout/post/figure.hpp"
#include "runout/post/intensity.hpp"
#include "runout/post/path_profile.hpp"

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

/// A finished simulate run as post reads it: the particles at the start and the end, E_k(t),
/// the terrain and the DEM lattice, and the snapshots it published.
struct SimulatedRun {
  fs::path folder;
  std::string label;  ///< "simulate output 'FOLDER'", for messages
  fs::path start_path;
  ParticleSet start, end;
  std::vector<std::array<double, 3>> energy;
  std::optional<TriangleMesh> terrain;
  std::optional<io::GridGeometry> dem_grid;  ///< the lattice the deposit rasters nest in
  std::vector<fs::path> snapshot_paths;
  double end_time_s = 0.0;  ///< the last E_k(t) sample's time
  /// The run's parameters for the rasters' metadata (simulate.json's, no file paths).
  io::RasterMetadata provenance;
};

/// The files post reads, as its options name them.
struct RunFiles {
  fs::path folder, start_particles;
  std::optional<std::string> terrain, raster_grid;
};

/// post's options, each bound to its field (post_options).
struct PostSettings {
  RunFiles run_files;  ///< simulate, particles, terrain, raster_grid
  fs::path output;
  double threshold = 0;  ///< [m]
  std::optional<std::string> surveyed_outline, surveyed_label, reference_raster, reference_label, title;
  int reference_band = 1;
  std::optional<double> reference_threshold;  ///< [m]; none: threshold
  std::optional<double> cell_size;            ///< [m]; none: from the DEM's cell and dx
  std::optional<std::string> assign_crs;      ///< as given
  std::string assign_crs_wkt;                 ///< the CRS assign_crs names, as WKT; empty when not given
  bool volume_from_start = true;              ///< particle_volume = start
  bool energy_axis_log = false;
  io::VtkFrame vtk_frame = io::VtkFrame::local;  ///< of deposit.vti
  IntensityScheme intensity;                  ///< the hazard classes (intensity.hpp)
  std::optional<std::string> path;            ///< a line to profile the run along (path_profile.hpp)
  double path_width_m = 0;                    ///< the corridor's width across the path [m]
};

/// The parameters of a simulate run, from its simulate.json, as raster metadata items: each
/// scalar option, and each material's model and scalar parameters. A GIS user sees in gdalinfo
/// what made a raster.
io::RasterMetadata run_provenance(const json& summary) {
  io::RasterMetadata items = core::scalar_items(summary.value("parameters", json::object()), "simulate.");
  for (const json& material : summary.value("scene", json::object()).value("materials", json::array())) {
    const std::string prefix = "material." + material.value("id", json(0)).dump() + ".";
    items.emplace_back(prefix + "model", material.value("model", ""));
    const io::RasterMetadata parameters = core::scalar_items(material.value("parameters", json::object()), prefix);
    items.insert(items.end(), parameters.begin(), parameters.end());
  }
  return items;
}

/// Reads and checks the run: its particles must be those of its start, finite and with a CRS.
/// simulate.json is read as the mark of a finished run (a stage publishes it last) and for the
/// rasters' provenance.
SimulatedRun read_simulated_run(const RunFiles& files) {
  SimulatedRun run;
  const fs::path& folder = files.folder;
  run.folder = folder;
  run.label = "simulate output '" + folder.string() + "'";
  const std::string& in_run = run.label;
  if (!fs::is_directory(folder)) throw InputDataError(in_run + ": is not a folder");
  if (!fs::exists(folder / "simulate.json")) throw InputDataError(in_run + ": has no simulate.json (not a finished simulate run)");
  const json summary = core::read_json_file(folder / "simulate.json");
  if (!summary.is_object() || summary.value("stage", "") != "simulate") throw InputDataError(in_run + ": simulate.json is not a simulate summary");
  run.provenance = run_provenance(summary);
  run.start_path = files.start_particles;
  run.start = io::read_particles_hdf5(run.start_path);
  run.end = io::read_particles_hdf5(folder / "final_particles.h5");
  const ParticleSet& start = run.start;
  const ParticleSet& end = run.end;
  if (start.size() != end.size() || start.origin != end.origin || start.crs_wkt != end.crs_wkt)
    throw InputDataError(in_run + ": final_particles.h5 is not from the scene of '" + run.start_path.string() + "' (" +
                         std::to_string(end.size()) + " against " + std::to_string(start.size()) + " particles, or another origin or CRS)");
  if (end.size() == 0) throw InputDataError(in_run + ": holds no particles");
  for (std::size_t n = 0; n < end.size(); ++n)
    for (int d = 0; d < 3; ++d)
      if (!std::isfinite(end.position[n][d]) || !std::isfinite(end.volume[n]))
        throw InputDataError(in_run + ": particle " + std::to_string(n) + " of final_particles.h5 is not finite");
  if (end.crs_wkt.empty()) throw InputDataError(in_run + ": the particles carry no CRS");
  if (!(end.lattice_spacing > 0)) throw InputDataError(in_run + ": the particles' spacing is not positive");
  run.energy = read_energy(folder / "energy.csv");
  run.end_time_s = run.energy.back()[0];
  if (files.terrain) {
    run.terrain = io::read_terrain_hdf5(*files.terrain);
    if (std::abs(run.terrain->origin[0] - end.origin[0]) > 1e-6 || std::abs(run.terrain->origin[1] - end.origin[1]) > 1e-6 ||
        !io::same_crs(run.terrain->crs_wkt, end.crs_wkt))
      throw InputDataError("terrain '" + *files.terrain + "': its origin or CRS is not the particles' (give the terrain the run flowed over)");
  }
  if (files.raster_grid) {
    io::RasterReadOptions read_options;
    read_options.target_crs_wkt = end.crs_wkt;
    run.dem_grid = io::read_elevation_raster(*files.raster_grid, "raster_grid", read_options).grid;
  }
  // Only the snapshots that run published (its collection), never whatever else lies in the
  // folder: a shorter run into the folder of a longer one left the longer one's later
  // snapshots beside it, and they were read as this run's.
  for (const auto& entry : io::read_pvd(folder / "snapshots.pvd")) run.snapshot_paths.push_back(folder / entry.file);
  std::sort(run.snapshot_paths.begin(), run.snapshot_paths.end());
  return run;
}

/// The surveyed outline, reprojected to the run's CRS, and the study area (the terrain's plan
/// extent) in which the true negatives of the comparison are counted.
struct SurveyedOutline {
  std::string wkt;
  std::string label;  ///< for the map's legend
  json input;
  double study_area = 0.0;
};

SurveyedOutline read_surveyed_outline(const std::string& path, const std::optional<std::string>& label, const std::string& assign_crs_wkt,
                                      const SimulatedRun& run) {
  io::VectorReadOptions read_options;
  read_options.target_crs_wkt = run.end.crs_wkt;
  read_options.assign_crs_wkt = assign_crs_wkt;
  const io::VectorData surveyed = io::read_vector(path, "surveyed outline", read_options);
  std::vector<std::vector<std::array<double, 3>>> rings;
  for (const auto& feature : surveyed.features) {
    if (feature.kind == io::GeometryKind::point)
      throw InputDataError("surveyed outline '" + path + "': feature " + std::to_string(feature.feature_id) + " is a point");
    for (const auto& part : feature.parts)
      if (feature.kind == io::GeometryKind::polygon || (part.size() > 3 && part.front() == part.back())) rings.push_back(part);
  }
  if (rings.empty()) throw InputDataError("surveyed outline '" + path + "': holds no polygon or closed line");
  SurveyedOutline outline;
  try {
    outline.wkt = io::polygon_wkt_of_rings(rings);
  } catch (const std::invalid_argument& e) {
    throw InputDataError("surveyed outline '" + path + "': " + e.what());
  }
  outline.label = label.value_or(surveyed.layer_name.empty() ? std::string("surveyed outline") : surveyed.layer_name);
  outline.input = {{"path", path}, {"layer", surveyed.layer_name}, {"label", outline.label}, {"rings", rings.size()}};
  if (run.terrain) {
    double min_x = INFINITY, max_x = -INFINITY, min_y = INFINITY, max_y = -INFINITY;
    for (const auto& v : run.terrain->vertices) {
      min_x = std::min(min_x, v[0]);
      max_x = std::max(max_x, v[0]);
      min_y = std::min(min_y, v[1]);
      max_y = std::max(max_y, v[1]);
    }
    outline.study_area = (max_x - min_x) * (max_y - min_y);
  }
  return outline;
}

/// One snapshot in world coordinates, with the volume each particle places in the rasters.
struct Frame {
  double time_s = 0.0;
  std::vector<Point3> position;
  std::vector<double> volume, speed, density, mass;
  std::vector<io::PointScalars> scalars;
  /// Sum over the frame's particles of mass over density, against the sum of their start
  /// volumes [-]: above 1 where the density floor or spreading thinned them (docs/stages/post.md).
  double volume_inflation = 1.0;
};

std::vector<Frame> read_frames(const SimulatedRun& run, bool volume_from_start) {
  std::vector<Frame> frames;
  for (const auto& path : run.snapshot_paths) {
    const io::SolverSnapshot snapshot = io::read_solver_snapshot_vtu(path);
    Frame frame;
    double mass_over_density = 0.0, start_volume = 0.0;
    for (std::size_t k = 0; k < snapshot.id.size(); ++k) {
      const std::uint32_t n = snapshot.id[k];
      if (n >= run.start.size() || !(snapshot.density[k] > 0) || !std::isfinite(snapshot.speed[k]))
        throw InputDataError("snapshot '" + path.string() + "': particle " + std::to_string(n) + " is not one of the scene's or not finite");
      frame.position.push_back({snapshot.position[k][0] + snapshot.origin[0], snapshot.position[k][1] + snapshot.origin[1],
                                snapshot.position[k][2] + snapshot.origin[2]});
      frame.volume.push_back(volume_from_start ? run.start.volume[n] : run.start.mass[n] / snapshot.density[k]);
      frame.speed.push_back(snapshot.speed[k]);
      frame.density.push_back(snapshot.density[k]);
      frame.mass.push_back(run.start.mass[n]);
      mass_over_density += run.start.mass[n] / snapshot.density[k];
      start_volume += run.start.volume[n];
    }
    if (start_volume > 0) frame.volume_inflation = mass_over_density / start_volume;
    frame.time_s = snapshot.time_s;
    frame.scalars = snapshot.scalars;
    for (const auto& [name, values] : frame.scalars)
      for (const double v : values)
        if (!std::isfinite(v)) throw InputDataError("snapshot '" + path.string() + "': field " + name + " is not finite");
    frames.push_back(std::move(frame));
  }
  return frames;
}

std::vector<Point3> world_positions(const ParticleSet& particles) {
  std::vector<Point3> world(particles.size());
  for (std::size_t n = 0; n < particles.size(); ++n)
    for (int d = 0; d < 3; ++d) world[n][d] = particles.position[n][d] + particles.origin[d];
  return world;
}

double distance(const Point3& a, const Point3& b) {
  return std::sqrt(std::pow(a[0] - b[0], 2) + std::pow(a[1] - b[1], 2) + std::pow(a[2] - b[2], 2));
}

/// The deposit on its grid: thickness at the end, and the largest thickness and cell speed
/// over the snapshots.
struct Deposit {
  io::GridGeometry grid;
  double cell = 0.0, dx = 0.0, threshold = 0.0;
  std::vector<Point3> world_start, world_end;
  std::vector<double> volume;  ///< what each particle places in the rasters [m^3]
  std::vector<double> thickness, start_thickness, max_thickness, max_speed;
  /// Hazard intensity over the snapshots (intensity.hpp): the peak pressure rho v^2 [kPa], the
  /// peak momentum h v [m^2/s], and 1 where the flow was thick and fast at once.
  std::vector<double> max_pressure_kpa, max_momentum;
  std::vector<std::uint8_t> thick_and_fast;
  double beyond_raster = 0.0;  ///< particle volume off the grid [m^3]
  std::size_t departed = 0;    ///< particles that left the simulated domain (in no raster or figure)
  double departed_volume = 0.0;  ///< their volume [m^3]
  io::RasterMetadata metadata;   ///< what every raster of it carries: the stage, its and the run's parameters

  /// The cell a plan position stands on, or none off the grid.
  std::optional<std::size_t> cell_at(const Point3& p) const {
    const double column = std::floor((p[0] - grid.origin_x) / grid.cell_width), row = std::floor((grid.origin_y - p[1]) / grid.cell_height);
    if (!(column >= 0 && column < grid.columns && row >= 0 && row < grid.rows)) return std::nullopt;
    return grid.index(static_cast<int>(column), static_cast<int>(row));
  }
};

/// The hazard intensity's peaks of one snapshot into the deposit's (intensity.hpp). The flow's
/// speed and density in a cell are its particles' mass-weighted means (a depth-averaged code's
/// cell values), so that one fast particle does not make a cell's pressure; max_speed stays the
/// fastest particle's.
void add_frame_intensity(Deposit& deposit, const Frame& frame, const std::vector<double>& thickness, const IntensityScheme& scheme) {
  std::vector<double> fastest(thickness.size(), 0.0), mass(thickness.size(), 0.0), mass_speed(thickness.size(), 0.0),
      mass_density(thickness.size(), 0.0);
  for (std::size_t n = 0; n < frame.position.size(); ++n)
    if (const auto k = deposit.cell_at(frame.position[n])) {
      fastest[*k] = std::max(fastest[*k], frame.speed[n]);
      mass[*k] += frame.mass[n];
      mass_speed[*k] += frame.mass[n] * frame.speed[n];
      mass_density[*k] += frame.mass[n] * frame.density[n];
    }
  for (std::size_t k = 0; k < thickness.size(); ++k) {
    deposit.max_speed[k] = std::max(deposit.max_speed[k], fastest[k]);
    if (!(mass[k] > 0.0)) continue;
    const double speed = mass_speed[k] / mass[k], density = mass_density[k] / mass[k];
    deposit.max_pressure_kpa[k] = std::max(deposit.max_pressure_kpa[k], density * speed * speed / 1000.0);
    deposit.max_momentum[k] = std::max(deposit.max_momentum[k], thickness[k] * speed);
    if (thickness[k] > scheme.thickness_m && speed > scheme.speed_m_s) deposit.thick_and_fast[k] = 1;
  }
}

Deposit make_deposit(const SimulatedRun& run, const std::vector<Frame>& frames, double cell, double threshold, bool volume_from_start,
                     const IntensityScheme& scheme) {
  Deposit deposit;
  deposit.cell = cell;
  deposit.dx = run.end.lattice_spacing;
  deposit.threshold = threshold;
  // As JSON writes the numbers: every digit, as in post.json.
  deposit.metadata = {{"stage", "post"}, {"post.threshold_m", json(threshold).dump()}, {"post.cell_size_m", json(cell).dump()},
                      {"post.particle_volume", volume_from_start ? "start" : "end"}};
  deposit.metadata.insert(deposit.metadata.end(), run.provenance.begin(), run.provenance.end());
  deposit.world_start = world_positions(run.start);
  deposit.world_end = world_positions(run.end);
  deposit.volume = volume_from_start ? run.start.volume : run.end.volume;
  // What left the domain is no deposit: it places no volume and sets no figure.
  std::vector<Point3> everywhere;
  for (std::size_t n = 0; n < run.end.size(); ++n) {
    if (!run.end.has_departed(n)) {
      everywhere.push_back(deposit.world_end[n]);
      continue;
    }
    ++deposit.departed;
    deposit.departed_volume += deposit.volume[n];
    deposit.volume[n] = 0.0;
  }
  if (everywhere.empty()) throw InputDataError(run.label + ": every particle left the simulated domain: there is no deposit");
  // The grid covers the end and every snapshot.
  for (const Frame& frame : frames) everywhere.insert(everywhere.end(), frame.position.begin(), frame.position.end());
  const double anchor_x = run.dem_grid ? run.dem_grid->origin_x : 0.0, anchor_y = run.dem_grid ? run.dem_grid->origin_y : 0.0;
  deposit.grid = grid_around(everywhere, deposit.dx, cell, anchor_x, anchor_y);
  if (deposit.grid.cell_count() > 4e8) throw InputDataError("post: the deposit spans over 4e8 cells of " + core::format_figure(cell) + " m");
  deposit.thickness = deposit_thickness(deposit.world_end, deposit.volume, deposit.dx, deposit.grid, &deposit.beyond_raster);
  deposit.start_thickness = deposit_thickness(deposit.world_start, run.start.volume, deposit.dx, deposit.grid);
  deposit.max_thickness = deposit.thickness;
  deposit.max_speed.assign(deposit.thickness.size(), 0.0);
  deposit.max_pressure_kpa.assign(deposit.thickness.size(), 0.0);
  deposit.max_momentum.assign(deposit.thickness.size(), 0.0);
  deposit.thick_and_fast.assign(deposit.thickness.size(), 0);
  for (const auto& frame : frames) {
    const std::vector<double> now = deposit_thickness(frame.position, frame.volume, deposit.dx, deposit.grid);
    for (std::size_t k = 0; k < now.size(); ++k) deposit.max_thickness[k] = std::max(deposit.max_thickness[k], now[k]);
    add_frame_intensity(deposit, frame, now, scheme);
  }
  return deposit;
}

/// The deposit's figures: area and volume above the threshold, the runout metrics, L_M of the
/// main deposit, the peaks of E_k(t).
struct DepositFigures {
  RunoutMetrics metrics;
  double deposit_displacement = 0.0;  ///< L_M over the main deposit's particles [m]
  double main_deposit_share = 0.0;
  std::size_t deposit_cells = 0;
  double deposit_area = 0.0, deposit_volume = 0.0, raster_volume = 0.0, thickest = 0.0;
  double thickest_ever = 0.0, fastest_cell = 0.0;
  std::array<double, 3> peak_energy{}, peak_speed{};
};

/// Labels the 4-connected components of the cells at or above the threshold; returns each
/// cell's label (-1 below) and fills each component's volume.
std::vector<int> deposit_components(const Deposit& deposit, std::vector<double>& component_volume) {
  const io::GridGeometry& grid = deposit.grid;
  const std::vector<double>& thickness = deposit.thickness;
  const double cell_area = grid.cell_width * grid.cell_height;
  std::vector<int> component(thickness.size(), -1);
  for (std::size_t seed = 0; seed < thickness.size(); ++seed) {
    if (thickness[seed] < deposit.threshold || component[seed] >= 0) continue;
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
        if (thickness[next] >= deposit.threshold && component[next] < 0) {
          component[next] = label;
          stack.push_back(next);
        }
      }
    }
  }
  return component;
}

DepositFigures deposit_figures(const Deposit& deposit, const SimulatedRun& run) {
  DepositFigures figures;
  const double cell_area = deposit.grid.cell_width * deposit.grid.cell_height;
  for (const double t : deposit.thickness) {
    figures.raster_volume += t * cell_area;
    figures.thickest = std::max(figures.thickest, t);
    if (t >= deposit.threshold) {
      ++figures.deposit_cells;
      figures.deposit_volume += t * cell_area;
    }
  }
  if (figures.deposit_cells == 0) {
    std::ostringstream message;
    message << "post: no cell of the deposit reaches threshold_m = " << deposit.threshold << " m (the thickest holds " << figures.thickest
            << " m); lower threshold_m";
    throw InputDataError(message.str());
  }
  figures.deposit_area = static_cast<double>(figures.deposit_cells) * cell_area;
  for (std::size_t k = 0; k < deposit.max_thickness.size(); ++k) {
    figures.thickest_ever = std::max(figures.thickest_ever, deposit.max_thickness[k]);
    figures.fastest_cell = std::max(figures.fastest_cell, deposit.max_speed[k]);
  }
  // The toe is taken among particles standing on a cell above the threshold.
  // Of the particles that stayed in the domain.
  const std::size_t count = run.end.size();
  std::vector<Point3> start, end;
  std::vector<double> mass;
  std::vector<char> in_deposit;
  for (std::size_t n = 0; n < count; ++n) {
    if (run.end.has_departed(n)) continue;
    const auto k = deposit.cell_at(deposit.world_end[n]);
    in_deposit.push_back(k && deposit.thickness[*k] >= deposit.threshold);
    start.push_back(deposit.world_start[n]);
    end.push_back(deposit.world_end[n]);
    mass.push_back(run.end.mass[n]);
  }
  figures.metrics = runout_metrics(start, end, mass, in_deposit);
  // L_M over the particles of the main deposit only (the connected cells above the threshold
  // holding the most volume): a lone particle thrown far, which sets docs/model.md's L_M, is then
  // visible as the difference of the two.
  std::vector<double> component_volume;
  const std::vector<int> component = deposit_components(deposit, component_volume);
  const int main_component = static_cast<int>(std::max_element(component_volume.begin(), component_volume.end()) - component_volume.begin());
  figures.main_deposit_share = component_volume[main_component] / figures.deposit_volume;
  for (std::size_t n = 0; n < count; ++n)
    if (const auto k = deposit.cell_at(deposit.world_end[n]); k && component[*k] == main_component && !run.end.has_departed(n))
      figures.deposit_displacement = std::max(figures.deposit_displacement, distance(deposit.world_end[n], deposit.world_start[n]));
  for (const auto& sample : run.energy) {
    if (sample[1] > figures.peak_energy[1]) figures.peak_energy = sample;
    if (sample[2] > figures.peak_speed[2]) figures.peak_speed = sample;
  }
  return figures;
}

std::vector<float> as_float(const std::vector<double>& values) { return std::vector<float>(values.begin(), values.end()); }

/// `values` as a raster band, NoData where no material lies (`thickness` not above 0): a GIS
/// shows the flow's extent, not a sheet of zeros around it.
std::vector<float> where_reached(const std::vector<double>& values, const std::vector<double>& thickness) {
  std::vector<float> band(values.size());
  for (std::size_t k = 0; k < band.size(); ++k) band[k] = thickness[k] > 0.0 ? static_cast<float>(values[k]) : std::nanf("");
  return band;
}

/// final_fields.tif: per-particle fields at the end as volume-weighted cell means (NoData off
/// the deposit). Returns the names of its bands.
std::vector<std::string> write_final_fields(const fs::path& path, const Deposit& deposit, const SimulatedRun& run,
                                            const std::vector<Frame>& frames) {
  const ParticleSet& end = run.end;
  std::vector<std::string> field_names{"displacement_m", "pore_pressure_Pa"};
  std::vector<double> displacement(end.size());
  for (std::size_t n = 0; n < end.size(); ++n) displacement[n] = distance(deposit.world_end[n], deposit.world_start[n]);
  std::vector<std::vector<float>> bands{as_float(volume_weighted_mean(deposit.world_end, deposit.volume, displacement, deposit.dx, deposit.grid)),
                                        as_float(volume_weighted_mean(deposit.world_end, deposit.volume, end.pore_pressure, deposit.dx, deposit.grid))};
  std::vector<std::string> descriptions{"displacement since the start [m]", "pore pressure u_f [Pa] (compression negative)"};
  // The snapshot at the end (when the run wrote one) adds every other field of the particles,
  // the constitutive model's derived ones (tan_psi, effective_mean_stress_Pa, ...) included.
  if (!frames.empty() && std::abs(frames.back().time_s - run.end_time_s) < 1e-9 * std::max(1.0, frames.back().time_s)) {
    const Frame& last = frames.back();
    for (const auto& [name, values] : last.scalars) {
      // Band 2 already holds the pore pressure; mass and volume are no field to average.
      if (name == "pore_pressure_Pa" || name == "mass_kg" || name == "volume_m3") continue;
      bands.push_back(as_float(volume_weighted_mean(last.position, last.volume, values, deposit.dx, deposit.grid)));
      descriptions.push_back(name + " (snapshot at the end)");
      field_names.push_back(name);
    }
  }
  std::vector<const std::vector<float>*> band_pointers;
  for (const auto& band : bands) band_pointers.push_back(&band);
  io::write_geotiff(path, deposit.grid, end.crs_wkt, band_pointers, descriptions, deposit.metadata);
  return field_names;
}

/// The reference raster on the run's CRS, its NoData as no deposit, and what it is.
struct ReferenceRaster {
  io::Raster raster;
  json input;
  std::string label;
  double threshold = 0.0;
};

ReferenceRaster read_reference_raster(const PostSettings& settings, const SimulatedRun& run, core::Log& log) {
  const std::string& path = *settings.reference_raster;
  io::RasterReadOptions options;
  options.band = settings.reference_band;
  options.target_crs_wkt = run.end.crs_wkt;
  options.assign_crs_wkt = settings.assign_crs_wkt;
  io::RasterProvenance report;
  ReferenceRaster reference;
  reference.raster = io::read_elevation_raster(path, "reference_raster", options, &report);
  if (!report.area_of_use_warning.empty()) log.warning("post: " + report.area_of_use_warning);
  // NoData inside the reference's extent is no deposit; beyond its extent nothing is compared.
  std::size_t nodata = 0;
  for (float& value : reference.raster.values)
    if (std::isnan(value)) {
      value = 0.0f;
      ++nodata;
    }
  reference.label = settings.reference_label.value_or(fs::path(path).filename().string());
  reference.threshold = settings.reference_threshold.value_or(settings.threshold);
  reference.input = {{"path", path},         {"band", options.band},           {"label", reference.label},
                     {"source_crs", report.source_crs_name}, {"crs_assigned", report.crs_assigned}, {"reprojected", report.reprojected},
                     {"cell_size_m", {reference.raster.grid.cell_width, reference.raster.grid.cell_height}},
                     {"nodata_cells_taken_as_zero", nodata}, {"threshold_m", reference.threshold}};
  return reference;
}

json raster_comparison_json(const RasterComparison& c) {
  const auto number = [](double v) { return std::isfinite(v) ? json(v) : json(nullptr); };
  return {{"compared_cells", c.compared_cells},
          {"cells_beyond_reference", c.outside_reference},
          {"simulated_volume_beyond_reference_m3", c.simulated_volume_outside_reference},
          {"simulated_area_m2", c.simulated_area},
          {"reference_area_m2", c.reference_area},
          {"true_positive_m2", c.true_positive},
          {"false_positive_m2", c.false_positive},
          {"false_negative_m2", c.false_negative},
          {"intersection_over_union", number(c.intersection_over_union)},
          {"critical_success_index", number(c.intersection_over_union)},
          {"hit_rate", number(c.hit_rate)},
          {"false_alarm_ratio", number(c.false_alarm_ratio)},
          {"thickness_bias_m", number(c.thickness_bias)},
          {"thickness_rmse_m", number(c.thickness_rmse)},
          {"thickness_mae_m", number(c.thickness_mae)},
          {"simulated_volume_m3", c.simulated_volume},
          {"reference_volume_m3", c.reference_volume},
          {"reference_area_beyond_grid_m2", c.reference_area_beyond_grid}};
}

/// The final deposit and, with snapshots, the maximum thickness over time against the
/// reference on the deposit's grid.
json compare_with_reference(const ReferenceRaster& reference, const Deposit& deposit, bool with_frames, core::Log& log,
                            std::vector<Ring>& footprint) {
  const std::vector<float> aligned = io::resample_onto_grid(reference.raster, deposit.grid);
  const std::vector<double> aligned_values(aligned.begin(), aligned.end());
  footprint = threshold_rings(deposit.grid, reference.raster.crs_wkt, aligned_values, reference.threshold);
  const double cell_area = deposit.grid.cell_width * deposit.grid.cell_height;
  // The reference's cells whose centres lie beyond the deposit's grid: compared as misses.
  ReferenceBeyondGrid beyond;
  const io::GridGeometry& own = reference.raster.grid;
  beyond.cell_area = own.cell_width * own.cell_height;
  const double west = deposit.grid.origin_x, east = west + deposit.grid.columns * deposit.grid.cell_width;
  const double north = deposit.grid.origin_y, south = north - deposit.grid.rows * deposit.grid.cell_height;
  for (int row = 0; row < own.rows; ++row)
    for (int column = 0; column < own.columns; ++column) {
      const double x = own.origin_x + (column + 0.5) * own.cell_width, y = own.origin_y - (row + 0.5) * own.cell_height;
      if (x >= west && x < east && y <= north && y > south) continue;
      beyond.thickness.push_back(reference.raster.values[static_cast<std::size_t>(row) * static_cast<std::size_t>(own.columns) +
                                                         static_cast<std::size_t>(column)]);
    }
  const auto compare = [&](const std::vector<double>& simulated) {
    try {
      return compare_rasters(simulated, aligned, cell_area, deposit.threshold, reference.threshold, beyond);
    } catch (const std::invalid_argument& e) {
      throw InputDataError("reference_raster '" + reference.input.at("path").get<std::string>() + "': " + e.what());
    }
  };
  const RasterComparison final_deposit = compare(deposit.thickness);
  json result = {{"reference", reference.input}, {"final", raster_comparison_json(final_deposit)}, {"max_over_time", nullptr}};
  if (with_frames) result["max_over_time"] = raster_comparison_json(compare(deposit.max_thickness));
  char line[200];
  std::snprintf(line, sizeof line, "post: against %s: IoU %.4g, thickness bias %+.3g m, RMSE %.3g m over the union (final deposit)",
                reference.label.c_str(), final_deposit.intersection_over_union, final_deposit.thickness_bias, final_deposit.thickness_rmse);
  log.info(line);
  if (final_deposit.simulated_volume_outside_reference > 0.0)
    log.warning("post: " + core::format_figure(final_deposit.simulated_volume_outside_reference) +
                " m^3 of the deposit lie beyond reference_raster's extent and are not compared");
  return result;
}

json comparison_summary(const OutlineComparison& c, const SurveyedOutline& surveyed) {
  const auto number = [](double v) { return std::isfinite(v) ? json(v) : json(nullptr); };
  return {{"surveyed_outline", surveyed.input},
          {"simulated_area_m2", c.simulated_area},
          {"surveyed_area_m2", c.surveyed_area},
          {"area_ratio", number(c.area_ratio)},
          {"true_positive_m2", c.true_positive},
          {"false_positive_m2", c.false_positive},
          {"false_negative_m2", c.false_negative},
          {"study_area_m2", surveyed.study_area > 0 ? json(surveyed.study_area) : json(nullptr)},
          {"intersection_over_union", c.intersection_over_union},
          {"critical_success_index", c.critical_success_index},
          {"precision", c.precision},
          {"recall", c.recall},
          {"false_positive_rate", number(c.false_positive_rate)},
          {"distance_to_perfect_classification", number(c.distance_to_perfect_classification)},
          {"factor_of_conservativeness", number(c.factor_of_conservativeness)},
          {"hausdorff_distance_m", c.hausdorff_distance},
          {"mean_distance_m", c.mean_distance}};
}

/// What the maps draw over the deposit besides its own outlines.
struct MapOverlays {
  std::optional<SurveyedOutline> surveyed;
  std::vector<Ring> reference;  ///< the reference raster's footprint
  std::string reference_label;
};

/// A map of `thickness` (the deposit's, or the largest over time), its outline at the
/// threshold, the source's and the overlays over the terrain hillshaded beneath, on cells of
/// about 1/900 of the width; returns the elevation contours drawn.
std::vector<io::ContourLine> write_map(const fs::path& path, const std::string& title, const std::string& thickness_label, const std::string& outline_label,
               const std::vector<double>& thickness, const Deposit& deposit, const SimulatedRun& run, const MapOverlays& overlays,
               const std::vector<DepositMap::MapClass>& classes = {}) {
  const io::GridGeometry& grid = deposit.grid;
  const std::optional<SurveyedOutline>& surveyed = overlays.surveyed;
  DepositMap map;
  map.title = title;
  map.crs_name = io::describe_crs(run.end.crs_wkt).name + " (grid north up)";
  map.thickness_grid = grid;
  map.thickness = thickness;
  map.thickness_label = thickness_label;
  map.outline_label = outline_label;
  // A classed map (values 1, 2, ...) outlines every class; a thickness map its threshold.
  map.threshold_m = classes.empty() ? deposit.threshold : 1.0;
  map.classes = classes;
  if (!classes.empty()) map.clear_note = "clear: not reached (below " + core::format_figure(deposit.threshold) + " m)";
  map.simulated_outline = threshold_rings(grid, run.end.crs_wkt, thickness, map.threshold_m);
  map.reference_outline = overlays.reference;
  map.reference_label = overlays.reference_label;
  map.source_outline = threshold_rings(grid, run.end.crs_wkt, deposit.start_thickness, deposit.threshold);
  if (surveyed) {
    map.surveyed_outline = io::rings_of_polygon_wkt(surveyed->wkt);
    map.surveyed_label = surveyed->label;
  }
  frame_map_over_terrain(map, run.terrain ? &*run.terrain : nullptr);
  return write_deposit_map_png(path, map);
}

/// The hazard intensity rasters and map (intensity.hpp) from the snapshots; their figures.
json write_hazard_intensity(core::OutputFolder& folder, const Deposit& deposit, const SimulatedRun& run, const MapOverlays& overlays,
                            const IntensityScheme& scheme, const std::string& title) {
  const auto& grid = deposit.grid;
  const std::string& crs = run.end.crs_wkt;
  const std::vector<double> classes =
      intensity_classes(scheme, deposit.max_thickness, deposit.threshold, deposit.thick_and_fast, deposit.max_pressure_kpa);
  const bool debris_flow = scheme.kind == IntensityScheme::Kind::debris_flow;
  const std::string scheme_text =
      debris_flow ? "debris_flow: high where thicker than " + core::format_figure(scheme.thickness_m) + " m and faster than " +
                        core::format_figure(scheme.speed_m_s) + " m/s at once, medium elsewhere reached"
                  : "pressure: high from " + core::format_figure(scheme.high_kpa) + " kPa, medium from " + core::format_figure(scheme.medium_kpa) +
                        " kPa, low below";
  const std::vector<float> pressure = where_reached(deposit.max_pressure_kpa, deposit.max_thickness),
                           momentum = where_reached(deposit.max_momentum, deposit.max_thickness), class_band = as_float(classes);
  io::write_geotiff(folder.stage("max_pressure.tif"), grid, crs, {&pressure}, {"largest dynamic pressure rho v^2 over the snapshots [kPa]"},
                    deposit.metadata);
  io::write_geotiff(folder.stage("max_momentum.tif"), grid, crs, {&momentum},
                    {"largest thickness times speed over the snapshots, h v [m^2/s]"}, deposit.metadata);
  io::RasterMetadata with_scheme = deposit.metadata;
  with_scheme.emplace_back("post.intensity_scheme", scheme_text);
  io::write_geotiff(folder.stage("intensity.tif"), grid, crs, {&class_band},
                    {"hazard intensity class: 0 not reached, 1 low, 2 medium, 3 high (" + scheme_text + ")"}, with_scheme);
  // The debris-flow scheme has no low class: its legend leaves it out (an empty label).
  const std::vector<DepositMap::MapClass> legend{{debris_flow ? "" : "low intensity", 1.0, 0.88, 0.25}, {"medium intensity", 1.0, 0.55, 0.0},
                                                 {"high intensity", 0.8, 0.0, 0.0}};
  write_map(folder.stage("intensity_map.png"), title + ": hazard intensity (" + (debris_flow ? "debris flow" : "pressure") + ")",
            "intensity", "reached", classes, deposit, run, overlays, legend);
  const double cell_area = grid.cell_width * grid.cell_height;
  std::vector<double> class_area(intensity_class_names().size(), 0.0);
  double peak_pressure = 0.0, peak_momentum = 0.0;
  for (std::size_t k = 0; k < classes.size(); ++k) {
    class_area[static_cast<std::size_t>(classes[k])] += cell_area;
    peak_pressure = std::max(peak_pressure, deposit.max_pressure_kpa[k]);
    peak_momentum = std::max(peak_momentum, deposit.max_momentum[k]);
  }
  json area = json::object();
  for (std::size_t c = 1; c < class_area.size(); ++c) area[intensity_class_names()[c]] = class_area[c];
  return {{"scheme", scheme_text}, {"area_m2", area}, {"max_pressure_kpa", peak_pressure}, {"max_momentum_m2_s", peak_momentum}};
}

/// The path line of `path`, in the run's CRS: one line feature of two points or more.
/// \throws InputDataError naming the file.
std::vector<std::array<double, 2>> read_path_line(const std::string& path, const std::string& crs_wkt, const std::string& assign_crs_wkt) {
  io::VectorReadOptions options;
  options.target_crs_wkt = crs_wkt;
  options.assign_crs_wkt = assign_crs_wkt;
  const io::VectorData data = io::read_vector(path, "path", options);
  if (data.features.size() != 1 || data.features[0].kind != io::GeometryKind::line || data.features[0].parts.size() != 1)
    throw InputDataError("path '" + path + "': must hold one line (the path from the release to the runout), not " +
                         std::to_string(data.features.size()) + " features");
  std::vector<std::array<double, 2>> line;
  for (const auto& p : data.features[0].parts[0]) line.push_back({p[0], p[1]});
  return line;
}

/// The profile along the path (path_profile.hpp): path_profile.csv, path_profile.png, and its
/// figures; with a reference raster, its runout point along the same path too.
json write_path_profile(core::OutputFolder& folder, const Deposit& deposit, const SimulatedRun& run, const PostSettings& settings,
                        const std::vector<std::array<double, 2>>& line, bool with_frames, const std::optional<io::Raster>& reference,
                        double reference_threshold) {
  // Fields: 0 release, 1 deposit, 2 largest thickness, 3 speed, 4 pressure, 5 h v, 6 the reference.
  std::vector<const std::vector<double>*> fields{&deposit.start_thickness, &deposit.thickness, &deposit.max_thickness, &deposit.max_speed,
                                                 &deposit.max_pressure_kpa, &deposit.max_momentum};
  if (reference) fields.push_back(&deposit.thickness);  // a place for the reference's column, filled below
  std::vector<ProfileStation> stations;
  try {
    stations = sample_path(line, deposit.grid, fields, nullptr, settings.path_width_m, deposit.cell);
  } catch (const std::invalid_argument& e) {
    throw InputDataError("path '" + *settings.path + "': " + e.what());
  }
  // The release may lie off the deposit's grid (a run without a snapshot of its start): its
  // thickness is sampled on a grid of its own, on the same lattice, at the same stations.
  const io::GridGeometry start_grid = grid_around(deposit.world_start, deposit.dx, deposit.cell, deposit.grid.origin_x, deposit.grid.origin_y);
  const std::vector<double> release = deposit_thickness(deposit.world_start, run.start.volume, deposit.dx, start_grid);
  const std::vector<ProfileStation> release_stations = sample_path(line, start_grid, {&release}, nullptr, settings.path_width_m, deposit.cell);
  for (std::size_t k = 0; k < stations.size(); ++k) stations[k].peaks[0] = release_stations[k].peaks[0];
  // The reference on its own grid too: it may reach beyond the deposit's.
  if (reference) {
    const std::vector<double> values(reference->values.begin(), reference->values.end());
    const std::vector<ProfileStation> along = sample_path(line, reference->grid, {&values}, nullptr, settings.path_width_m, deposit.cell);
    for (std::size_t k = 0; k < stations.size(); ++k) stations[k].peaks.back() = along[k].peaks[0];
  }
  // The terrain along the whole path, on a grid of its own around the path.
  if (run.terrain) {
    std::vector<Point3> vertices;
    for (const auto& p : line) vertices.push_back({p[0], p[1], 0.0});
    const io::GridGeometry path_grid = grid_around(vertices, deposit.dx, deposit.cell, deposit.grid.origin_x, deposit.grid.origin_y);
    const std::vector<double> elevation = terrain_elevation(*run.terrain, path_grid);
    const std::vector<ProfileStation> ground = sample_path(line, path_grid, {}, &elevation, settings.path_width_m, deposit.cell);
    for (std::size_t k = 0; k < stations.size(); ++k) stations[k].terrain = ground[k].terrain;
  }
  std::ostringstream csv;
  csv << "s_m,x,y,terrain_m,release_thickness_m,deposit_thickness_m,max_thickness_m,max_speed_m_s,max_pressure_kpa,max_momentum_m2_s"
      << (reference ? ",reference_m" : "") << "\n";
  // Nine significant digits: world coordinates of a metre in a UTM zone; empty where none.
  const auto cell = [](double v) {
    if (!std::isfinite(v)) return std::string();
    char text[32];
    std::snprintf(text, sizeof text, "%.9g", v);
    return std::string(text);
  };
  for (const auto& station : stations) {
    csv << cell(station.s) << ',' << cell(station.x) << ',' << cell(station.y) << ',' << cell(station.terrain);
    for (std::size_t f = 0; f < fields.size(); ++f) csv << ',' << (f >= 3 && f <= 5 && !with_frames ? std::string() : cell(station.peaks[f]));
    csv << '\n';
  }
  core::write_file(folder.stage("path_profile.csv"), csv.str(), "post: path profile");
  const std::size_t reach = with_frames ? 2 : 1;
  const PathFigures figures = path_figures(stations, 0, reach, deposit.threshold);
  LinePlot plot{"profile along the path", "s, horizontal distance along the path [m]", "elevation [m]", {}, {}, false};
  PlotSeries ground{"terrain", {}, {}}, start{"terrain + release", {}, {}},
      flow{with_frames ? "terrain + largest thickness" : "terrain + deposit", {}, {}};
  // A thickness drawn over the terrain where it reaches the threshold; a gap elsewhere.
  const auto over_terrain = [&](const ProfileStation& station, std::size_t field) {
    const double h = station.peaks[field];
    return station.terrain + (std::isfinite(h) && h >= deposit.threshold ? h : std::nan(""));
  };
  for (const auto& station : stations) {
    ground.x.push_back(station.s);
    ground.y.push_back(station.terrain);
    start.x.push_back(station.s);
    start.y.push_back(over_terrain(station, 0));
    flow.x.push_back(station.s);
    flow.y.push_back(over_terrain(station, reach));
  }
  plot.series = {ground, start, flow};
  const auto note = [&](const std::optional<double>& s, const std::string& what) {
    for (const auto& station : stations)
      if (s && station.s == *s && std::isfinite(station.terrain)) plot.notes.push_back({station.s, station.terrain, what});
  };
  note(figures.s_release_top, "release top");
  note(figures.s_runout, "runout point");
  if (run.terrain) write_line_plot_png(folder.stage("path_profile.png"), plot);
  const auto optional = [](const std::optional<double>& v) { return v ? json(*v) : json(nullptr); };
  json result = {{"path", *settings.path},
                 {"width_m", settings.path_width_m},
                 {"length_m", stations.back().s},
                 {"s_release_top_m", optional(figures.s_release_top)},
                 {"s_runout_m", optional(figures.s_runout)},
                 {"runout_from", with_frames ? "largest thickness over time" : "deposit thickness"},
                 {"drop_m", optional(figures.drop_m)},
                 {"travel_angle_deg", optional(figures.travel_angle_deg)}};
  if (reference) {
    const auto s_reference = farthest_station(stations, fields.size() - 1, reference_threshold);
    result["reference_s_runout_m"] = optional(s_reference);
    result["runout_difference_m"] = s_reference && figures.s_runout ? json(*figures.s_runout - *s_reference) : json(nullptr);
  }
  return result;
}

void write_energy_plot(const fs::path& path, const SimulatedRun& run, const DepositFigures& figures, bool log_axis) {
  LinePlot plot;
  plot.log_y = log_axis;
  plot.y_from_zero = !log_axis;
  plot.title = "Kinetic energy of the soil";
  plot.x_label = "time [s]";
  plot.y_label = "kinetic energy E_k [J]";
  PlotSeries series;
  for (const auto& sample : run.energy) {
    series.x.push_back(sample[0]);
    series.y.push_back(sample[1]);
  }
  plot.series.push_back(std::move(series));
  char note[96];
  std::snprintf(note, sizeof note, "peak %.3g J at %.3g s", figures.peak_energy[1], figures.peak_energy[0]);
  plot.notes.push_back({figures.peak_energy[0], figures.peak_energy[1], note});
  write_line_plot_png(path, plot);
}

std::string metrics_csv(const DepositFigures& figures, const json& comparison, const json& raster_comparison) {
  std::ostringstream csv;
  csv.precision(10);
  csv << "name,value,unit\n"
      << "L_M," << figures.metrics.largest_displacement << ",m\n"
      << "L_M_deposit," << figures.deposit_displacement << ",m\n"
      << "H_M," << figures.metrics.largest_drop << ",m\n"
      << "equivalent_friction_angle," << figures.metrics.equivalent_friction_angle_deg << ",deg\n"
      << "fahrboeschung," << figures.metrics.fahrboeschung << ",-\n"
      << "deposit_area," << figures.deposit_area << ",m2\n"
      << "deposit_volume," << figures.deposit_volume << ",m3\n"
      << "peak_kinetic_energy," << figures.peak_energy[1] << ",J\n"
      << "peak_speed," << figures.peak_speed[2] << ",m/s\n";
  if (!comparison.is_null())
    csv << "intersection_over_union," << comparison["intersection_over_union"].get<double>() << ",-\n"
        << "critical_success_index," << comparison["critical_success_index"].get<double>() << ",-\n"
        << "hausdorff_distance," << comparison["hausdorff_distance_m"].get<double>() << ",m\n"
        << "mean_distance," << comparison["mean_distance_m"].get<double>() << ",m\n";
  if (!raster_comparison.is_null())
    for (const char* which : {"final", "max_over_time"}) {
      const json& c = raster_comparison[which];
      if (c.is_null()) continue;
      const std::string prefix = std::string("reference_") + which + "_";
      const auto value = [](const json& v) { return v.is_null() ? std::string("") : v.dump(); };
      csv << prefix << "intersection_over_union," << value(c["intersection_over_union"]) << ",-\n"
          << prefix << "hit_rate," << value(c["hit_rate"]) << ",-\n"
          << prefix << "false_alarm_ratio," << value(c["false_alarm_ratio"]) << ",-\n"
          << prefix << "thickness_bias," << value(c["thickness_bias_m"]) << ",m\n"
          << prefix << "thickness_rmse," << value(c["thickness_rmse_m"]) << ",m\n";
    }
  return csv.str();
}

/// How each particle field is distributed at each snapshot (e.g. whether the median tan psi
/// of a dense fill turns negative as it spreads), without opening the snapshots.
std::string field_statistics_csv(const std::vector<Frame>& frames) {
  std::ostringstream csv;
  csv.precision(10);
  csv << "time_s,field,particles,mean,min,p10,p50,p90,max\n";
  const auto write_row = [&](double time, const std::string& name, std::vector<double> values) {
    if (values.empty()) return;
    std::sort(values.begin(), values.end());
    double sum = 0.0;
    for (const double v : values) sum += v;
    csv << time << "," << name << "," << values.size() << "," << sum / static_cast<double>(values.size()) << "," << values.front() << ","
        << nearest_rank(values, 0.1) << "," << nearest_rank(values, 0.5) << "," << nearest_rank(values, 0.9) << "," << values.back()
        << "\n";
  };
  for (const Frame& frame : frames) {
    write_row(frame.time_s, "speed_m_s", frame.speed);
    // The snapshot's other fields (the reader leaves out speed, density, id and material).
    for (const auto& [name, values] : frame.scalars) write_row(frame.time_s, name, values);
  }
  return csv.str();
}

/// Whether the flow has come to rest by the end: the deposit maps are of the last snapshot,
/// which is a deposit only once the kinetic energy has fallen to a small part of its peak. The
/// bound, 1% of the peak, is a convention of this project (the paper's runs end at 0.2% or
/// less, docs/shenzhen.md); the largest speed is given beside it, since a few thrown particles
/// can keep it high in a deposit at rest.
json rest_summary(const SimulatedRun& run, const DepositFigures& figures, core::Log& log) {
  const auto& last = run.energy.back();
  const double final_energy_share = figures.peak_energy[1] > 0 ? last[1] / figures.peak_energy[1] : 0.0;
  const bool at_rest = final_energy_share <= kRestEnergyShare;
  if (!at_rest) {
    std::ostringstream warning;
    warning << "post: the flow has not come to rest at t = " << core::format_figure(last[0]) << " s (E_k "
            << core::format_figure(100.0 * final_energy_share) << "% of its peak, largest speed " << core::format_figure(last[2])
            << " m/s): the maps show where it is then, not its deposit; run simulate longer";
    log.warning(warning.str());
  }
  return {{"final_to_peak_kinetic_energy", final_energy_share},
          {"final_max_speed_m_s", last[2]},
          {"bound_final_to_peak", kRestEnergyShare},
          {"at_rest", at_rest}};
}

using Options = core::TypedOptions<PostSettings>;

void read_intensity_scheme(PostSettings& post, const json& value, const core::OptionOrigin&) {
  post.intensity.kind = value == "pressure" ? IntensityScheme::Kind::pressure : IntensityScheme::Kind::debris_flow;
}

void read_intensity_pressure(PostSettings& post, const json& value, const core::OptionOrigin& origin) {
  if (value.size() != 2 || !value[0].is_number() || !value[1].is_number() || !(value[0].get<double>() > 0.0) ||
      !(value[1].get<double>() > value[0].get<double>()))
    throw ConfigError(origin.where + ": /intensity_pressure_kpa: must be two numbers [medium, high] with 0 < medium < high (got " +
                      value.dump() + ")");
  post.intensity.medium_kpa = value[0].get<double>();
  post.intensity.high_kpa = value[1].get<double>();
}

/// The hazard intensity classes' options (intensity.hpp, which cites the schemes).
void add_intensity_options(Options& options) {
  const IntensityScheme d;
  options
      .add_read("intensity_scheme", OptionType::string, read_intensity_scheme,
                "Classes of intensity.tif: debris_flow (Swiss criteria: high where the flow is thicker than intensity_thickness_m and "
                "faster than intensity_speed_m_s at once, medium elsewhere it passed) or pressure (by peak pressure rho v^2: "
                "intensity_pressure_kpa)")
      .set_default("debris_flow")
      .set_choices({"debris_flow", "pressure"});
  options.add("intensity_thickness_m", OptionType::number, &PostSettings::intensity, &IntensityScheme::thickness_m,
              "debris_flow scheme: the thickness above which, with the speed, a cell is of high intensity [m]")
      .set_default(d.thickness_m)
      .set_minimum(0.0, true);
  options.add("intensity_speed_m_s", OptionType::number, &PostSettings::intensity, &IntensityScheme::speed_m_s,
              "debris_flow scheme: the speed above which, with the thickness, a cell is of high intensity [m/s]")
      .set_default(d.speed_m_s)
      .set_minimum(0.0, true);
  options.add_read("intensity_pressure_kpa", OptionType::array, read_intensity_pressure,
                   "pressure scheme: [medium, high] bounds of the peak pressure [kPa] (Swiss avalanche zoning: [3, 30])")
      .set_default(json::array({d.medium_kpa, d.high_kpa}));
}

Options make_post_options() {
  Options options("post");
  options.add("simulate", OptionType::path, &PostSettings::run_files, &RunFiles::folder,
              "Output folder of a finished `runout simulate` run (its final_particles.h5, energy.csv and snapshots.pvd)")
      .set_required();
  options.add("particles", OptionType::path, &PostSettings::run_files, &RunFiles::start_particles, "The particles the run started from (the fill's particles.h5)").set_required();
  options.add("terrain", OptionType::path, &PostSettings::run_files, &RunFiles::terrain, "terrain.h5 the run flowed over: the hillshade of the map and the comparison's study area");
  options.add("raster_grid", OptionType::path, &PostSettings::run_files, &RunFiles::raster_grid,
              "A raster whose lattice the deposit rasters nest in (the terrain stage's terrain_tin.tif); default: a lattice anchored "
              "at the origin");
  options.add("output", OptionType::path, &PostSettings::output, "Output folder (created if missing)").set_required();
  options.add("threshold_m", OptionType::number, &PostSettings::threshold, "Thickness that bounds the deposit outline and area [m]")
      .set_default(0.5)
      .set_minimum(0.0, true);
  options.add("surveyed_outline", OptionType::path, &PostSettings::surveyed_outline,
              "Vector file of the surveyed deposit (any OGR format, any CRS: reprojected) to compare the outline with");
  options.add("reference_raster", OptionType::path, &PostSettings::reference_raster,
              "Raster to compare the deposit with (another model's deposit or maximum thickness, a DEM of difference) [m]; any "
              "CRS (reprojected) and grid (GDAL's warp, area-weighted, onto the deposit's); NoData is no deposit");
  options.add("reference_band", OptionType::integer, &PostSettings::reference_band, "Band of reference_raster (1-based)").set_default(1).set_minimum(1);
  options.add("reference_threshold_m", OptionType::number, &PostSettings::reference_threshold, "Thickness bounding the reference's footprint [m]; default: threshold_m")
      .set_minimum(0.0, true);
  options.add("reference_label", OptionType::string, &PostSettings::reference_label, "What the reference is, for the report and the map; default: its file name");
  options.add("assign_crs", OptionType::string, &PostSettings::assign_crs,
              "CRS of a reference_raster or surveyed_outline that states none, as gdal_translate -a_srs takes it: \"EPSG:32632\", "
              "WKT or PROJ");
  options.add("cell_size_m", OptionType::number, &PostSettings::cell_size,
              "Cell size of the deposit rasters [m]; default: the smallest whole division or multiple of raster_grid's cell that "
              "is at least the particle spacing dx (dx without raster_grid)")
      .set_minimum(0.0, true);
  options.add_choice("particle_volume", &PostSettings::volume_from_start, {{"start", true}, {"end", false}},
              "Volume each particle places in the rasters: start (the fill's volume: mass at its initial density) or end "
              "(mass over the density the solver ends with)")
      .set_default("start");
  options.add("path", OptionType::path, &PostSettings::path,
              "Vector file of one line, the path from the release to the runout (the thalweg): the profile along it "
              "(path_profile.csv, path_profile.png) and the runout point and travel angle");
  options.add("path_width_m", OptionType::number, &PostSettings::path_width_m,
              "Width of the corridor across the path whose largest values each station of the profile takes [m]")
      .set_default(100.0)
      .set_minimum(0.0, true);
  options.add("surveyed_label", OptionType::string, &PostSettings::surveyed_label, "What the surveyed outline is, for the map's legend; default: its layer's name");
  options.add_choice("energy_axis", &PostSettings::energy_axis_log, {{"linear", false}, {"log", true}},
              "The E_k(t) plot's energy axis: linear, or log (powers of ten), which shows the approach to rest")
      .set_default("linear");
  add_intensity_options(options);
  options.add_choice("vtk_frame", &PostSettings::vtk_frame, {{"local", io::VtkFrame::local}, {"world", io::VtkFrame::world}}, core::kVtkFrameDescription)
      .set_default("local");
  options.add("title", OptionType::string, &PostSettings::title, "Title of the maps; default: the pipeline's name in a pipeline, the simulate run's folder alone");
  return options;
}

const Options& post_options() {
  static const Options options = make_post_options();
  return options;
}

/// post's options read into their fields, after the checks across them. \throws ConfigError.
PostSettings post_settings(const json& config, const std::string& where, const std::string& source) {
  PostSettings post = post_options().read(config, {where, source});
  if (post.assign_crs) post.assign_crs_wkt = io::crs_wkt_from_user_input(*post.assign_crs, where + ": /assign_crs");
  if (!post.reference_raster) {
    if (post.reference_threshold) throw ConfigError(where + ": /reference_threshold_m: given without reference_raster");
    if (post.reference_label) throw ConfigError(where + ": /reference_label: given without reference_raster");
  }
  return post;
}

/// The options of post, parsed.
class PostPlan final : public core::StagePlan {
 public:
  PostPlan(const json& config, const std::string& source)
      : parameters_(config), settings_(post_settings(config, source + ": post", source)) {}
  fs::path output_folder() const override { return settings_.output; }
  json execute(core::RunContext& context, core::OutputFolder& folder) override;

 private:
  /// The raster cell: the option, else the smallest whole division or multiple of the DEM's
  /// cell that is at least dx, else dx.
  double cell_size(const SimulatedRun& run) const {
    double cell = run.end.lattice_spacing;
    if (run.dem_grid) cell = deposit_cell_size(std::min(run.dem_grid->cell_width, run.dem_grid->cell_height), cell);
    return settings_.cell_size.value_or(cell);
  }
  std::string map_title() const {
    const fs::path run = fs::absolute(settings_.run_files.folder).lexically_normal();
    return settings_.title.value_or("runout: deposit of " + run.parent_path().filename().string() + "/" +
                                                          run.filename().string());
  }
  void write_paraview(core::OutputFolder& folder, const Deposit& deposit, const SimulatedRun& run, bool with_frames) const;
  json summary(const SimulatedRun& run, const Deposit& deposit, const DepositFigures& figures, const json& outputs) const;

  /// The configuration as validated (defaults filled in), echoed in the summary, never read.
  json parameters_;
  PostSettings settings_;
};

void PostPlan::write_paraview(core::OutputFolder& folder, const Deposit& deposit, const SimulatedRun& run, bool with_frames) const {
  std::vector<io::PointScalars> fields{{"deposit_thickness_m", deposit.thickness},
                                       {"start_thickness_m", deposit.start_thickness}};
  if (with_frames) {
    fields.emplace_back("max_thickness_m", deposit.max_thickness);
    fields.emplace_back("max_speed_m_s", deposit.max_speed);
  }
  if (run.terrain) fields.emplace_back("terrain_elevation_m", terrain_elevation(*run.terrain, deposit.grid));
  io::write_image_data_vti(folder.stage("deposit.vti"), deposit.grid, run.end.origin, fields, settings_.vtk_frame);
  // Paths relative to the .xmf, so that the run folder can move as a whole.
  const fs::path out_folder = fs::absolute(settings_.output).lexically_normal();
  const auto relative = [&](const fs::path& file) { return fs::absolute(file).lexically_normal().lexically_relative(out_folder).string(); };
  io::write_particles_xdmf(folder.stage("particles.xmf"), {{0.0, relative(run.start_path), run.start.size()},
                                                           {run.end_time_s, relative(run.folder / "final_particles.h5"), run.end.size()}});
}

/// How much mass over density exceeds the start volume, at the end and at its largest over the
/// snapshots: the volume the rasters would gain with particle_volume = end.
json volume_inflation(const SimulatedRun& run, const std::vector<Frame>& frames) {
  double start = 0.0, end = 0.0;
  for (std::size_t n = 0; n < run.end.size(); ++n) {
    if (run.end.has_departed(n)) continue;
    start += run.start.volume[n];
    end += run.end.volume[n];
  }
  double largest = end / start;
  double when = run.end_time_s;
  for (const Frame& frame : frames)
    if (frame.volume_inflation > largest) {
      largest = frame.volume_inflation;
      when = frame.time_s;
    }
  return {{"end", end / start - 1.0}, {"largest_over_snapshots", largest - 1.0}, {"largest_at_time_s", when}};
}

json PostPlan::summary(const SimulatedRun& run, const Deposit& deposit, const DepositFigures& figures, const json& outputs) const {
  const auto point = [](const Point3& p) { return json::array({p[0], p[1], p[2]}); };
  const RunoutMetrics& metrics = figures.metrics;
  double start_volume = 0.0, particle_volume = 0.0, end_volume = 0.0;
  for (const double v : run.start.volume) start_volume += v;
  for (const double v : deposit.volume) particle_volume += v;
  for (const double v : run.end.volume) end_volume += v;
  const io::GridGeometry& grid = deposit.grid;
  return {{"inputs",
           {{"simulate", settings_.run_files.folder.string()},
            {"start_particles", run.start_path.string()},
            {"particles", run.end.size()},
            {"terrain", settings_.run_files.terrain ? json(*settings_.run_files.terrain) : json(nullptr)},
            {"raster_grid", settings_.run_files.raster_grid ? json(*settings_.run_files.raster_grid) : json(nullptr)},
            {"snapshots", run.snapshot_paths.size()}}},
          {"parameters", parameters_},
          {"grid",
           {{"west_m", grid.origin_x}, {"north_m", grid.origin_y}, {"cell_m", deposit.cell}, {"columns", grid.columns}, {"rows", grid.rows},
            {"crs_wkt", run.end.crs_wkt}}},
          {"figures",
           {{"L_M_m", metrics.largest_displacement},
            {"L_M_deposit_m", figures.deposit_displacement},
            {"main_deposit_share", figures.main_deposit_share},
            {"H_M_m", metrics.largest_drop},
            {"equivalent_friction_angle_deg", metrics.equivalent_friction_angle_deg},
            {"fahrboeschung", metrics.fahrboeschung},
            {"fahrboeschung_angle_deg", metrics.fahrboeschung_angle_deg},
            {"crown_m", point(metrics.crown)},
            {"toe_m", point(metrics.toe)},
            {"centre_of_mass_m", {{"start", point(metrics.centre_start)}, {"end", point(metrics.centre_end)}}},
            {"centre_displacement_m", metrics.centre_displacement},
            {"deposit",
             {{"threshold_m", settings_.threshold},
              {"area_m2", figures.deposit_area},
              {"volume_m3", figures.deposit_volume},
              {"outline_polygons", outputs.at("outline_polygons")},
              {"max_thickness_m", figures.thickest}}},
            {"volume_m3",
             {{"particles", particle_volume}, {"raster", figures.raster_volume}, {"beyond_raster", deposit.beyond_raster}, {"start", start_volume},
              {"end_mass_over_density", end_volume}, {"mass_over_density_inflation", outputs.at("inflation")},
              {"in_rasters", settings_.volume_from_start ? "start: the fill's volumes, at every time" : "end: mass over density"}}},
            {"departed", {{"particles", deposit.departed}, {"volume_m3", deposit.departed_volume}}},
            {"peak_kinetic_energy", {{"kinetic_energy_J", figures.peak_energy[1]}, {"time_s", figures.peak_energy[0]}}},
            {"peak_speed", {{"speed_m_s", figures.peak_speed[2]}, {"time_s", figures.peak_speed[0]}}},
            {"final_kinetic_energy_J", run.energy.back()[1]},
            {"rest", outputs.at("rest")},
            {"final_field_bands", outputs.at("final_field_bands")},
            {"over_time",
             {{"snapshots", outputs.at("snapshots")}, {"max_thickness_m", figures.thickest_ever}, {"max_cell_speed_m_s", figures.fastest_cell}}},
            {"intensity", outputs.at("intensity")},
            {"path", outputs.at("path")},
            {"comparison", outputs.at("comparison")},
            {"raster_comparison", outputs.at("raster_comparison")}}}};
}

json PostPlan::execute(core::RunContext& context, core::OutputFolder& folder) {
  core::Log& log = context.log;
  io::initialise_gdal();
  const SimulatedRun run = read_simulated_run(settings_.run_files);
  std::optional<SurveyedOutline> surveyed;
  if (settings_.surveyed_outline) surveyed = read_surveyed_outline(*settings_.surveyed_outline, settings_.surveyed_label, settings_.assign_crs_wkt, run);
  // The path's line is read with the other inputs, before any work.
  const std::vector<std::array<double, 2>> path_line =
      settings_.path ? read_path_line(*settings_.path, run.end.crs_wkt, settings_.assign_crs_wkt) : std::vector<std::array<double, 2>>();
  const std::vector<Frame> frames = read_frames(run, settings_.volume_from_start);
  const Deposit deposit = make_deposit(run, frames, cell_size(run), settings_.threshold, settings_.volume_from_start, settings_.intensity);
  const DepositFigures figures = deposit_figures(deposit, run);
  const io::GridGeometry& grid = deposit.grid;
  const std::string& crs = run.end.crs_wkt;

  log.attach_file(folder.stage("post.log").string());
  const std::vector<float> band = where_reached(deposit.thickness, deposit.thickness);
  io::write_geotiff(folder.stage("deposit_thickness.tif"), grid, crs, {&band}, {"deposit thickness [m]"}, deposit.metadata);
  json outputs = {{"final_field_bands", write_final_fields(folder.stage("final_fields.tif"), deposit, run, frames)},
                  {"snapshots", frames.size()},
                  {"inflation", volume_inflation(run, frames)}};
  if (deposit.departed > 0)
    log.warning("post: " + std::to_string(deposit.departed) + " particles (" + core::format_figure(deposit.departed_volume) +
                " m^3) left the simulated domain: they are in no raster and no figure");
  if (!frames.empty()) {
    const std::vector<float> thickest_band = where_reached(deposit.max_thickness, deposit.max_thickness),
                             speed_band = where_reached(deposit.max_speed, deposit.max_thickness);
    io::write_geotiff(folder.stage("max_thickness.tif"), grid, crs, {&thickest_band}, {"largest thickness over the snapshots [m]"},
                      deposit.metadata);
    io::write_geotiff(folder.stage("max_speed.tif"), grid, crs, {&speed_band}, {"largest particle speed over the snapshots [m/s]"},
                      deposit.metadata);
  }
  // GeoPackage counts its features while open (the GeoJSON writer reports none until closed).
  std::string simulated_wkt;
  outputs["outline_polygons"] =
      io::write_threshold_outline(folder.stage("deposit_outline.gpkg"), "GPKG", grid, crs, deposit.thickness, settings_.threshold, &simulated_wkt);
  outputs["raster_comparison"] = nullptr;
  MapOverlays overlays;
  overlays.surveyed = surveyed;
  std::optional<io::Raster> reference_raster;
  double reference_threshold = 0.0;
  if (settings_.reference_raster) {
    const ReferenceRaster reference = read_reference_raster(settings_, run, log);
    outputs["raster_comparison"] = compare_with_reference(reference, deposit, !frames.empty(), log, overlays.reference);
    overlays.reference_label = reference.label;
    reference_raster = reference.raster;
    reference_threshold = reference.threshold;
  }
  outputs["comparison"] = nullptr;
  if (surveyed) {
    const OutlineComparison c = compare_outlines(simulated_wkt, surveyed->wkt, surveyed->study_area, deposit.cell / 4.0);
    outputs["comparison"] = comparison_summary(c, *surveyed);
    log.info("post: against the surveyed outline: IoU " + core::format_figure(c.intersection_over_union) + ", Hausdorff " +
             core::format_figure(c.hausdorff_distance) + " m");
  }
  io::write_threshold_outline(folder.stage("deposit_outline.geojson"), "GeoJSON", grid, crs, deposit.thickness, settings_.threshold);
  const std::vector<io::ContourLine> contours = write_map(folder.stage("deposit_map.png"), map_title(), "deposit thickness [m]",
                                                          "simulated deposit", deposit.thickness, deposit, run, overlays);
  // The map's contours as a layer, for a GIS to draw under the rasters.
  if (run.terrain) io::write_contour_lines(folder.stage("contours.gpkg"), crs, contours);
  if (!frames.empty())
    write_map(folder.stage("affected_area_map.png"), map_title() + ": affected area", "max. thickness [m]", "affected (max. thickness)",
              deposit.max_thickness, deposit, run, overlays);
  outputs["intensity"] = frames.empty() ? json(nullptr) : write_hazard_intensity(folder, deposit, run, overlays, settings_.intensity, map_title());
  outputs["path"] = settings_.path ? write_path_profile(folder, deposit, run, settings_, path_line, !frames.empty(), reference_raster, reference_threshold)
                                   : json(nullptr);
  write_energy_plot(folder.stage("kinetic_energy.png"), run, figures, settings_.energy_axis_log);
  write_paraview(folder, deposit, run, !frames.empty());
  core::write_file(folder.stage("metrics.csv"), metrics_csv(figures, outputs["comparison"], outputs["raster_comparison"]), "post: table");
  if (!frames.empty()) core::write_file(folder.stage("field_statistics.csv"), field_statistics_csv(frames), "post: table");
  outputs["rest"] = rest_summary(run, figures, log);
  std::ostringstream done;
  done << "post: L_M " << core::format_figure(figures.metrics.largest_displacement) << " m, H_M "
       << core::format_figure(figures.metrics.largest_drop) << " m, deposit " << core::format_figure(figures.deposit_area) << " m^2 at "
       << core::format_figure(settings_.threshold) << " m (" << outputs["outline_polygons"].get<std::size_t>() << " polygons), peak E_k "
       << core::format_figure(figures.peak_energy[1]) << " J";
  log.info(done.str());
  return summary(run, deposit, figures, outputs);
}

}  // namespace

void register_stages(core::StageRegistry& registry) {
  registry.add(std::make_unique<core::PlannedStage<PostPlan>>(
      "post", "Deposit thickness raster, outline, runout metrics and E_k(t) of a simulate run (GeoTIFF, GeoJSON, GeoPackage, post.json)",
      post_options().options()));
}

}  // namespace runout::post
