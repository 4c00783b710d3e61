#include "scene_config.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "runout/core/progress.hpp"
#include "runout/core/error.hpp"
#include "runout/core/typed_options.hpp"
#include "runout/core/units.hpp"

namespace runout::simulate {

using core::OptionType;
using nlohmann::json;
using sph::Vec3;

std::string format_number(double value) {
  char text[32];
  std::snprintf(text, sizeof text, "%.4g", value);
  return text;
}

std::string format_point(const Vec3& x) {
  char text[96];
  std::snprintf(text, sizeof text, "(%.6g, %.6g, %.6g)", x[0], x[1], x[2]);
  return text;
}

sph::BasalFriction friction_law(const FrictionOptions& given, const std::string& at) {
  sph::BasalFriction law;
  law.static_angle_rad = units::deg_to_rad(given.static_deg);
  law.weakened_angle_rad = given.weakened_deg ? units::deg_to_rad(*given.weakened_deg) : law.static_angle_rad;
  if (law.weakened_angle_rad > law.static_angle_rad) throw ConfigError(at + "/basal_friction_weakened_deg: exceeds basal_friction_deg");
  const bool weakening = law.weakened_angle_rad < law.static_angle_rad;
  if (weakening != given.weakening_speed.has_value())
    throw ConfigError(at + "/weakening_speed_m_s: needed exactly when basal_friction_weakened_deg < basal_friction_deg");
  if (weakening) law.weakening_speed = *given.weakening_speed;
  return law;
}

namespace {

/// A friction zone's law from its entry's keys (which the option declarations do not reach).
sph::BasalFriction zone_friction_law(const json& entry, const std::string& at) {
  const auto angle = [&](const char* key, bool required) -> std::optional<double> {
    if (!entry.contains(key)) {
      if (required) throw ConfigError(at + "/" + key + ": required");
      return std::nullopt;
    }
    if (!entry[key].is_number()) throw ConfigError(at + "/" + key + ": must be a number");
    const double value = entry[key].get<double>();
    if (!(value > 0.0 && value < 90.0)) throw ConfigError(at + "/" + key + ": " + core::format_figure(value) + " is outside (0, 90) deg");
    return value;
  };
  FrictionOptions given;
  given.static_deg = *angle("basal_friction_deg", true);
  given.weakened_deg = angle("basal_friction_weakened_deg", false);
  if (entry.contains("weakening_speed_m_s")) {
    if (!entry["weakening_speed_m_s"].is_number() || !(entry["weakening_speed_m_s"].get<double>() > 0.0))
      throw ConfigError(at + "/weakening_speed_m_s: must be a positive number");
    given.weakening_speed = entry["weakening_speed_m_s"].get<double>();
  }
  return friction_law(given, at);
}

/// The friction_zones entries, each checked whole (keys, polygons' path, its law) before any
/// input is read. \throws ConfigError naming the entry and key.
std::vector<FrictionZoneSpec> parse_friction_zones(const json& list, const std::string& where) {
  std::vector<FrictionZoneSpec> zones;
  for (std::size_t k = 0; k < list.size(); ++k) {
    const std::string at = where + ": /friction_zones/" + std::to_string(k);
    const json& entry = list[k];
    if (!entry.is_object()) throw ConfigError(at + ": must be an object");
    core::check_object_keys(entry, {"polygons", "basal_friction_deg", "basal_friction_weakened_deg", "weakening_speed_m_s"}, at);
    if (!entry.contains("polygons") || !entry["polygons"].is_string()) throw ConfigError(at + "/polygons: required path of a vector file");
    zones.push_back({entry["polygons"].get<std::string>(), zone_friction_law(entry, at)});
  }
  return zones;
}

Vec3 vector_of(const json& value, const std::string& where) {
  if (!value.is_array() || value.size() != 3)
    throw ConfigError(where + ": must be an array of 3 numbers (got " + value.dump() + ")");
  Vec3 result{};
  for (int d = 0; d < 3; ++d) {
    if (!value[d].is_number() || !std::isfinite(value[d].get<double>()))
      throw ConfigError(where + ": must be an array of 3 finite numbers (got " + value.dump() + ")");
    result[d] = value[d].get<double>();
  }
  return result;
}


std::vector<sph::PlaneWall> parse_walls(const json& list, const std::string& where) {
  std::vector<sph::PlaneWall> walls;
  for (std::size_t k = 0; k < list.size(); ++k) {
    const std::string at = where + ": /walls/" + std::to_string(k);
    const json& entry = list[k];
    core::check_object_keys(entry, {"point", "normal", "slip"}, at);
    if (!entry.contains("point") || !entry.contains("normal")) throw ConfigError(at + ": needs point and normal");
    sph::PlaneWall wall;
    wall.point = vector_of(entry["point"], at + "/point");
    Vec3 normal = vector_of(entry["normal"], at + "/normal");
    const double length = std::sqrt(normal[0] * normal[0] + normal[1] * normal[1] + normal[2] * normal[2]);
    if (!(length > 0)) throw ConfigError(at + "/normal: must not be zero");
    for (auto& component : normal) component /= length;
    wall.normal = normal;
    const std::string slip = entry.value("slip", std::string("free"));
    if (slip != "free" && slip != "no_slip") throw ConfigError(at + "/slip: '" + slip + "' is not one of free, no_slip");
    wall.free_slip = slip == "free";
    walls.push_back(wall);
  }
  return walls;
}

using Options = core::TypedOptions<SceneSettings>;
using core::OptionOrigin;

Options::Reader read_domain_corner(std::optional<Vec3> SceneSettings::*corner) {
  return [corner](SceneSettings& scene, const json& value, const OptionOrigin& origin) {
    scene.*corner = vector_of(value, origin.where + (corner == &SceneSettings::domain_min ? ": /domain_min_m" : ": /domain_max_m"));
  };
}

void read_materials(SceneSettings& scene, const json& value, const OptionOrigin& origin) {
  scene.materials = material::parse_material_table(value, origin.where, origin.source);
}
void read_walls(SceneSettings& scene, const json& value, const OptionOrigin& origin) { scene.walls = parse_walls(value, origin.where); }
void read_friction_zones(SceneSettings& scene, const json& value, const OptionOrigin& origin) {
  scene.friction_zones = parse_friction_zones(value, origin.where);
}
void read_static_friction(SceneSettings& scene, const json& value, const OptionOrigin&) { scene.basal_friction.static_deg = value.get<double>(); }
void read_weakened_friction(SceneSettings& scene, const json& value, const OptionOrigin&) { scene.basal_friction.weakened_deg = value.get<double>(); }
void read_weakening_speed(SceneSettings& scene, const json& value, const OptionOrigin&) { scene.basal_friction.weakening_speed = value.get<double>(); }
void read_kernel(SceneSettings& scene, const json& value, const OptionOrigin&) {
  scene.solver.kernel = value == "wendland_c2" ? sph::KernelType::wendland_c2 : sph::KernelType::cubic_spline;
}
void read_gravity(SceneSettings& scene, const json& value, const OptionOrigin&) { scene.solver.gravity = {0.0, 0.0, -value.get<double>()}; }

/// The SPH scheme's options: kernel, smoothing, time step, viscosity, corrections, gravity, walls.
void add_numerics_options(Options& options) {
  options.add_read("kernel", OptionType::string, read_kernel,
              "Smoothing kernel; cubic_spline is the default because Wendland C2 fails the hydrostatic validation at h <= 1.6 dx "
              "(docs/sph.md)")
      .set_default("cubic_spline")
      .set_choices({"cubic_spline", "wendland_c2"});
  options.add("smoothing_ratio", OptionType::number, &SceneSettings::smoothing_ratio, "h / dx").set_default(1.3).set_minimum(1.0).set_maximum(2.5);
  options.add("cfl", OptionType::number, &SceneSettings::solver, &sph::SolverSettings::cfl,
                   "Courant number C_cfl of dt = C_cfl h / max(c + |v|)")
      .set_default(0.4)
      .set_minimum(0.0, true)
      .set_maximum(1.0);
  options.add("artificial_viscosity_alpha", OptionType::number, &SceneSettings::solver, &sph::SolverSettings::artificial_viscosity_alpha,
                   "Monaghan's alpha").set_default(0.1).set_minimum(0.0);
  options.add("artificial_viscosity_beta", OptionType::number, &SceneSettings::solver, &sph::SolverSettings::artificial_viscosity_beta,
                   "Monaghan's beta").set_default(0.0).set_minimum(0.0);
  options.add("artificial_stress", OptionType::number, &SceneSettings::solver, &sph::SolverSettings::artificial_stress,
                   "epsilon of Gray et al.'s (2001) artificial stress; 0 = off")
      .set_default(0.0)
      .set_minimum(0.0)
      .set_maximum(1.0);
  options.add("density_diffusion", OptionType::number, &SceneSettings::solver, &sph::SolverSettings::density_diffusion,
                   "delta of the delta-SPH density diffusion (fluids: 0.1); 0 = off")
      .set_default(0.0)
      .set_minimum(0.0)
      .set_maximum(1.0);
  options.add("velocity_gradient_correction", OptionType::boolean, &SceneSettings::solver, &sph::SolverSettings::velocity_gradient_correction,
              "Bonet-Lok corrected kernel gradient with its energy-consistent momentum form; exact for linear fields at free surfaces (docs/sph.md)")
      .set_default(true);
  options.add_read("gravity_m_s2", OptionType::number, read_gravity,
                   "|g|, acting along -z").set_default(9.81).set_minimum(0.0);
  options.add("wall_layers", OptionType::integer, &SceneSettings::wall_layers, "Layers of wall particles; default: enough for the kernel support, ceil(2 h / dx)")
      .set_minimum(1)
      .set_maximum(8);
  options.add("density_floor_ratio", OptionType::number, &SceneSettings::solver, &sph::SolverSettings::density_floor_ratio,
              "Lowest density a soil particle may reach, as a multiple of its model's reference density: a particle whose "
              "neighbours spread apart would otherwise thin without bound and collapse the time step (docs/sph.md)")
      .set_default(sph::SolverSettings{}.density_floor_ratio)
      .set_minimum(0.0, true)
      .set_maximum(1.0);
  options.add("density_ceiling_ratio", OptionType::number, &SceneSettings::solver, &sph::SolverSettings::density_ceiling_ratio,
              "Highest density a soil particle may reach, as a multiple of its model's reference density")
      .set_default(sph::SolverSettings{}.density_ceiling_ratio)
      .set_minimum(1.0);
}

/// How the run starts: the round-off perturbation, the terrain walls' scheme, the relaxation.
void add_start_options(Options& options) {
  options.add("position_perturbation_m", OptionType::number, &SceneSettings::position_perturbation,
              "Moves every soil particle by a pseudo-random offset of up to this much along each axis before the run [m]: "
              "a round-off-level perturbation (1e-9 m, say) measures how far the chaotic figures (L_M, E_k) spread; 0 = none")
      .set_default(0.0)
      .set_minimum(0.0)
      .set_maximum(1.0);
  options.add("perturbation_seed", OptionType::integer, &SceneSettings::perturbation_seed, "Seed of the position perturbation's generator")
      .set_default(1)
      .set_minimum(0);
  options.add_choice("vtk_frame", &SceneSettings::vtk_world, {{"local", false}, {"world", true}}, core::kVtkFrameDescription)
      .set_default("local");
  options.add_choice("terrain_walls", &SceneSettings::terrain_walls_near_flow, {{"near_flow", true}, {"everywhere", false}},
              "Where the terrain's wall particles are made: near_flow, anew at each neighbour-list build in the columns the soil "
              "can reach before the next (memory and work scale with the flow), or everywhere over the domain up front (the "
              "earlier scheme; the same physics, for comparison)")
      .set_default("near_flow");
  options.add("relaxation_time_s", OptionType::number, &SceneSettings::relaxation_time,
              "Dynamic relaxation before t = 0: damped steps over this simulated time; 0 = none")
      .set_default(0.0)
      .set_minimum(0.0);
  options.add("relaxation_damping_per_s", OptionType::number, &SceneSettings::relaxation_damping,
              "Damping xi of the relaxation [1/s]; default 2 pi c / (2 H), critical for the column's fundamental mode")
      .set_minimum(0.0, true);
}

Options make_scene_options() {
  Options options("simulate");
  options.add("output", OptionType::path, &SceneSettings::output, "Output folder (created if missing)").set_required();
  options.add("particles", OptionType::path, &SceneSettings::particles_path, "particles.h5 written by `runout fill` (or a final_particles.h5)").set_required();
  options.add_read("materials", OptionType::array, read_materials,
              "Only for particles that carry no material table (not made by fill): one entry per material id, {\"id\": 0, "
              "\"model\": \"drucker_prager\", \"parameters\": {...}}; a fill's particles run with the table the fill recorded");
  options.add_read("walls", OptionType::array, read_walls,
              "Rigid planes in the particles' local frame: {\"point\": [x, y, z], \"normal\": [nx, ny, nz], \"slip\": \"free\"|\"no_slip\"}; "
              "the normal points into the soil");
  options.add("terrain", OptionType::path, &SceneSettings::terrain_path, "terrain.h5 written by `runout terrain`: the rigid ground, with basal friction");
  options.add_read("basal_friction_deg", OptionType::number, read_static_friction,
                   "Static basal friction angle delta_s on the terrain (Liang et al. 2017: 30)")
      .set_default(30.0)
      .set_minimum(0.0, true)
      .set_maximum(90.0, true);
  options.add_read("basal_friction_weakened_deg", OptionType::number, read_weakened_friction,
              "Weakened basal friction angle delta_w (Liang et al. 2017: 25); default: delta_s, no weakening")
      .set_minimum(0.0, true)
      .set_maximum(90.0, true);
  options.add_read("weakening_speed_m_s", OptionType::number, read_weakening_speed,
                   "U_w of mu(U) = mu_w + (mu_s - mu_w) / (1 + U / U_w); required with weakening")
      .set_minimum(0.0, true);
  options.add_read("friction_zones", OptionType::array, read_friction_zones,
              "Zones of other basal friction: [{\"polygons\": vector file, \"basal_friction_deg\": ..., optional "
              "\"basal_friction_weakened_deg\", \"weakening_speed_m_s\"}]; the first zone listed that holds a point wins");
  options.add_read("domain_min_m", OptionType::array, read_domain_corner(&SceneSettings::domain_min),
              "Lower corner [x, y, z] of the box that wall particles cover (local frame); default with a terrain: its plan extent, "
              "from 10 dx below its lowest point");
  options.add_read("domain_max_m", OptionType::array, read_domain_corner(&SceneSettings::domain_max),
              "Upper corner [x, y, z] of that box (local frame); default with a terrain: its plan extent, to 10 dx above the higher of "
              "its top and the particles'");
  options.add("end_time_s", OptionType::number, &SceneSettings::end_time, "Simulated time to run to after t = 0").set_required().set_minimum(0.0, true);
  options.add("snapshot_interval_s", OptionType::number, &SceneSettings::snapshot_interval, "Simulated time between snapshots; default end_time_s / 40")
      .set_minimum(0.0, true);
  options.add("end_at_rest", OptionType::boolean, &SceneSettings::rest, &SceneSettings::RestCriterion::enabled,
              "End the run before end_time_s once the flow is at rest (rest_energy_share, rest_speed_m_s, held for rest_hold_s), "
              "with a last snapshot then")
      .set_default(false);
  options.add("rest_energy_share", OptionType::number, &SceneSettings::rest, &SceneSettings::RestCriterion::energy_share,
              "At rest: kinetic energy at most this share of its peak (post's at_rest takes 1%)")
      .set_default(0.01)
      .set_minimum(0.0, true)
      .set_maximum(1.0);
  options.add("rest_speed_m_s", OptionType::number, &SceneSettings::rest, &SceneSettings::RestCriterion::speed,
              "At rest: the largest particle speed at most this [m/s]")
      .set_default(0.5)
      .set_minimum(0.0, true);
  options.add("rest_hold_s", OptionType::number, &SceneSettings::rest, &SceneSettings::RestCriterion::hold,
              "At rest: both held for this long of simulated time [s]")
      .set_default(5.0)
      .set_minimum(0.0);
  options.add("checkpoint_interval_s", OptionType::number, &SceneSettings::checkpoint_interval, "Wall-clock time between checkpoints")
      .set_default(300.0)
      .set_minimum(0.0, true);
  options.add("resume", OptionType::boolean, &SceneSettings::resume,
              "Continue an interrupted run of the same configuration found in the output folder; false discards it")
      .set_default(true);
  add_numerics_options(options);
  add_start_options(options);
  return options;
}

}  // namespace

const core::TypedOptions<SceneSettings>& scene_options() {
  static const Options options = make_scene_options();
  return options;
}

SceneSettings scene_settings(const json& config, const std::string& where, const std::string& source) {
  SceneSettings scene = scene_options().read(config, {where, source});
  const auto& terrain_path = scene.terrain_path;
  if (scene.walls.empty() && !terrain_path) throw ConfigError(where + ": give terrain or walls (the soil needs a boundary)");
  scene.friction = friction_law(scene.basal_friction, where + ": ");
  scene.weakening = scene.friction.weakened_angle_rad < scene.friction.static_angle_rad;
  if (!terrain_path && (scene.basal_friction.weakened_deg || scene.basal_friction.weakening_speed || !scene.friction_zones.empty()))
    throw ConfigError(where + ": /basal_friction_weakened_deg, /weakening_speed_m_s, /friction_zones: only with terrain");
  if (scene.domain_min.has_value() != scene.domain_max.has_value())
    throw ConfigError(where + ": /domain_min_m, /domain_max_m: give both or neither");
  if (!scene.domain_min && !terrain_path) throw ConfigError(where + ": /domain_min_m, /domain_max_m: required without a terrain");
  if (scene.domain_min) {
    const sph::Box3 domain{*scene.domain_min, *scene.domain_max};
    for (int d = 0; d < 3; ++d) {
      if (!(domain.min[d] < domain.max[d]))
        throw ConfigError(where + ": /domain_max_m: must exceed domain_min_m in every coordinate");
      // The frame is local (the DEM's origin is subtracted): a landslide domain spans kilometres,
      // and beyond a thousand the wall lattice could neither be indexed nor held.
      for (const auto* corner : {&domain.min, &domain.max})
        if (std::abs((*corner)[d]) > kLargestDomainCoordinate)
          throw ConfigError(where + (corner == &domain.min ? ": /domain_min_m" : ": /domain_max_m") + ": " +
                            format_number((*corner)[d]) + " m lies more than 1000 km from the local origin");
    }
    scene.domain = domain;
  }
  if (scene.snapshot_interval == 0.0) scene.snapshot_interval = scene.end_time / 40.0;
  if (scene.snapshot_interval > scene.end_time) throw ConfigError(where + ": /snapshot_interval_s: exceeds end_time_s");
  if (scene.end_time / scene.snapshot_interval > kMostSnapshots)
    throw ConfigError(where + ": /snapshot_interval_s: gives " + format_number(scene.end_time / scene.snapshot_interval) +
                      " snapshots over end_time_s " + format_number(scene.end_time) + " s; at most " + format_number(kMostSnapshots));
  if (scene.relaxation_damping && scene.relaxation_time == 0.0)
    throw ConfigError(where + ": /relaxation_damping_per_s: only with relaxation_time_s > 0");
  return scene;
}

}  // namespace runout::simulate
