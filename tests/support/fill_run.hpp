#pragma once
/// \file
/// Runs the fill stage in-process for regression tests and loads what it wrote.

#include <filesystem>
#include <nlohmann/json.hpp>

#include "runout/core/log.hpp"
#include "runout/core/particle_set.hpp"
#include "runout/core/stage.hpp"
#include "runout/fill/fill_stage.hpp"
#include "runout/io/particle_file.hpp"

namespace runout::test {

/// The stage's summary and the particles it wrote.
struct FillRun {
  nlohmann::json summary;
  ParticleSet particles;
};

/// Runs `fill` with `config` (its "output" is set to `output`).
inline FillRun run_fill(nlohmann::json config, const std::filesystem::path& output) {
  core::StageRegistry registry;
  fill::register_stages(registry);
  core::Log log(core::LogLevel::error);
  core::RunContext context{log, 1, "test"};
  config["output"] = output.string();
  FillRun run;
  run.summary = registry.get("fill").run(config, context);
  run.particles = io::read_particles_hdf5(output / "particles.h5");
  return run;
}

}  // namespace runout::test
