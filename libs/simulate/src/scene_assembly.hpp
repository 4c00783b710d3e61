#pragma once
/// \file
/// simulate's scene assembled from its settings and its inputs: the particle file and the
/// terrain read and checked against each other, the soil and wall particles made, the solver's
/// settings and the models of the relaxation.

#include <cstdint>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "runout/core/log.hpp"
#include "runout/core/particle_set.hpp"
#include "runout/sph/solver.hpp"
#include "runout/sph/wall_particles.hpp"
#include "scene_config.hpp"

namespace runout::simulate {

/// Everything the run loop needs, read, checked and made.
struct Scene {
  Scene() = default;
  Scene(const Scene&) = delete;
  Scene& operator=(const Scene&) = delete;

  ParticleSet input;  ///< the particle file
  std::string in_file;  ///< "particles 'PATH'", for messages
  double dx = 0.0;      ///< the fill's lattice spacing [m]
  sph::Box3 domain;     ///< local frame [m]
  /// The material table the particles run with: the one they carry, or the configuration's.
  std::vector<material::MaterialEntry> materials;
  std::vector<std::uint16_t> material_index;  ///< each input particle's index into the materials
  std::vector<std::size_t> material_counts;
  std::vector<const material::ConstitutiveModel*> models, relaxation_models;
  std::vector<std::unique_ptr<material::ConstitutiveModel>> relaxation_variants;
  std::optional<sph::TerrainSurface> terrain;
  nlohmann::json terrain_inputs = nullptr;
  std::optional<sph::FrictionZones> zones;
  nlohmann::json zone_inputs = nlohmann::json::array();
  sph::SolverSettings settings;
  int layers = 0;  ///< wall particle layers
  sph::Particles particles;  ///< the soil (perturbed if asked), then the walls made up front
  std::vector<sph::Vec3> start_position;  ///< by id, unperturbed
  double total_mass = 0.0;  ///< [kg]
  std::size_t plane_wall_count = 0, terrain_wall_count = 0;
  std::optional<sph::TerrainWallLattice> terrain_wall_lattice;
  double relaxation_damping = 0.0;  ///< [1/s]
};

/// Reads the particles and the terrain of `settings`, checks them against each other and the
/// configuration, and makes the scene. \throws InputDataError / ConfigError naming the file or key.
void assemble_scene(Scene& scene, SceneSettings& settings, core::Log& log, const std::string& where);

}  // namespace runout::simulate
