#include "runout/simulate/simulate_stage.hpp"

#include <omp.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <memory>
#include <numbers>
#include <optional>
#include <sstream>
#include <string_view>
#include <system_error>

#include "runout/core/error.hpp"
#include "runout/core/files.hpp"
#include "runout/core/json_file.hpp"
#include "runout/core/progress.hpp"
#include "runout/core/units.hpp"
#include "runout/core/version.hpp"
#include "runout/io/checkpoint_file.hpp"
#include "runout/io/crs.hpp"
#include "runout/io/particle_file.hpp"
#include "runout/io/terrain_file.hpp"
#include "runout/io/vtk_writer.hpp"
#include "runout/material/constitutive_model.hpp"
#include "runout/sph/solver.hpp"
#include "runout/terrain/polygon.hpp"
#include "runout/sph/wall_particles.hpp"

namespace runout::simulate {

namespace {

namespace fs = std::filesystem;
using core::OptionType;
using nlohmann::json;
using sph::Vec3;
using Clock = std::chrono::steady_clock;

/// Work folder inside the output folder: checkpoint, snapshots and log of a run in progress.
/// It survives a kill (that is what a resume reads) and is removed when the run completes.
constexpr const char* kWorkFolder = ".simulate-work";

core::OptionSet declare_options() {
  core::OptionSet options("simulate");
  options.add("output", OptionType::path, "Output folder (created if missing)").set_required();
  options.add("particles", OptionType::path, "particles.h5 written by `runout fill` (or a final_particles.h5)").set_required();
  options.add("materials", OptionType::array,
              "One entry per material id of the particles: {\"id\": 0, \"model\": \"drucker_prager\", \"parameters\": {...}}")
      .set_required();
  options.add("walls", OptionType::array,
              "Rigid planes in the particles' local frame: {\"point\": [x, y, z], \"normal\": [nx, ny, nz], \"slip\": \"free\"|\"no_slip\"}; "
              "the normal points into the soil");
  options.add("terrain", OptionType::path, "terrain.h5 written by `runout terrain`: the rigid ground, with basal friction");
  options.add("basal_friction_deg", OptionType::number, "Static basal friction angle delta_s on the terrain (Liang et al. 2017: 30)")
      .set_default(30.0)
      .set_minimum(0.0, true)
      .set_maximum(90.0, true);
  options.add("basal_friction_weakened_deg", OptionType::number,
              "Weakened basal friction angle delta_w (Liang et al. 2017: 25); default: delta_s, no weakening")
      .set_minimum(0.0, true)
      .set_maximum(90.0, true);
  options.add("weakening_speed_m_s", OptionType::number, "U_w of mu(U) = mu_w + (mu_s - mu_w) / (1 + U / U_w); required with weakening")
      .set_minimum(0.0, true);
  options.add("friction_zones", OptionType::array,
              "Zones of other basal friction: [{\"polygons\": vector file, \"basal_friction_deg\": ..., optional "
              "\"basal_friction_weakened_deg\", \"weakening_speed_m_s\"}]; the first zone listed that holds a point wins");
  options.add("domain_min_m", OptionType::array,
              "Lower corner [x, y, z] of the box that wall particles cover (local frame); default with a terrain: its plan extent, "
              "from 10 dx below its lowest point");
  options.add("domain_max_m", OptionType::array,
              "Upper corner [x, y, z] of that box (local frame); default with a terrain: its plan extent, to 10 dx above the higher of "
              "its top and the particles'");
  options.add("end_time_s", OptionType::number, "Simulated time to run to after t = 0").set_required().set_minimum(0.0, true);
  options.add("snapshot_interval_s", OptionType::number, "Simulated time between snapshots; default end_time_s / 40")
      .set_minimum(0.0, true);
  options.add("checkpoint_interval_s", OptionType::number, "Wall-clock time between checkpoints")
      .set_default(300.0)
      .set_minimum(0.0, true);
  options.add("resume", OptionType::boolean,
              "Continue an interrupted run of the same configuration found in the output folder; false discards it")
      .set_default(true);
  options.add("kernel", OptionType::string,
              "Smoothing kernel; cubic_spline is the default because Wendland C2 fails the hydrostatic validation at h <= 1.6 dx "
              "(docs/sph.md)")
      .set_default("cubic_spline")
      .set_choices({"cubic_spline", "wendland_c2"});
  options.add("smoothing_ratio", OptionType::number, "h / dx").set_default(1.3).set_minimum(1.0).set_maximum(2.5);
  options.add("cfl", OptionType::number, "Courant number C_cfl of dt = C_cfl h / max(c + |v|)")
      .set_default(0.4)
      .set_minimum(0.0, true)
      .set_maximum(1.0);
  options.add("artificial_viscosity_alpha", OptionType::number, "Monaghan's alpha").set_default(0.1).set_minimum(0.0);
  options.add("artificial_viscosity_beta", OptionType::number, "Monaghan's beta").set_default(0.0).set_minimum(0.0);
  options.add("artificial_stress", OptionType::number, "epsilon of Gray et al.'s (2001) artificial stress; 0 = off")
      .set_default(0.0)
      .set_minimum(0.0)
      .set_maximum(1.0);
  options.add("density_diffusion", OptionType::number, "delta of the delta-SPH density diffusion (fluids: 0.1); 0 = off")
      .set_default(0.0)
      .set_minimum(0.0)
      .set_maximum(1.0);
  options.add("velocity_gradient_correction", OptionType::boolean,
              "Bonet-Lok corrected kernel gradient with its energy-consistent momentum form; exact for linear fields at free surfaces (docs/sph.md)")
      .set_default(true);
  options.add("gravity_m_s2", OptionType::number, "|g|, acting along -z").set_default(9.81).set_minimum(0.0);
  options.add("wall_layers", OptionType::integer, "Layers of wall particles; default: enough for the kernel support, ceil(2 h / dx)")
      .set_minimum(1)
      .set_maximum(8);
  options.add("density_floor_ratio", OptionType::number,
              "Lowest density a soil particle may reach, as a multiple of its model's reference density: a particle whose "
              "neighbours spread apart would otherwise thin without bound and collapse the time step (docs/sph.md)")
      .set_default(sph::SolverSettings{}.density_floor_ratio)
      .set_minimum(0.0, true)
      .set_maximum(1.0);
  options.add("density_ceiling_ratio", OptionType::number,
              "Highest density a soil particle may reach, as a multiple of its model's reference density")
      .set_default(sph::SolverSettings{}.density_ceiling_ratio)
      .set_minimum(1.0);
  options.add("position_perturbation_m", OptionType::number,
              "Moves every soil particle by a pseudo-random offset of up to this much along each axis before the run [m]: "
              "a round-off-level perturbation (1e-9 m, say) measures how far the chaotic figures (L_M, E_k) spread; 0 = none")
      .set_default(0.0)
      .set_minimum(0.0)
      .set_maximum(1.0);
  options.add("perturbation_seed", OptionType::integer, "Seed of the position perturbation's generator")
      .set_default(1)
      .set_minimum(0);
  options.add("terrain_walls", OptionType::string,
              "Where the terrain's wall particles are made: near_flow, anew at each neighbour-list build in the columns the soil "
              "can reach before the next (memory and work scale with the flow), or everywhere over the domain up front (the "
              "earlier scheme; the same physics, for comparison)")
      .set_default("near_flow")
      .set_choices({"near_flow", "everywhere"});
  options.add("relaxation_time_s", OptionType::number,
              "Dynamic relaxation before t = 0: damped steps over this simulated time; 0 = none")
      .set_default(0.0)
      .set_minimum(0.0);
  options.add("relaxation_damping_per_s", OptionType::number,
              "Damping xi of the relaxation [1/s]; default 2 pi c / (2 H), critical for the column's fundamental mode")
      .set_minimum(0.0, true);
  return options;
}

/// A material of the scene: its id in the particle file and its model.
constexpr double kLargestDomainCoordinate = 1e6;  // [m] from the local origin
constexpr double kMostSnapshots = 1e5;
constexpr double kMostSteps = 1e9;                 // a run of more steps cannot finish on any machine runout targets
constexpr double kBytesPerParticle = 1300.0;       // measured 1235 B a particle with its lists and the last good copy (docs/benchmarks.md)

/// A number for a message, to four significant digits.
std::string format_number(double value) {
  char text[32];
  std::snprintf(text, sizeof text, "%.4g", value);
  return text;
}

struct SceneMaterial {
  std::int32_t id = 0;
  std::string model_name;
  json parameters;
  std::unique_ptr<material::ConstitutiveModel> model;
  double density_floor_ratio = std::numeric_limits<double>::quiet_NaN();  ///< NaN: the stage's density_floor_ratio
};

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

/// Checks that `entry` has only `allowed` keys.
void check_keys(const json& entry, const std::vector<std::string>& allowed, const std::string& where) {
  if (!entry.is_object()) throw ConfigError(where + ": must be an object (got " + entry.dump() + ")");
  for (const auto& [key, value] : entry.items()) {
    if (std::find(allowed.begin(), allowed.end(), key) != allowed.end()) continue;
    std::string list;
    for (const auto& name : allowed) list += (list.empty() ? "" : ", ") + name;
    throw ConfigError(where + "/" + key + ": unknown key (known: " + list + ")");
  }
}

std::vector<SceneMaterial> parse_materials(const json& list, const std::string& where, const std::string& source) {
  material::ModelRegistry registry;
  material::register_models(registry);
  if (list.empty()) throw ConfigError(where + ": /materials: needs at least one entry");
  std::vector<SceneMaterial> materials;
  for (std::size_t k = 0; k < list.size(); ++k) {
    const std::string at = where + ": /materials/" + std::to_string(k);
    const json& entry = list[k];
    check_keys(entry, {"id", "model", "parameters", "density_floor_ratio"}, at);
    if (!entry.contains("id") || !entry["id"].is_number_integer())
      throw ConfigError(at + "/id: required integer (the particles' material id)");
    if (!entry.contains("model") || !entry["model"].is_string()) throw ConfigError(at + "/model: required string");
    SceneMaterial material;
    material.id = entry["id"].get<std::int32_t>();
    for (const auto& other : materials)
      if (other.id == material.id) throw ConfigError(at + "/id: material id " + std::to_string(material.id) + " given twice");
    material.model_name = entry["model"].get<std::string>();
    material.parameters = entry.value("parameters", json::object());
    if (entry.contains("density_floor_ratio")) {
      const json& floor = entry["density_floor_ratio"];
      if (!floor.is_number() || !(floor.get<double>() > 0.0 && floor.get<double>() <= 1.0))
        throw ConfigError(at + "/density_floor_ratio: must be a number in (0, 1] (got " + floor.dump() + ")");
      material.density_floor_ratio = floor.get<double>();
    }
    try {
      material.model = registry.create(material.model_name, material.parameters, source + ": /materials/" + std::to_string(k) + "/parameters");
    } catch (const ConfigError& e) {
      throw ConfigError(at + ": " + e.what());
    }
    materials.push_back(std::move(material));
  }
  return materials;
}

/// One basal friction law from a JSON object with basal_friction_deg and, for weakening,
/// basal_friction_weakened_deg and weakening_speed_m_s (the keys of the scene itself).
sph::BasalFriction friction_law(const json& entry, const std::string& at) {
  const auto angle = [&](const char* key, bool required) -> std::optional<double> {
    if (!entry.contains(key)) {
      if (required) throw ConfigError(at + "/" + key + ": required");
      return std::nullopt;
    }
    if (!entry[key].is_number()) throw ConfigError(at + "/" + key + ": must be a number");
    const double value = entry[key].get<double>();
    if (!(value > 0.0 && value < 90.0)) throw ConfigError(at + "/" + key + ": " + std::to_string(value) + " is outside (0, 90) deg");
    return value;
  };
  sph::BasalFriction law;
  law.static_angle_rad = units::deg_to_rad(*angle("basal_friction_deg", true));
  const auto weakened = angle("basal_friction_weakened_deg", false);
  law.weakened_angle_rad = weakened ? units::deg_to_rad(*weakened) : law.static_angle_rad;
  if (law.weakened_angle_rad > law.static_angle_rad) throw ConfigError(at + "/basal_friction_weakened_deg: exceeds basal_friction_deg");
  const bool weakening = law.weakened_angle_rad < law.static_angle_rad;
  if (weakening != entry.contains("weakening_speed_m_s"))
    throw ConfigError(at + "/weakening_speed_m_s: needed exactly when basal_friction_weakened_deg < basal_friction_deg");
  if (weakening) {
    if (!entry["weakening_speed_m_s"].is_number() || !(entry["weakening_speed_m_s"].get<double>() > 0.0))
      throw ConfigError(at + "/weakening_speed_m_s: must be a positive number");
    law.weakening_speed = entry["weakening_speed_m_s"].get<double>();
  }
  return law;
}

/// The friction zones of the scene as the solver's grid (cells of dx / 2 over the domain's
/// plan; a cell takes the first zone, in list order, that holds its centre).
sph::FrictionZones friction_zones(const json& list, const sph::BasalFriction& outside, const TriangleMesh& mesh,
                                  const sph::Box3& domain, double dx, const std::string& where, json& inputs) {
  sph::FrictionZones zones;
  zones.laws = {outside};
  std::vector<terrain::PolygonSet> shapes;
  for (std::size_t k = 0; k < list.size(); ++k) {
    const std::string at = where + ": /friction_zones/" + std::to_string(k);
    const json& entry = list[k];
    if (!entry.is_object()) throw ConfigError(at + ": must be an object");
    check_keys(entry, {"polygons", "basal_friction_deg", "basal_friction_weakened_deg", "weakening_speed_m_s"}, at);
    if (!entry.contains("polygons") || !entry["polygons"].is_string()) throw ConfigError(at + "/polygons: required path of a vector file");
    zones.laws.push_back(friction_law(entry, at));
    const std::string path = entry["polygons"].get<std::string>();
    std::vector<terrain::Ring> rings = terrain::read_polygon_rings(path, "friction zone " + std::to_string(k), mesh.crs_wkt);
    if (rings.empty()) throw InputDataError("friction zone " + std::to_string(k) + " '" + path + "': holds no polygon");
    for (auto& ring : rings)
      for (auto& point : ring) {
        point[0] -= mesh.origin[0];
        point[1] -= mesh.origin[1];
      }
    shapes.emplace_back(std::move(rings));
    inputs.push_back({{"polygons", path}, {"basal_friction_deg", units::rad_to_deg(zones.laws.back().static_angle_rad)}});
  }
  zones.cell = 0.5 * dx;
  zones.west = domain.min[0];
  zones.north = domain.max[1];
  zones.columns = static_cast<int>(std::ceil((domain.max[0] - domain.min[0]) / zones.cell));
  zones.rows = static_cast<int>(std::ceil((domain.max[1] - domain.min[1]) / zones.cell));
  if (static_cast<double>(zones.columns) * zones.rows > 4e8)
    throw ConfigError(where + ": /friction_zones: the domain's plan needs over 4e8 cells of dx / 2");
  zones.law_index.assign(static_cast<std::size_t>(zones.columns) * static_cast<std::size_t>(zones.rows), 0);
  io::GridGeometry grid;
  grid.columns = zones.columns;
  grid.rows = zones.rows;
  grid.origin_x = zones.west;
  grid.origin_y = zones.north;
  grid.cell_width = grid.cell_height = zones.cell;
  // The last zone first, so that earlier ones overwrite it.
  for (std::size_t k = shapes.size(); k-- > 0;) shapes[k].rasterise(grid, zones.law_index, static_cast<std::uint8_t>(k + 1));
  return zones;
}

/// A model that declares `initial_solid_fraction` (m0) takes it from the particles: the fill
/// stage made their density (Eq. 11 of Liang et al. 2017) and geostatic stress for their m0,
/// so a scene value that differs would start every particle out of its state. Each material
/// id must carry one m0 (the fill gives each zone its own id).
void bind_solid_fractions(std::vector<SceneMaterial>& materials, const ParticleSet& input,
                          const std::vector<std::uint16_t>& material_index, const std::string& where,
                          const std::string& source, const std::string& in_file) {
  material::ModelRegistry registry;
  material::register_models(registry);
  constexpr const char* kKey = "initial_solid_fraction";
  for (std::size_t k = 0; k < materials.size(); ++k) {
    SceneMaterial& m = materials[k];
    if (registry.parameters(m.model_name).find(kKey) == nullptr) continue;
    double low = std::numeric_limits<double>::infinity(), high = -low;
    for (std::size_t n = 0; n < input.size(); ++n)
      if (material_index[n] == k) {
        low = std::min(low, input.initial_solid_fraction[n]);
        high = std::max(high, input.initial_solid_fraction[n]);
      }
    if (!(low <= high)) continue;  // no particle of this material
    const std::string at = where + ": /materials/" + std::to_string(k) + "/parameters/" + kKey;
    if (high - low > 1e-9)
      throw InputDataError(in_file + ": particles of material id " + std::to_string(m.id) + " carry m0 from " + std::to_string(low) +
                           " to " + std::to_string(high) + "; " + m.model_name + " needs one m0 per material id");
    if (m.parameters.contains(kKey)) {
      if (std::abs(m.parameters[kKey].get<double>() - low) > 1e-9)
        throw ConfigError(at + ": " + std::to_string(m.parameters[kKey].get<double>()) + " differs from the particles' m0 " +
                          std::to_string(low) + " (their density and stress were filled for it: re-run fill, or leave it out)");
      continue;
    }
    m.parameters[kKey] = low;
    m.model = registry.create(m.model_name, m.parameters, source + ": /materials/" + std::to_string(k) + "/parameters");
  }
}

std::vector<sph::PlaneWall> parse_walls(const json& list, const std::string& where) {
  std::vector<sph::PlaneWall> walls;
  for (std::size_t k = 0; k < list.size(); ++k) {
    const std::string at = where + ": /walls/" + std::to_string(k);
    const json& entry = list[k];
    check_keys(entry, {"point", "normal", "slip"}, at);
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

double distance_to(const sph::PlaneWall& wall, const Vec3& x) {
  return (x[0] - wall.point[0]) * wall.normal[0] + (x[1] - wall.point[1]) * wall.normal[1] + (x[2] - wall.point[2]) * wall.normal[2];
}

std::string format_point(const Vec3& x) {
  char text[96];
  std::snprintf(text, sizeof text, "(%.6g, %.6g, %.6g)", x[0], x[1], x[2]);
  return text;
}

/// The solver's checkpointed bookkeeping of the stage.
struct Progress {
  std::string phase = "relaxation";  ///< "relaxation" or "run"
  std::size_t next_snapshot = 0;
  json relaxation = json::object();  ///< figures of the finished relaxation
  json energy = json::array();       ///< [t, E_k, largest speed] of the run, about every end_time / 1000
};

json progress_json(const Progress& progress, const std::string& fingerprint, int threads) {
  return {{"phase", progress.phase}, {"next_snapshot", progress.next_snapshot}, {"relaxation", progress.relaxation},
          {"energy", progress.energy}, {"fingerprint", fingerprint}, {"threads", threads}};
}

/// Writes `path` through a temporary name so that it is either complete or absent: a failed
/// write (a full disk) leaves the earlier `path`, the last good checkpoint, as it was.
template <typename TWrite>
void write_atomically(const fs::path& path, TWrite&& write) {
  const fs::path partial = path.string() + ".partial";
  std::error_code code;
  try {
    write(partial);
  } catch (...) {
    fs::remove(partial, code);
    throw;
  }
  fs::rename(partial, path, code);
  if (code) throw Error("'" + path.string() + "': cannot finalise (" + code.message() + ")");
}

/// Displacement figures of the soil from `start` (indexed by id).
json displacement_figures(const sph::Particles& p, const std::vector<Vec3>& start) {
  double largest = 0.0, sum = 0.0, largest_horizontal = 0.0;
  std::size_t count = 0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    if (p.kind[i] != sph::ParticleKind::soil) continue;
    const Vec3& x0 = start[p.id[i]];
    const double dx = p.position[i][0] - x0[0], dy = p.position[i][1] - x0[1], dz = p.position[i][2] - x0[2];
    const double length = std::sqrt(dx * dx + dy * dy + dz * dz);
    largest = std::max(largest, length);
    largest_horizontal = std::max(largest_horizontal, std::sqrt(dx * dx + dy * dy));
    sum += length;
    ++count;
  }
  return {{"max_m", largest}, {"mean_m", count > 0 ? sum / static_cast<double>(count) : 0.0}, {"max_horizontal_m", largest_horizontal}};
}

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
  for (std::size_t n = 0; n < input.size(); ++n) {
    const std::size_t i = by_id[n];
    const auto& sigma = p.stress[i];
    result.position.push_back(p.position[i]);
    result.mass.push_back(p.mass[i]);
    result.density.push_back(p.density[i]);
    result.volume.push_back(p.mass[i] / p.density[i]);
    result.initial_solid_fraction.push_back(input.initial_solid_fraction[n]);
    result.material.push_back(input.material[n]);
    result.stress.push_back({sigma(0, 0), sigma(1, 1), sigma(2, 2), sigma(0, 1), sigma(1, 2), sigma(2, 0)});
    result.pore_pressure.push_back(p.pore_pressure[i]);
  }
  return result;
}

/// The quantities the soil particles' models derive (dilatancy: m_s, K's, N, tan psi, sigma_e...),
/// one array per name over all solver particles; particles whose model lacks a name get 0.
std::vector<io::PointScalars> derived_fields(const sph::Particles& p, const std::vector<const material::ConstitutiveModel*>& models) {
  std::vector<io::PointScalars> fields;
  std::vector<std::vector<std::size_t>> slot(models.size());  // model -> field index of each of its names
  for (std::size_t k = 0; k < models.size(); ++k)
    for (const auto& name : models[k]->derived_field_names()) {
      auto found = std::find_if(fields.begin(), fields.end(), [&](const auto& f) { return f.first == name; });
      if (found == fields.end()) {
        fields.push_back({name, std::vector<double>(p.size(), 0.0)});
        found = fields.end() - 1;
      }
      slot[k].push_back(static_cast<std::size_t>(found - fields.begin()));
    }
  if (fields.empty()) return fields;
  for (std::size_t i = 0; i < p.size(); ++i) {
    if (p.kind[i] != sph::ParticleKind::soil || slot[p.material[i]].empty()) continue;
    material::MaterialPoint point;
    point.stress = p.stress[i];
    point.density = p.density[i];
    point.pore_pressure = p.pore_pressure[i];
    const std::vector<double> values = models[p.material[i]]->derived_fields(point, p.velocity_gradient[i]);
    for (std::size_t f = 0; f < values.size(); ++f) fields[slot[p.material[i]][f]].second[i] = values[f];
  }
  return fields;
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

/// What the configuration alone fixes, checked as a whole before any input is read (the
/// pipeline runs this check for every simulate stage before any stage starts).
struct SceneSettings {
  std::vector<SceneMaterial> materials;
  std::vector<sph::PlaneWall> walls;
  std::optional<std::string> terrain_path;
  sph::BasalFriction friction;
  bool weakening = false;
  std::optional<sph::Box3> domain;  ///< none: the terrain's extent
  double end_time = 0, snapshot_interval = 0, relaxation_time = 0;
};

SceneSettings scene_settings(const json& config, const std::string& where, const std::string& source) {
  SceneSettings scene;
  scene.materials = parse_materials(config.at("materials"), where, source);
  scene.walls = parse_walls(config.value("walls", json::array()), where);
  scene.terrain_path = core::optional_text(config, "terrain");
  const auto& terrain_path = scene.terrain_path;
  if (scene.walls.empty() && !terrain_path) throw ConfigError(where + ": give terrain or walls (the soil needs a boundary)");
  scene.friction = friction_law(config, where + ": ");
  scene.weakening = scene.friction.weakened_angle_rad < scene.friction.static_angle_rad;
  if (!terrain_path && (config.contains("basal_friction_weakened_deg") || config.contains("weakening_speed_m_s") ||
                        config.contains("friction_zones")))
    throw ConfigError(where + ": /basal_friction_weakened_deg, /weakening_speed_m_s, /friction_zones: only with terrain");
  if (config.contains("domain_min_m") != config.contains("domain_max_m"))
    throw ConfigError(where + ": /domain_min_m, /domain_max_m: give both or neither");
  if (!config.contains("domain_min_m") && !terrain_path) throw ConfigError(where + ": /domain_min_m, /domain_max_m: required without a terrain");
  if (config.contains("domain_min_m")) {
    const sph::Box3 domain{vector_of(config.at("domain_min_m"), where + ": /domain_min_m"),
                           vector_of(config.at("domain_max_m"), where + ": /domain_max_m")};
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
  scene.end_time = config.at("end_time_s").get<double>();
  scene.snapshot_interval = config.value("snapshot_interval_s", scene.end_time / 40.0);
  if (scene.snapshot_interval > scene.end_time) throw ConfigError(where + ": /snapshot_interval_s: exceeds end_time_s");
  if (scene.end_time / scene.snapshot_interval > kMostSnapshots)
    throw ConfigError(where + ": /snapshot_interval_s: gives " + format_number(scene.end_time / scene.snapshot_interval) +
                      " snapshots over end_time_s " + format_number(scene.end_time) + " s; at most " + format_number(kMostSnapshots));
  scene.relaxation_time = config.at("relaxation_time_s").get<double>();
  if (config.contains("relaxation_damping_per_s") && scene.relaxation_time == 0.0)
    throw ConfigError(where + ": /relaxation_damping_per_s: only with relaxation_time_s > 0");
  return scene;
}

/// Refuses a scene whose particles cannot fit in this machine's memory, before any is made: the
/// soil, plus the wall lattice the plane walls' slabs (each at most a face of the domain) and, made
/// over the whole domain, the terrain's layers take, at kBytesPerParticle each.
void check_memory_need(std::size_t soil, std::size_t plane_walls, bool terrain_walls_near_flow, const sph::Box3& domain, double dx,
                       int layers, const std::string& where) {
  const double nx = (domain.max[0] - domain.min[0]) / dx + 2.0 * layers, ny = (domain.max[1] - domain.min[1]) / dx + 2.0 * layers,
               nz = (domain.max[2] - domain.min[2]) / dx + 2.0 * layers;
  const double largest_face = std::max({nx * ny, ny * nz, nx * nz});
  double walls = static_cast<double>(plane_walls) * largest_face * layers;
  if (!terrain_walls_near_flow) walls += nx * ny * layers;
  const double particles = static_cast<double>(soil) + walls;
  const double pages = static_cast<double>(sysconf(_SC_PHYS_PAGES)), page = static_cast<double>(sysconf(_SC_PAGE_SIZE));
  const double memory = pages > 0 && page > 0 ? pages * page : 0.0;
  const double need = particles * kBytesPerParticle;
  if (memory > 0.0 && need > 0.8 * memory)
    throw InputDataError(where + ": " + format_number(static_cast<double>(soil)) + " soil particles and up to " + format_number(walls) +
                         " wall particles at dx " + format_number(dx) + " m need about " + format_number(need / 1e9) +
                         " GB, more than this machine's " + format_number(memory / 1e9) +
                         " GB allow: coarsen the fill's dx_m or shrink the domain");
}

class SimulateStage final : public core::Stage {
 public:
  SimulateStage() : options_(declare_options()) {}
  std::string name() const override { return "simulate"; }
  std::string description() const override {
    return "SPH run of the fill's particles (snapshots, checkpoints with resume, final_particles.h5, simulate.json)";
  }
  const core::OptionSet& options() const override { return options_; }
  void check_configuration(const json& raw_config, const std::string& source) const override {
    scene_settings(options_.validate(raw_config, source), source + ": simulate", source);
  }
  json run(const json& raw_config, core::RunContext& context) const override;

 private:
  core::OptionSet options_;
};

json SimulateStage::run(const json& raw_config, core::RunContext& context) const {
  core::Log& log = context.log;
  const auto start = Clock::now();
  const json config = options_.validate(raw_config, context.config_source);
  const std::string where = context.config_source + ": simulate";

  // ---- 1. The configuration as a whole. --------------------------------------------------
  SceneSettings scene = scene_settings(config, where, context.config_source);
  std::vector<SceneMaterial>& materials = scene.materials;
  const std::vector<sph::PlaneWall>& walls = scene.walls;
  const std::optional<std::string>& terrain_path = scene.terrain_path;
  const sph::BasalFriction& friction = scene.friction;
  const bool weakening = scene.weakening;
  sph::Box3 domain = scene.domain.value_or(sph::Box3{});
  const double end_time = scene.end_time;
  const double snapshot_interval = scene.snapshot_interval;
  const double relaxation_time = scene.relaxation_time;
  const fs::path output = config.at("output").get<std::string>();

  // ---- 2. Read and check every input. ------------------------------------------------------
  const std::string particles_path = config.at("particles").get<std::string>();
  const ParticleSet input = io::read_particles_hdf5(particles_path);
  const std::string in_file = "particles '" + particles_path + "'";
  if (input.size() == 0) throw InputDataError(in_file + ": holds no particles");
  if (!(input.lattice_spacing > 0)) throw InputDataError(in_file + ": lattice spacing is not positive");
  const double dx = input.lattice_spacing;
  if (!config.contains("domain_min_m")) {
    // The terrain's plan extent, and in z from below its lowest point to above everything.
    const TriangleMesh mesh = io::read_terrain_hdf5(*terrain_path);
    domain.min.fill(INFINITY);
    domain.max.fill(-INFINITY);
    for (const auto& v : mesh.vertices)
      for (int d = 0; d < 3; ++d) {
        domain.min[d] = std::min(domain.min[d], v[d]);
        domain.max[d] = std::max(domain.max[d], v[d]);
      }
    for (const auto& x : input.position) domain.max[2] = std::max(domain.max[2], x[2]);
    domain.min[2] -= 10.0 * dx;
    domain.max[2] += 10.0 * dx;
    if (!(domain.max[0] > domain.min[0] && domain.max[1] > domain.min[1]))
      throw InputDataError("terrain '" + *terrain_path + "': covers no plan area");
  }
  std::vector<const material::ConstitutiveModel*> models;
  std::vector<std::size_t> material_counts(materials.size(), 0);
  std::vector<std::uint16_t> material_index(input.size(), 0);
  for (std::size_t n = 0; n < input.size(); ++n) {
    const auto found = std::find_if(materials.begin(), materials.end(), [&](const auto& m) { return m.id == input.material[n]; });
    if (found == materials.end())
      throw ConfigError(where + ": /materials: no entry for material id " + std::to_string(input.material[n]) + " of " + in_file);
    material_index[n] = static_cast<std::uint16_t>(found - materials.begin());
    ++material_counts[material_index[n]];
  }
  bind_solid_fractions(materials, input, material_index, where, context.config_source, in_file);
  double viscosity = 0.0;
  for (const auto& m : materials) {
    models.push_back(m.model.get());
    viscosity = std::max(viscosity, m.model->dynamic_viscosity());
  }
  for (std::size_t n = 0; n < input.size(); ++n) {
    const Vec3& x = input.position[n];
    for (int d = 0; d < 3; ++d)
      if (x[d] < domain.min[d] || x[d] > domain.max[d])
        throw InputDataError(in_file + ": particle " + std::to_string(n) + " at " + format_point(x) + " lies outside the domain");
    for (std::size_t w = 0; w < walls.size(); ++w)
      if (distance_to(walls[w], x) < 0.0)
        throw InputDataError(in_file + ": particle " + std::to_string(n) + " at " + format_point(x) + " lies behind wall " +
                             std::to_string(w));
  }
  std::optional<sph::TerrainSurface> terrain;
  json terrain_inputs = nullptr;
  std::optional<sph::FrictionZones> zones;
  json zone_inputs = json::array();
  if (terrain_path) {
    const TriangleMesh mesh = io::read_terrain_hdf5(*terrain_path);
    const std::string in_terrain = "terrain '" + *terrain_path + "'";
    for (int d = 0; d < 2; ++d)
      if (std::abs(mesh.origin[d] - input.origin[d]) > 1e-6)
        throw InputDataError(in_file + ": its origin differs from " + in_terrain + "'s (fill the particles on this terrain)");
    if (!input.crs_wkt.empty() && !mesh.crs_wkt.empty() && !io::same_crs(input.crs_wkt, mesh.crs_wkt))
      throw InputDataError(in_file + ": its CRS '" + io::describe_crs(input.crs_wkt).name + "' is not " + in_terrain + "'s '" +
                           io::describe_crs(mesh.crs_wkt).name + "' (fill the particles on this terrain)");
    try {
      terrain.emplace(mesh.vertices, mesh.triangles, domain);
    } catch (const std::invalid_argument& e) {
      throw InputDataError(in_terrain + ": " + e.what());
    }
    std::size_t below = 0, outside = 0;
    std::optional<std::size_t> first_below, first_outside;
    for (std::size_t n = 0; n < input.size(); ++n) {
      sph::TerrainSurface::Sample surface;
      const Vec3& x = input.position[n];
      if (!terrain->sample(x[0], x[1], surface)) {
        ++outside;
        if (!first_outside) first_outside = n;
      } else if (x[2] < surface.height) {
        ++below;
        if (!first_below) first_below = n;
      }
    }
    const auto world = [&](std::size_t n) {
      const Vec3& x = input.position[n];
      return format_point({x[0] + input.origin[0], x[1] + input.origin[1], x[2] + input.origin[2]});
    };
    if (outside > 0)
      throw InputDataError(in_file + ": " + std::to_string(outside) + " particles lie beyond " + in_terrain + " (first: particle " +
                           std::to_string(*first_outside) + " at " + world(*first_outside) + ")");
    if (below > 0)
      throw InputDataError(in_file + ": " + std::to_string(below) + " particles start below " + in_terrain + " (first: particle " +
                           std::to_string(*first_below) + " at " + world(*first_below) + ")");
    terrain_inputs = {{"path", *terrain_path}, {"triangles", terrain->input_triangle_count()},
                      {"triangles_over_domain", terrain->triangle_count()}};
    if (config.contains("friction_zones"))
      zones = friction_zones(config.at("friction_zones"), friction, mesh, domain, dx, where, zone_inputs);
  }
  // The solver integrates the particles' density; a model whose reference density differs
  // much from it starts out of equilibrium (e.g. a Tait fluid) -- say so.
  for (std::size_t k = 0; k < materials.size(); ++k) {
    if (material_counts[k] == 0) {
      log.warning("simulate: material id " + std::to_string(materials[k].id) + " is used by no particle");
      continue;
    }
    double sum = 0.0;
    for (std::size_t n = 0; n < input.size(); ++n)
      if (material_index[n] == k) sum += input.density[n];
    const double mean = sum / static_cast<double>(material_counts[k]);
    const double reference = materials[k].model->reference_density();
    if (std::abs(mean - reference) > 0.02 * reference)
      log.warning("simulate: material id " + std::to_string(materials[k].id) + ": particles' mean density " + std::to_string(mean) +
                  " kg/m^3 differs from the model's reference density " + std::to_string(reference) + " kg/m^3 by more than 2%");
  }
  bool has_static_pore_pressure = false;
  for (std::size_t n = 0; n < input.size(); ++n)
    has_static_pore_pressure = has_static_pore_pressure || (input.pore_pressure[n] != 0.0 && !models[material_index[n]]->evolves_pore_pressure());
  if (has_static_pore_pressure)
    log.warning(terrain_path ? "simulate: the particles carry pore pressures: they lower the basal friction (effective normal "
                               "stress); their materials' models act on total stress and keep them constant"
                             : "simulate: the particles carry pore pressures, which their materials' models ignore (they act on "
                               "total stress); final_particles.h5 passes them through unchanged");

  sph::SolverSettings settings;
  settings.smoothing_length = config.at("smoothing_ratio").get<double>() * dx;
  settings.kernel = config.at("kernel") == "wendland_c2" ? sph::KernelType::wendland_c2 : sph::KernelType::cubic_spline;
  settings.cfl = config.at("cfl").get<double>();
  settings.viscosity = viscosity;
  settings.artificial_viscosity_alpha = config.at("artificial_viscosity_alpha").get<double>();
  settings.artificial_viscosity_beta = config.at("artificial_viscosity_beta").get<double>();
  settings.artificial_stress = config.at("artificial_stress").get<double>();
  settings.particle_spacing = dx;
  settings.density_diffusion = config.at("density_diffusion").get<double>();
  settings.velocity_gradient_correction = config.at("velocity_gradient_correction").get<bool>();
  settings.density_floor_ratio = config.at("density_floor_ratio").get<double>();
  for (const auto& m : materials) settings.material_density_floor_ratio.push_back(m.density_floor_ratio);
  settings.density_ceiling_ratio = config.at("density_ceiling_ratio").get<double>();
  settings.gravity = {0.0, 0.0, -config.at("gravity_m_s2").get<double>()};
  const int layers = config.contains("wall_layers") ? config.at("wall_layers").get<int>()
                                                    : static_cast<int>(std::ceil(2.0 * settings.smoothing_length / dx - 1e-9));

  // The round-off-level perturbation for measuring the spread of chaotic figures: splitmix64
  // (Steele, Lea & Flood 2014), so that a seed gives the same offsets with any standard library.
  const double perturbation = config.at("position_perturbation_m").get<double>();
  std::uint64_t generator_state = config.at("perturbation_seed").get<std::uint64_t>();
  const auto next_offset = [&]() {
    std::uint64_t z = (generator_state += 0x9E3779B97F4A7C15ULL);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    z ^= z >> 31;
    const double unit = static_cast<double>(z >> 11) * 0x1.0p-53;  // [0, 1)
    return perturbation * (2.0 * unit - 1.0);
  };
  sph::Particles particles;
  std::vector<Vec3> start_position(input.size());
  double total_mass = 0.0, mean_density = 0.0, low = INFINITY, high = -INFINITY;
  for (std::size_t n = 0; n < input.size(); ++n) {
    const auto& s = input.stress[n];
    material::Matrix3 sigma;
    sigma << s[0], s[3], s[5], s[3], s[1], s[4], s[5], s[4], s[2];
    Vec3 x = input.position[n];
    if (perturbation > 0.0)
      for (int d = 0; d < 3; ++d) x[d] += next_offset();
    particles.add_soil(x, input.mass[n], input.density[n], sigma, material_index[n], input.pore_pressure[n]);
    start_position[n] = input.position[n];
    total_mass += input.mass[n];
    mean_density += input.density[n];
    low = std::min(low, input.position[n][2]);
    high = std::max(high, input.position[n][2]);
  }
  mean_density /= static_cast<double>(input.size());
  check_memory_need(input.size(), walls.size(), config.at("terrain_walls") == "near_flow" || !terrain, domain, dx, layers, where);
  {
    // The first time step's sound-speed limit, C_cfl h / max(c + |v|), and the steps it
    // projects: a run that cannot finish (C_cfl 1e-300, an end time of 1e308 s) is refused
    // before any work. The other limits only shorten the step, so the projection is a floor.
    double fastest = 0.0;
    for (std::size_t n = 0; n < input.size(); ++n) {
      material::MaterialPoint point{particles.stress[n], input.density[n], input.pore_pressure[n]};
      const Vec3& v = particles.velocity[n];
      fastest = std::max(fastest, materials[material_index[n]].model->wave_speed(point) + std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]));
    }
    const double first_dt = std::min(settings.max_dt, settings.cfl * settings.smoothing_length / fastest);
    const double projected = (end_time + relaxation_time) / first_dt;
    if (!(projected <= kMostSteps))
      throw ConfigError(where + ": /end_time_s: " + format_number(end_time + relaxation_time) + " s at the first time step of " +
                        format_number(first_dt) + " s is " + (std::isfinite(projected) ? "at least " + format_number(projected) : std::string("countless")) +
                        " steps, more than " +
                        format_number(kMostSteps) + " can finish: shorten end_time_s, raise cfl or check the materials' moduli");
    log.info("simulate: first time step " + format_number(first_dt) + " s (C_cfl h / the fastest wave), at least " +
             format_number(projected) + " steps to " + format_number(end_time) + " s");
  }
  const std::size_t plane_wall_count =
      walls.empty() ? 0 : sph::add_plane_wall_particles(particles, walls, domain, dx, layers, mean_density);
  const bool terrain_walls_near_flow = config.at("terrain_walls") == "near_flow";
  std::optional<sph::TerrainWallLattice> terrain_wall_lattice;
  std::size_t terrain_wall_count = 0;  // made up front; near the flow: the most held at once, known after the run
  if (terrain) {
    try {
      terrain_wall_lattice = sph::TerrainWallLattice::over(domain, dx, layers, mean_density);
    } catch (const std::invalid_argument& e) {
      throw InputDataError(where + ": the domain: " + e.what());
    }
    if (!terrain_walls_near_flow) terrain_wall_count = sph::add_terrain_wall_particles(particles, *terrain, domain, dx, layers, mean_density);
  }
  const std::size_t soil_count = input.size();

  // Dynamic relaxation runs each model's relaxation variant where it has one (the dilatancy
  // model: drained elastic, pore pressure held; docs/model.md "Initial state").
  std::vector<std::unique_ptr<material::ConstitutiveModel>> relaxation_variants;
  std::vector<const material::ConstitutiveModel*> relaxation_models;
  for (const auto& m : materials) {
    relaxation_variants.push_back(m.model->for_relaxation());
    relaxation_models.push_back(relaxation_variants.back() ? relaxation_variants.back().get() : m.model.get());
  }
  double relaxation_damping = 0.0;
  if (relaxation_time > 0.0) {
    if (config.contains("relaxation_damping_per_s")) {
      relaxation_damping = config.at("relaxation_damping_per_s").get<double>();
    } else {
      // Critical damping 2 omega of the fundamental mode of a column of height H fixed at its
      // base, omega = pi c / (2 H), with the fastest initial wave speed c.
      double speed = 0.0;
      for (std::size_t n = 0; n < input.size(); ++n) {
        material::MaterialPoint point;
        point.stress = particles.stress[n];
        point.density = input.density[n];
        point.pore_pressure = input.pore_pressure[n];
        speed = std::max(speed, relaxation_models[material_index[n]]->wave_speed(point));
      }
      const double height = high - low + dx;
      relaxation_damping = 2.0 * std::numbers::pi * speed / (2.0 * height);
    }
  }

  // ---- 3. The work folder: a fresh run or the continuation of an interrupted one. ---------
  core::OutputFolder folder(output);
  const fs::path work = output / kWorkFolder;
  const fs::path checkpoint_path = work / "checkpoint.h5";
  json identity = config;
  identity.erase("resume");
  std::error_code code;
  identity["particles_file"] = {{"bytes", fs::file_size(particles_path, code)},
                                {"modified", static_cast<long long>(fs::last_write_time(particles_path, code).time_since_epoch().count())}};
  const std::string fingerprint = identity.dump();
  const int threads = context.threads > 0 ? context.threads : omp_get_max_threads();
  omp_set_num_threads(threads);

  Progress progress;
  std::optional<sph::SolverState> resumed_state;
  if (fs::exists(checkpoint_path)) {
    std::string metadata;
    sph::SolverState state = io::read_checkpoint_hdf5(checkpoint_path, &metadata);
    const json saved = json::parse(metadata, nullptr, false);
    const bool same = !saved.is_discarded() && saved.value("fingerprint", std::string()) == fingerprint;
    if (config.at("resume").get<bool>() && !same)
      throw ConfigError(where + ": output '" + output.string() +
                        "' holds an interrupted run of another configuration or particle file; set resume = false to discard it");
    if (config.at("resume").get<bool>()) {
      progress.phase = saved.at("phase").get<std::string>();
      progress.next_snapshot = saved.at("next_snapshot").get<std::size_t>();
      progress.relaxation = saved.at("relaxation");
      progress.energy = saved.value("energy", json::array());
      if (saved.at("threads").get<int>() != threads)
        log.warning("simulate: resuming with " + std::to_string(threads) + " threads where the run had " +
                    std::to_string(saved.at("threads").get<int>()) + ": the continuation is valid but not bit-identical");
      resumed_state = std::move(state);
    }
  }
  if (!resumed_state) {
    fs::remove_all(work, code);
    if (!fs::create_directories(work, code) && code)
      throw InputDataError("output '" + output.string() + "': cannot create " + work.string() + " (" + code.message() + ")");
  }
  log.attach_file((work / "simulate.log").string());
  std::ostringstream summary_line;
  summary_line << "simulate: " << soil_count << " particles, " << plane_wall_count + terrain_wall_count << " wall particles";
  if (terrain && terrain_walls_near_flow) summary_line << " and the terrain's made near the flow";
  summary_line << " (" << layers << " layers), dx " << dx
        << " m, h " << settings.smoothing_length << " m, " << threads << " threads";
  log.info(summary_line.str());
  if (resumed_state)
    log.info("simulate: resuming the " + progress.phase + " phase at t = " + std::to_string(resumed_state->status.time) + " s");

  // Snapshot times: every interval from 0, and the end time.
  std::vector<double> snapshot_times;
  const auto intervals = static_cast<std::size_t>(std::floor(end_time / snapshot_interval + 1e-9));
  for (std::size_t k = 0; k <= intervals; ++k) snapshot_times.push_back(static_cast<double>(k) * snapshot_interval);
  if (end_time - snapshot_times.back() > 1e-9 * end_time) snapshot_times.push_back(end_time);
  const auto snapshot_name = [](std::size_t k) {
    char name[48];
    std::snprintf(name, sizeof name, "snapshot_%04zu.vtu", k);
    return std::string(name);
  };

  auto last_checkpoint = Clock::now();
  double last_checkpoint_time = resumed_state ? resumed_state->status.time : -1.0;  // [s] of simulated time; < 0: none
  const double checkpoint_interval = config.at("checkpoint_interval_s").get<double>();
  // What a failure leaves to resume from, for its message: a checkpoint only once one was written.
  const auto checkpoint_note = [&]() {
    std::ostringstream note;
    if (last_checkpoint_time >= 0.0 && fs::exists(checkpoint_path))
      note << "; the last checkpoint (t = " << last_checkpoint_time << " s) is kept in " << work.string();
    else
      note << "; no checkpoint was written yet (one is written every checkpoint_interval_s = " << checkpoint_interval
           << " s of wall time)";
    return note.str();
  };
  // A failed write during the run (a full disk) says what is left to resume from.
  const auto with_checkpoint_note = [&](auto&& write) {
    try {
      write();
    } catch (const Error& error) {
      throw Error(std::string("simulate: ") + error.what() + checkpoint_note());
    }
  };
  const auto write_checkpoint = [&](const sph::Solver& solver) {
    with_checkpoint_note([&] {
      write_atomically(checkpoint_path, [&](const fs::path& path) {
        io::write_checkpoint_hdf5(path, solver.state(), version_line(), progress_json(progress, fingerprint, threads).dump());
      });
    });
    last_checkpoint = Clock::now();
    last_checkpoint_time = solver.status().time;
  };
  double stepping_seconds = 0.0, first_dt = 0.0;
  std::uint64_t soil_steps = 0;
  // Steps `solver` to `target` [s], checkpointing on the wall-clock interval.
  const auto advance = [&](sph::Solver& solver, double target, core::ProgressReporter& reporter, double offset, const char* phase) {
    const auto began = Clock::now();
    while (!solver.reached(target)) {
      const double remaining = target - solver.status().time;
      try {
        solver.step_towards(target);
      } catch (const sph::NonFiniteState& failure) {
        // The solver is back at the last good step: keep it as the checkpoint, for a look at
        // the state that failed and to resume from once the cause is found.
        if (failure.rolled_back && solver.status().steps > 0) write_checkpoint(solver);
        std::ostringstream message;
        message << "simulate: the step from t = " << failure.step_start_s << " s in the " << phase << " phase left a non-finite "
                << failure.field << " in particle " << failure.particle_id << "; the run stopped there (lower cfl or check the materials)"
                << checkpoint_note();
        throw Error(message.str());
      }
      ++soil_steps;
      const auto& status = solver.status();
      if (first_dt == 0.0) first_dt = status.dt;
      // The kinetic-energy history E_k(t) of the run (docs/model.md's runout metrics).
      if (std::string_view(phase) == "run" &&
          (progress.energy.empty() || status.time >= progress.energy.back()[0].get<double>() + end_time / 1000.0))
        progress.energy.push_back({status.time, status.kinetic_energy, status.max_speed});
      if (status.dt < 1e-3 * first_dt && !(remaining < 2.0 * status.dt)) {
        // A collapsed time step is a failure to report, not to grind through: name the limit
        // and the particle that set it, with its state.
        const auto& q = solver.particles();
        const auto limit = solver.last_time_step_limit();
        const std::size_t i = limit.particle;
        const auto magnitude = [](const Vec3& v) { return std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]); };
        std::ostringstream message;
        message << "simulate: the time step collapsed in the " << phase << " phase at t = " << status.time << " s (dt " << status.dt
                << " s, first " << first_dt << " s), limited by " << limit.limit << " at particle " << q.id[i] << " at "
                << format_point({q.position[i][0] + input.origin[0], q.position[i][1] + input.origin[1], q.position[i][2] + input.origin[2]})
                << " (its state after the step: speed " << magnitude(q.velocity[i]) << " m/s, acceleration " << magnitude(q.acceleration[i]) << " m/s^2, density "
                << q.density[i] << " kg/m^3, mean stress " << q.stress[i].trace() / 3.0 << " Pa)" << checkpoint_note();
        throw Error(message.str());
      }
      // A NaN or infinity in the soil the solver reports itself (NonFiniteState, above); what
      // is left to catch here is a step that did not advance or an energy that overflowed.
      if (!std::isfinite(status.kinetic_energy) || !(status.dt > 0)) {
        std::ostringstream message;
        message << "simulate: the solution diverged in the " << phase << " phase at step " << status.steps << " (t = " << status.time
                << " s, dt " << status.dt << " s); lower cfl or check the materials" << checkpoint_note();
        throw Error(message.str());
      }
      char detail[160];
      std::snprintf(detail, sizeof detail, "%s t = %.4g s, step %llu, dt %.3g s, %.3g steps/s", phase, status.time,
                    static_cast<unsigned long long>(status.steps), status.dt,
                    static_cast<double>(soil_steps) / std::max(1e-9, stepping_seconds + std::chrono::duration<double>(Clock::now() - began).count()));
      reporter.update(offset + status.time, detail);
      if (std::chrono::duration<double>(Clock::now() - last_checkpoint).count() >= checkpoint_interval) write_checkpoint(solver);
    }
    stepping_seconds += std::chrono::duration<double>(Clock::now() - began).count();
  };
  const bool resumed = resumed_state.has_value();
  const double total_time = relaxation_time + end_time;
  const double resumed_from = resumed_state ? (progress.phase == "run" ? relaxation_time : 0.0) + resumed_state->status.time : 0.0;
  core::ProgressReporter reporter(log, "simulate", "s", total_time);

