#pragma once
/// \file
/// `runout simulate`: the fill stage's particles + a JSON scene (materials, walls, solver
/// settings) -> an SPH run with progress, VTK snapshots, checkpoints that a killed run resumes
/// from, the final particles and simulate.json (docs/stages/simulate.md).

#include "runout/core/stage.hpp"

namespace runout::simulate {

/// Registers the simulate library's stages ("simulate") with `registry`.
void register_stages(core::StageRegistry& registry);

/// The OpenMP the solver was built with, for `--info`: whether `--threads` can spread a run
/// over cores, the specification's date (_OPENMP, e.g. 201511 for 4.5) and the threads a run
/// takes by default.
struct OpenMpInfo {
  bool enabled = false;
  int specification = 0;
  int default_threads = 1;
};
OpenMpInfo openmp_info();

}  // namespace runout::simulate
