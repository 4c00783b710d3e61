#pragma once
/// \file
/// Runs the terrain stage in-process for regression tests and loads what it wrote.

#include <filesystem>
#include <nlohmann/json.hpp>

#include "runout/core/log.hpp"
#include "runout/core/stage.hpp"
#include "runout/core/triangle_mesh.hpp"
#include "runout/io/terrain_file.hpp"
#include "runout/terrain/terrain_stage.hpp"

namespace runout::test {

/// The stage's summary and the terrain it wrote.
struct TerrainRun {
  nlohmann::json summary;
  TriangleMesh mesh;
};

/// Runs `terrain` with `config` (its "output" is set to `output`).
inline TerrainRun run_terrain(nlohmann::json config, const std::filesystem::path& output) {
  core::StageRegistry registry;
  terrain::register_stages(registry);
  core::Log log(core::LogLevel::warning);
  core::RunContext context{log, 1, "test"};
  config["output"] = output.string();
  TerrainRun run;
  run.summary = registry.get("terrain").run(config, context);
  run.mesh = io::read_terrain_hdf5(output / "terrain.h5");
  return run;
}

}  // namespace runout::test