  // ---- 4. Dynamic relaxation. ---------------------------------------------------------------
  sph::Particles released = particles;
  if (relaxation_time > 0.0 && progress.phase == "relaxation") {
    sph::SolverSettings damped = settings;
    damped.damping = relaxation_damping;
    sph::Solver relaxation(particles, relaxation_models, walls, damped);
    if (terrain) relaxation.attach_terrain(&*terrain, friction);
    if (zones) relaxation.set_friction_zones(*zones);
    if (terrain && terrain_walls_near_flow) relaxation.make_terrain_walls_near_soil(*terrain_wall_lattice);
    relaxation.set_domain(domain);
    if (resumed_state) relaxation.restore(std::move(*resumed_state));
    resumed_state.reset();
    advance(relaxation, relaxation_time, reporter, 0.0, "relaxation");
    const auto& status = relaxation.status();
    progress.relaxation = displacement_figures(relaxation.particles(), start_position);
    progress.relaxation.update({{"time_s", relaxation_time}, {"damping_per_s", relaxation_damping}, {"steps", status.steps},
                                {"final_kinetic_energy_J", status.kinetic_energy}, {"final_max_speed_m_s", status.max_speed},
                                {"wall_corrections", status.wall_corrections}});
    log.info("simulate: relaxation over " + std::to_string(relaxation_time) + " s moved particles by up to " +
             std::to_string(progress.relaxation["max_m"].get<double>()) + " m (mean " +
             std::to_string(progress.relaxation["mean_m"].get<double>()) + " m)");
    released = relaxation.particles();
  }
  if (progress.phase == "relaxation") {
    for (std::size_t i = 0; i < released.size(); ++i) released.velocity[i] = released.acceleration[i] = {0, 0, 0};
    progress.phase = "run";
    progress.next_snapshot = 0;
  }

