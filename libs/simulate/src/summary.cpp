#include "summary.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <tuple>

#include "runout/core/progress.hpp"
#include "runout/core/files.hpp"
#include "runout/core/units.hpp"
#include "runout/core/version.hpp"
#include "runout/io/particle_file.hpp"
#include "runout/io/vtk_writer.hpp"
#include "runout/simulate/solver_files.hpp"

namespace runout::simulate {

namespace {

using nlohmann::json;
using sph::Vec3;

/// Soil particles of the solver back into the particle-file layout, in id order.
ParticleSet final_particle_set(const sph::Particles& p, const ParticleSet& input) {
  ParticleSet result;
  result.origin = input.origin;
  result.crs_wkt = input.crs_wkt;
  result.lattice_spacing = input.lattice_spacing;
  std::vector<std::size_t> by_id(input.size(), 0);
  for (std::size_t i = 0; i < p.size(); ++i)
    if (p.kind[i] != sph::ParticleKind::wall) by_id[p.id[i]] = i;
  result.reserve(input.size());
  bool departed = false;
  for (std::size_t n = 0; n < input.size(); ++n) {
    const std::size_t i = by_id[n];
    const auto& sigma = p.stress[i];
    result.position.push_back(p.position[i]);
    result.mass.push_back(p.mass[i]);
    result.density.push_back(p.density[i]);
    result.volume.push_back(p.mass[i] / p.density[i]);
    result.material.push_back(input.material[n]);
    result.stress.push_back({sigma(0, 0), sigma(1, 1), sigma(2, 2), sigma(0, 1), sigma(1, 2), sigma(2, 0)});
    result.pore_pressure.push_back(p.pore_pressure[i]);
    departed = departed || p.kind[i] == sph::ParticleKind::departed;
  }
  if (departed) {
    result.departed.resize(input.size());
    for (std::size_t n = 0; n < input.size(); ++n) result.departed[n] = p.kind[by_id[n]] == sph::ParticleKind::departed;
  }
  return result;
}

/// The guard's corrections by depth below the terrain [dx]: each bin's bounds, count and share
/// of all soil particle-steps.
json terrain_depth_histogram(const sph::SolverStatus& status, double soil_particle_steps) {
  json bins = json::array();
  for (std::size_t bin = 0; bin < status.terrain_correction_depths.size(); ++bin) {
    const double low = bin == 0 ? 0.0 : sph::kTerrainDepthBounds[bin - 1];
    const json high = bin < sph::kTerrainDepthBounds.size() ? json(sph::kTerrainDepthBounds[bin]) : json(nullptr);
    const auto count = status.terrain_correction_depths[bin];
    bins.push_back({{"depth_from_dx", low},
                    {"depth_to_dx", high},
                    {"particle_steps", count},
                    {"share_of_particle_steps", soil_particle_steps > 0 ? static_cast<double>(count) / soil_particle_steps : 0.0}});
  }
  return bins;
}

/// energy.csv from the run's E_k(t) samples; returns the peaks of E_k and of the largest speed.
std::pair<json, json> write_energy_table(const std::filesystem::path& path, const json& energy) {
  json peak_energy = {{"kinetic_energy_J", 0.0}, {"time_s", 0.0}}, peak_speed = {{"speed_m_s", 0.0}, {"time_s", 0.0}};
  std::string csv = "time_s,kinetic_energy_J,max_speed_m_s\n";
  char row[96];
  for (const auto& sample : energy) {
    const double t = sample[0], e = sample[1], v = sample[2];
    std::snprintf(row, sizeof row, "%.9g,%.9g,%.9g\n", t, e, v);
    csv += row;
    if (e > peak_energy["kinetic_energy_J"].get<double>()) peak_energy = {{"kinetic_energy_J", e}, {"time_s", t}};
    if (v > peak_speed["speed_m_s"].get<double>()) peak_speed = {{"speed_m_s", v}, {"time_s", t}};
  }
  core::write_file(path, csv, "simulate: energy table");
  return {peak_energy, peak_speed};
}

/// The soil's mass, centre of mass from start to end, bounds at the end, and how many
/// particles ended outside the domain without having left it through its faces (the departed
/// ones are counted apart).
json mass_and_extent(const ParticleSet& final_particles, const Scene& scene, std::size_t& outside) {
  double final_mass = 0.0, com_start[3] = {0, 0, 0}, com_end[3] = {0, 0, 0};
  Vec3 lower = {INFINITY, INFINITY, INFINITY}, upper = {-INFINITY, -INFINITY, -INFINITY};
  outside = 0;
  for (std::size_t n = 0; n < final_particles.size(); ++n) {
    const double m = final_particles.mass[n];
    final_mass += m;
    bool inside = true;
    for (int d = 0; d < 3; ++d) {
      com_start[d] += m * scene.start_position[n][d];
      com_end[d] += m * final_particles.position[n][d];
      lower[d] = std::min(lower[d], final_particles.position[n][d]);
      upper[d] = std::max(upper[d], final_particles.position[n][d]);
      inside = inside && final_particles.position[n][d] >= scene.domain.min[d] && final_particles.position[n][d] <= scene.domain.max[d];
    }
    outside += !inside && !final_particles.has_departed(n);
  }
  for (int d = 0; d < 3; ++d) {
    com_start[d] /= final_mass;
    com_end[d] /= final_mass;
  }
  return {{"mass_kg", {{"start", scene.total_mass}, {"end", final_mass}}},
          {"centre_of_mass_m", {{"start", {com_start[0], com_start[1], com_start[2]}}, {"end", {com_end[0], com_end[1], com_end[2]}}}},
          {"bounds_m", {{"min", {lower[0], lower[1], lower[2]}}, {"max", {upper[0], upper[1], upper[2]}}}}};
}

/// Each material with who ends on its density floor: a share of a few percent marks a run
/// whose thinning rims the floor shaped (docs/sph.md, "Density bounds").
json material_figures(const sph::Solver& solver, const Scene& scene, std::size_t& at_floor_total) {
  const std::vector<std::size_t> at_floor = solver.particles_at_density_floor();
  at_floor_total = 0;
  json list = json::array();
  for (std::size_t k = 0; k < scene.materials.size(); ++k) {
    const material::MaterialEntry& material = scene.materials[k];
    at_floor_total += at_floor[k];
    list.push_back({{"id", material.id}, {"model", material.model_name}, {"parameters", material.parameters},
                    {"particles", scene.material_counts[k]},
                    {"density_floor_ratio",
                     std::isnan(material.density_floor_ratio) ? scene.settings.density_floor_ratio : material.density_floor_ratio},
                    {"density_floor_kg_m3", solver.density_floor(k)},
                    {"particles_at_density_floor_at_end", at_floor[k]}});
  }
  return list;
}

json speed_figures(const sph::SolverStatus& status, const SimulationRun& run, std::size_t soil_count) {
  const auto& timings = status.timings;
  const double timed = timings.neighbour_search + timings.deformation + timings.constitutive + timings.walls + timings.momentum +
                       timings.integration;
  const auto share = [&](double seconds) { return timed > 0 ? seconds / timed : 0.0; };
  const double stepping = run.stepping_seconds();
  return {{"stepping_s", stepping},
          {"particle_steps_per_s", stepping > 0 ? static_cast<double>(run.steps()) * static_cast<double>(soil_count) / stepping : 0.0},
          {"share",
           {{"neighbour_search", share(timings.neighbour_search)},
            {"deformation", share(timings.deformation)},
            {"constitutive", share(timings.constitutive)},
            {"walls", share(timings.walls)},
            {"momentum", share(timings.momentum)},
            {"integration", share(timings.integration)}}}};
}

}  // namespace

/// The particles that left the domain (frozen where they left): how many, their volume and its
/// share of the whole, with a warning when there are any.
json departed_figures(const ParticleSet& final_particles, const Scene& scene, core::Log& log) {
  double departed_volume = 0.0, volume = 0.0;
  std::size_t departed = 0;
  for (std::size_t n = 0; n < final_particles.size(); ++n) {
    volume += scene.input.volume[n];
    if (!final_particles.has_departed(n)) continue;
    ++departed;
    departed_volume += scene.input.volume[n];
  }
  if (departed > 0) {
    char line[320];
    std::snprintf(line, sizeof line,
                  "simulate: %zu particles (%.4g m^3, %.3g%% of the volume) left the domain or the terrain's edge and are frozen where they left: "
                  "post leaves them out of the deposit; widen domain_min_m / domain_max_m (or the terrain) to keep them",
                  departed, departed_volume, 100.0 * departed_volume / volume);
    log.warning(line);
  }
  return {{"particles", departed}, {"volume_m3", departed_volume}, {"share_of_volume", departed_volume / volume}};
}

namespace {

/// The plane walls as they run (the normal of unit length), for the summary.
json walls_json(const std::vector<sph::PlaneWall>& walls) {
  json list = json::array();
  for (const auto& wall : walls)
    list.push_back({{"point", {wall.point[0], wall.point[1], wall.point[2]}},
                    {"normal", {wall.normal[0], wall.normal[1], wall.normal[2]}},
                    {"slip", wall.free_slip ? "free" : "no_slip"}});
  return list;
}

}  // namespace

json publish_run(core::OutputFolder& folder, SimulationRun& run, const sph::Solver& solver, const Scene& scene,
                 const SceneSettings& settings, const json& parameters, core::Log& log) {
  const auto& status = solver.status();
  // The work folder keeps its snapshots until everything is published (they are linked into
  // the staged names, not moved): a run killed while publishing resumes at this step and
  // publishes again, where a moved snapshot had been lost to the dead process's staged name.
  std::vector<io::CollectionEntry> collection;
  for (std::size_t k = 0; k < run.snapshot_times().size(); ++k) {
    const std::string name = SimulationRun::snapshot_name(k);
    run.stage_from_work(folder, name);
    collection.push_back({run.snapshot_times()[k], name});
  }
  io::write_pvd(folder.stage("snapshots.pvd"), collection);
  Progress& progress = run.progress();
  if (progress.energy.empty() || progress.energy.back()[0].get<double>() < status.time)
    progress.energy.push_back({status.time, status.kinetic_energy, status.max_speed});
  const auto [peak_energy, peak_speed] = write_energy_table(folder.stage("energy.csv"), progress.energy);
  write_solver_particles_vtu(folder.stage("walls.vtu"), solver.particles(), scene.input.origin, status.time, {}, true, {}, run.vtk_world());
  ParticleSet final_particles = final_particle_set(solver.particles(), scene.input);
  // The table the particles ran with goes on with them (a continuation runs with it).
  final_particles.material_table = material::material_table_json(scene.materials).dump();
  io::write_particles_hdf5(folder.stage("final_particles.h5"), final_particles, version_line());

  std::size_t outside = 0, at_floor_total = 0;
  json figures = mass_and_extent(final_particles, scene, outside);
  if (outside > 0)
    log.warning("simulate: " + std::to_string(outside) + " particles ended outside the domain, where no wall particles support them");
  const json departed = departed_figures(final_particles, scene, log);
  const json audit = energy_audit(progress.audit, progress.energy, scene, log);
  const json material_list = material_figures(solver, scene, at_floor_total);
  const std::size_t soil_count = scene.input.size();
  const double soil_particle_steps = static_cast<double>(status.steps) * static_cast<double>(soil_count);
  const bool near_flow = settings.terrain_walls_near_flow;
  const std::size_t terrain_walls = near_flow ? status.peak_terrain_wall_particles : scene.terrain_wall_count;
  const sph::BasalFriction& friction = settings.friction;
  figures.update({{"time_s", status.time},
                  {"peak_kinetic_energy", peak_energy},
                  {"peak_speed", peak_speed},
                  {"steps", status.steps},
                  {"mean_dt_s", status.steps > 0 ? status.time / static_cast<double>(status.steps) : 0.0},
                  {"neighbour_rebuilds", status.neighbour_rebuilds},
                  {"mean_neighbours", status.mean_neighbours},
                  {"wall_corrections", status.wall_corrections},
                  {"terrain_corrections", status.terrain_corrections},
                  {"terrain_correction_depths", terrain_depth_histogram(status, soil_particle_steps)},
                  {"density_limited_particle_steps", status.density_limited},
                  {"density_floor",
                   {{"particles_at_end", at_floor_total},
                    {"share_of_particles_at_end", soil_count > 0 ? static_cast<double>(at_floor_total) / static_cast<double>(soil_count) : 0.0},
                    {"share_of_particle_steps_at_a_bound",
                     soil_particle_steps > 0 ? static_cast<double>(status.density_limited) / soil_particle_steps : 0.0}}},
                  {"terrain_violations", status.terrain_violations},
                  {"off_terrain_particle_steps", status.off_terrain},
                  {"departed_particles", status.departed},
                  {"departed", departed},
                  {"final_kinetic_energy_J", status.kinetic_energy},
                  {"final_max_speed_m_s", status.max_speed},
                  {"displacement", displacement_figures(solver.particles(), scene.start_position)},
                  {"particles_outside_domain", outside},
                  {"energy_audit", audit}});
  const json summary = {
      {"inputs",
       {{"particles", {{"path", settings.particles_path}, {"particles", soil_count}, {"dx_m", scene.dx}}},
        {"terrain", scene.terrain_inputs},
        {"friction_zones", scene.zone_inputs}}},
      {"parameters", parameters},
      {"scene",
       {{"materials", material_list},
        {"walls", walls_json(settings.walls)},
        {"wall_particles", scene.plane_wall_count + terrain_walls},
        {"terrain_walls", settings.terrain_walls_near_flow ? "near_flow" : "everywhere"},
        {"terrain_wall_particles", terrain_walls},
        {"basal_friction",
         scene.terrain ? json{{"static_deg", units::rad_to_deg(friction.static_angle_rad)},
                              {"weakened_deg", units::rad_to_deg(friction.weakened_angle_rad)},
                              {"weakening_speed_m_s", settings.weakening ? json(friction.weakening_speed) : json(nullptr)}}
                       : json(nullptr)},
        {"wall_layers", scene.layers},
        {"smoothing_length_m", scene.settings.smoothing_length},
        {"threads", run.threads()}}},
      {"relaxation", settings.relaxation_time > 0.0 ? progress.relaxation : json(nullptr)},
      {"figures", figures},
      {"speed", speed_figures(status, run, soil_count)},
      {"resumed_from_s", run.resumed() ? json(*run.resumed_from()) : json(nullptr)},
      {"end_at_rest",
       settings.rest.enabled ? json{{"energy_share", settings.rest.energy_share}, {"speed_m_s", settings.rest.speed}, {"hold_s", settings.rest.hold},
                                    {"ended_at_s", run.ended_at_rest() ? json(*run.ended_at_rest()) : json(nullptr)}}
                             : json(nullptr)},
      {"snapshots", run.snapshot_times().size()}};
  log.info("simulate: t = " + core::format_figure(status.time) + " s after " + std::to_string(status.steps) + " steps; kinetic energy " +
           core::format_figure(status.kinetic_energy) + " J, " + std::to_string(status.wall_corrections) + " wall corrections");
  log.detach_file();
  run.stage_from_work(folder, "simulate.log");
  return summary;
}

}  // namespace runout::simulate
