#pragma once
/// \file
/// simulate's configuration as a typed whole: the options, the materials with their models, the
/// walls, the basal friction and every bound the configuration alone fixes. What `pipeline
/// validate` and `--dry-run` check; no input file is read here.

#include <cstdint>
#include <filesystem>
#include <limits>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "runout/core/typed_options.hpp"
#include "runout/material/material_table.hpp"
#include "runout/sph/solver.hpp"

namespace runout::simulate {

constexpr double kLargestDomainCoordinate = 1e6;  ///< [m] from the local origin
constexpr double kMostSnapshots = 1e5;
constexpr double kMostSteps = 1e9;                 ///< a run of more steps cannot finish on any machine runout targets
constexpr double kBytesPerParticle = 1300.0;       ///< measured 1235 B a particle with its lists and the last good copy (docs/benchmarks.md)

/// A friction zone as the options give it, checked at planning: the vector file of its
/// polygons (read when the stage runs) and its law.
struct FrictionZoneSpec {
  std::string polygons;
  sph::BasalFriction law;
};

/// A basal friction law as the options give it (checked whole by friction_law).
struct FrictionOptions {
  double static_deg = 30.0;               ///< delta_s [deg]
  std::optional<double> weakened_deg;     ///< delta_w [deg]; none: no weakening
  std::optional<double> weakening_speed;  ///< U_w [m/s]; given exactly with weakening
};

/// What the configuration alone fixes, checked as a whole before any input is read: every
/// option is bound to its field here (scene_options), so nothing reads the configuration again.
struct SceneSettings {
  std::filesystem::path output;
  bool vtk_world = false;  ///< vtk_frame: snapshots in world coordinates (io::VtkFrame::world)
  std::string particles_path;
  /// The material table given here, for particles that carry none (made without the fill
  /// stage); a fill's particles carry theirs (material_table.hpp).
  std::optional<std::vector<material::MaterialEntry>> materials;
  std::vector<sph::PlaneWall> walls;
  std::optional<std::string> terrain_path;
  FrictionOptions basal_friction;  ///< as given
  sph::BasalFriction friction;     ///< the law basal_friction gives
  bool weakening = false;
  std::vector<FrictionZoneSpec> friction_zones;  ///< the option's list, checked at planning; empty: none
  std::optional<sph::Vec3> domain_min, domain_max;  ///< as given: both or neither
  std::optional<sph::Box3> domain;                  ///< none: the terrain's extent
  double end_time = 0;
  /// end_at_rest: the run ends before end_time once the flow is at rest, its kinetic energy at
  /// most `energy_share` of its peak and its largest speed at most `speed` [m/s], both held for
  /// `hold` [s] of simulated time (as AvaFrame's com1DFA stops below a share of the peak energy).
  struct RestCriterion {
    bool enabled = false;
    double energy_share = 0, speed = 0, hold = 0;
  } rest;
  double snapshot_interval = 0;  ///< [s] of simulated time; 0 until given: end_time / 40
  double relaxation_time = 0;
  std::optional<double> relaxation_damping;  ///< [1/s]; none: critical for the column's fundamental mode
  double checkpoint_interval = 0;            ///< [s] of wall-clock time
  bool resume = true;
  /// The solver's settings but those dx and the materials fix (spacing, smoothing length,
  /// viscosity, per-material floors).
  sph::SolverSettings solver;
  double smoothing_ratio = 0;      ///< h / dx
  std::optional<int> wall_layers;  ///< none: ceil(2 h / dx)
  double position_perturbation = 0;
  std::uint64_t perturbation_seed = 1;
  bool terrain_walls_near_flow = true;
};

/// simulate's options, each bound to its field of SceneSettings.
const core::TypedOptions<SceneSettings>& scene_options();

/// Reads the options (checked against scene_options(), defaults filled in) into the scene's
/// settings, making every check across options. \throws ConfigError naming `where` and the key.
SceneSettings scene_settings(const nlohmann::json& config, const std::string& where, const std::string& source);

/// A number for a message, to four significant digits.
std::string format_number(double value);
/// "(x, y, z)" to six significant digits.
std::string format_point(const sph::Vec3& x);
/// The basal friction law `given` names: the weakened angle at most the static one, the speed
/// given exactly with weakening. \throws ConfigError "AT/key: ...".
sph::BasalFriction friction_law(const FrictionOptions& given, const std::string& at);

}  // namespace runout::simulate