  // ---- 5. The run. ----------------------------------------------------------------------------
  sph::Solver solver(released, models, walls, settings);
  if (terrain) solver.attach_terrain(&*terrain, friction);
  if (zones) solver.set_friction_zones(*zones);
  if (terrain && terrain_walls_near_flow) solver.make_terrain_walls_near_soil(*terrain_wall_lattice);
  solver.set_domain(domain);
  if (resumed_state) solver.restore(std::move(*resumed_state));
  const auto write_snapshot = [&](std::size_t k) {
    // No state with a NaN gets here: the solver stops at the step that makes one.
    with_checkpoint_note([&] {
      write_atomically(work / snapshot_name(k), [&](const fs::path& path) {
        io::write_solver_particles_vtu(path, solver.particles(), input.origin, solver.status().time, start_position, false,
                                       derived_fields(solver.particles(), models));
      });
    });
  };
  while (progress.next_snapshot < snapshot_times.size()) {
    advance(solver, snapshot_times[progress.next_snapshot], reporter, relaxation_time, "run");
    write_snapshot(progress.next_snapshot);
    ++progress.next_snapshot;
  }
  const auto& status = solver.status();
  {
    char detail[96];
    std::snprintf(detail, sizeof detail, "step %llu, %.3g steps/s", static_cast<unsigned long long>(status.steps),
                  static_cast<double>(soil_steps) / std::max(1e-9, stepping_seconds));
    reporter.finish(total_time, detail);
  }

