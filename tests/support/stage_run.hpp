#pragma once
/// \file
/// Runs a stage in-process for regression tests and loads what it wrote.

#include <filesystem>
#include <nlohmann/json.hpp>

#include "runout/core/log.hpp"
#include "runout/core/particle_set.hpp"
#include "runout/core/stage.hpp"
#include "runout/core/triangle_mesh.hpp"
#include "runout/fill/fill_stage.hpp"
#include "runout/io/particle_file.hpp"
#include "runout/io/terrain_file.hpp"
#include "runout/terrain/terrain_stage.hpp"

namespace runout::test {

/// Runs stage `name` with `config` ("output" set to `output`) and returns its summary.
inline nlohmann::json run_stage(const std::string& name, nlohmann::json config, const std::filesystem::path& output) {
  core::StageRegistry registry;
  terrain::register_stages(registry);
  fill::register_stages(registry);
  core::Log log(core::LogLevel::error);
  core::RunContext context{log, 1, "test"};
  config["output"] = output.string();
  return registry.get(name).run(config, context);
}

/// The terrain stage's summary and the terrain it wrote.
struct TerrainRun {
  nlohmann::json summary;
  TriangleMesh mesh;
};

inline TerrainRun run_terrain(nlohmann::json config, const std::filesystem::path& output) {
  TerrainRun run{run_stage("terrain", std::move(config), output), {}};
  run.mesh = io::read_terrain_hdf5(output / "terrain.h5");
  return run;
}

/// The fill stage's summary and the particles it wrote.
struct FillRun {
  nlohmann::json summary;
  ParticleSet particles;
};

/// The material table of the paper's landfill with Table 1's values (the dilatancy model's
/// defaults): m0 0.57, rho_s 2650 and rho_w 1000 kg/m^3 (rho0 = 1940.5 kg/m^3), phi 30 deg.
inline nlohmann::json table1_materials() { return nlohmann::json::array({{{"id", 0}, {"model", "liang2017_dilatancy"}}}); }

/// Runs the fill stage; a configuration without materials gets table1_materials().
inline FillRun run_fill(nlohmann::json config, const std::filesystem::path& output) {
  if (!config.contains("materials")) config["materials"] = table1_materials();
  FillRun run{run_stage("fill", std::move(config), output), {}};
  run.particles = io::read_particles_hdf5(output / "particles.h5");
  return run;
}

}  // namespace runout::test