  // ---- 6. Outputs, staged then renamed. ----------------------------------------------------
  // The work folder keeps its snapshots until everything is published (they are linked into
  // the staged names, not moved): a run killed while publishing resumes at this step and
  // publishes again, where a moved snapshot had been lost to the dead process's staged name.
  const auto stage_from_work = [&](const std::string& name) {
    const fs::path staged = folder.stage(name);
    fs::remove(staged, code);
    fs::create_hard_link(work / name, staged, code);
    if (code) fs::copy_file(work / name, staged, fs::copy_options::overwrite_existing, code);
    if (code) throw Error("simulate: cannot publish " + (work / name).string() + " (" + code.message() + ")");
  };
  std::vector<io::CollectionEntry> collection;
  for (std::size_t k = 0; k < snapshot_times.size(); ++k) {
    const std::string name = snapshot_name(k);
    stage_from_work(name);
    collection.push_back({snapshot_times[k], name});
  }
  io::write_pvd(folder.stage("snapshots.pvd"), collection);
  if (progress.energy.empty() || progress.energy.back()[0].get<double>() < status.time)
    progress.energy.push_back({status.time, status.kinetic_energy, status.max_speed});
  json peak_energy = {{"kinetic_energy_J", 0.0}, {"time_s", 0.0}}, peak_speed = {{"speed_m_s", 0.0}, {"time_s", 0.0}};
  {
    std::string csv = "time_s,kinetic_energy_J,max_speed_m_s\n";
    char row[96];
    for (const auto& sample : progress.energy) {
      const double t = sample[0], e = sample[1], v = sample[2];
      std::snprintf(row, sizeof row, "%.9g,%.9g,%.9g\n", t, e, v);
      csv += row;
      if (e > peak_energy["kinetic_energy_J"].get<double>()) peak_energy = {{"kinetic_energy_J", e}, {"time_s", t}};
      if (v > peak_speed["speed_m_s"].get<double>()) peak_speed = {{"speed_m_s", v}, {"time_s", t}};
    }
    core::write_file(folder.stage("energy.csv"), csv, "simulate: energy table");
  }
  io::write_solver_particles_vtu(folder.stage("walls.vtu"), solver.particles(), input.origin, status.time, {}, true);
  const ParticleSet final_particles = final_particle_set(solver.particles(), input);
  io::write_particles_hdf5(folder.stage("final_particles.h5"), final_particles, version_line());

  double final_mass = 0.0, com_start[3] = {0, 0, 0}, com_end[3] = {0, 0, 0};
  Vec3 lower = {INFINITY, INFINITY, INFINITY}, upper = {-INFINITY, -INFINITY, -INFINITY};
  std::size_t outside = 0;
  for (std::size_t n = 0; n < final_particles.size(); ++n) {
    const double m = final_particles.mass[n];
    final_mass += m;
    bool inside = true;
    for (int d = 0; d < 3; ++d) {
      com_start[d] += m * start_position[n][d];
      com_end[d] += m * final_particles.position[n][d];
      lower[d] = std::min(lower[d], final_particles.position[n][d]);
      upper[d] = std::max(upper[d], final_particles.position[n][d]);
      inside = inside && final_particles.position[n][d] >= domain.min[d] && final_particles.position[n][d] <= domain.max[d];
    }
    outside += !inside;
  }
  for (int d = 0; d < 3; ++d) {
    com_start[d] /= final_mass;
    com_end[d] /= final_mass;
  }
  if (outside > 0)
    log.warning("simulate: " + std::to_string(outside) + " particles ended outside the domain, where no wall particles support them");
  const auto& timings = status.timings;
  const double timed = timings.neighbour_search + timings.deformation + timings.constitutive + timings.walls + timings.momentum +
                       timings.integration;
  const auto share = [&](double seconds) { return timed > 0 ? seconds / timed : 0.0; };
  // Who ends on the density floor, by material: a share of a few percent marks a run whose
  // thinning rims the floor shaped (docs/sph.md, "Density bounds").
  const std::vector<std::size_t> at_floor = solver.particles_at_density_floor();
  std::size_t at_floor_total = 0;
  json material_list = json::array();
  for (std::size_t k = 0; k < materials.size(); ++k) {
    at_floor_total += at_floor[k];
    material_list.push_back({{"id", materials[k].id}, {"model", materials[k].model_name}, {"parameters", materials[k].parameters},
                             {"particles", material_counts[k]},
                             {"density_floor_ratio",
                              std::isnan(materials[k].density_floor_ratio) ? settings.density_floor_ratio : materials[k].density_floor_ratio},
                             {"density_floor_kg_m3", solver.density_floor(k)},
                             {"particles_at_density_floor_at_end", at_floor[k]}});
  }
  const double soil_particle_steps = static_cast<double>(status.steps) * static_cast<double>(soil_count);

  json summary = core::summary_header("simulate", context);
  summary.update({
      {"inputs", {{"particles", {{"path", particles_path}, {"particles", soil_count}, {"dx_m", dx}}}, {"terrain", terrain_inputs},
                  {"friction_zones", zone_inputs}}},
      {"parameters", config},
      {"scene",
       {{"materials", material_list},
        {"walls", config.value("walls", json::array())},
        {"wall_particles", plane_wall_count + (terrain_walls_near_flow ? status.peak_terrain_wall_particles : terrain_wall_count)},
        {"terrain_walls", config.at("terrain_walls")},
        {"terrain_wall_particles", terrain_walls_near_flow ? status.peak_terrain_wall_particles : terrain_wall_count},
        {"basal_friction",
         terrain ? json{{"static_deg", units::rad_to_deg(friction.static_angle_rad)},
                        {"weakened_deg", units::rad_to_deg(friction.weakened_angle_rad)},
                        {"weakening_speed_m_s", weakening ? json(friction.weakening_speed) : json(nullptr)}}
                 : json(nullptr)},
        {"wall_layers", layers},
        {"smoothing_length_m", settings.smoothing_length},
        {"threads", threads}}},
      {"relaxation", relaxation_time > 0.0 ? progress.relaxation : json(nullptr)},
      {"figures",
       {{"time_s", status.time},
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
        {"final_kinetic_energy_J", status.kinetic_energy},
        {"final_max_speed_m_s", status.max_speed},
        {"mass_kg", {{"start", total_mass}, {"end", final_mass}}},
        {"centre_of_mass_m", {{"start", {com_start[0], com_start[1], com_start[2]}}, {"end", {com_end[0], com_end[1], com_end[2]}}}},
        {"bounds_m", {{"min", {lower[0], lower[1], lower[2]}}, {"max", {upper[0], upper[1], upper[2]}}}},
        {"displacement", displacement_figures(solver.particles(), start_position)},
        {"particles_outside_domain", outside}}},
      {"speed",
       {{"stepping_s", stepping_seconds},
        {"particle_steps_per_s", stepping_seconds > 0 ? static_cast<double>(soil_steps) * soil_count / stepping_seconds : 0.0},
        {"share",
         {{"neighbour_search", share(timings.neighbour_search)},
          {"deformation", share(timings.deformation)},
          {"constitutive", share(timings.constitutive)},
          {"walls", share(timings.walls)},
          {"momentum", share(timings.momentum)},
          {"integration", share(timings.integration)}}}}},
      {"resumed_from_s", resumed ? json(resumed_from) : json(nullptr)},
      {"snapshots", snapshot_times.size()}});
  log.info("simulate: t = " + std::to_string(status.time) + " s after " + std::to_string(status.steps) + " steps; kinetic energy " +
           std::to_string(status.kinetic_energy) + " J, " + std::to_string(status.wall_corrections) + " wall corrections");
  log.detach_file();
  stage_from_work("simulate.log");
  core::finish_stage(folder, summary, log, "simulate", start);
  fs::remove_all(work, code);
  return summary;
}

}  // namespace

void register_stages(core::StageRegistry& registry) { registry.add(std::make_unique<SimulateStage>()); }

}  // namespace runout::simulate
