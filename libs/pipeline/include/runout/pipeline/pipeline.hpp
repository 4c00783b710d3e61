#pragma once
/// \file
/// Pipelines: a JSON file that chains stages of the registry (site -> terrain -> fill ->
/// simulate -> post, and sweeps over any of them), each with its options. The whole file is
/// validated before anything runs; a run folder holds the effective pipeline, a log, every
/// stage's outputs and summary, and a report. A stage whose options and inputs did not change
/// since its last successful run is reused, so a killed run resumes where it stopped
/// (docs/pipelines.md).

#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "runout/core/stage.hpp"

namespace runout::pipeline {

/// Registers every stage a pipeline can chain (site, terrain, fill, simulate, post) with
/// `registry`, in that order (the order `--info` lists them in).
void register_all_stages(core::StageRegistry& registry);

/// The processes one pipeline run is spread over: MPI ranks under `mpirun` (the app provides
/// them; the library needs no MPI). Every process reads the same pipeline and shares the run
/// folder's file system.
class ProcessGroup {
 public:
  virtual ~ProcessGroup() = default;
  virtual int rank() const = 0;
  virtual int size() const = 0;
  /// True if every process passes `mine` = true. Collective: every process calls it at the
  /// same point, so it is also where they wait for each other.
  virtual bool all_succeeded(bool mine) const = 0;
};

/// How to run a pipeline file.
struct PipelineRequest {
  std::filesystem::path file;
  std::vector<std::string> overrides;  ///< "stage.key=value", key a dotted path (materials.0.parameters.m0)
  std::filesystem::path output;        ///< run folder; empty: the file's "output"
  int threads = 0;
  bool force = false;                  ///< run every stage, even those unchanged since their last run
  /// The processes to spread an ensemble's members over; nullptr: this one alone. Rank 0 runs
  /// every other step and gathers; the result does not depend on their number.
  const ProcessGroup* processes = nullptr;
};

/// The pipeline after includes, overrides and checks: what would run.
struct ValidatedPipeline {
  nlohmann::json effective;        ///< the pipeline with includes resolved and overrides applied
  std::filesystem::path run_folder;
  std::size_t stage_count = 0;
  std::size_t sweep_cases = 0;
};

/// Reads, resolves and checks the whole pipeline: its structure (unknown keys and wrong types
/// are errors with their JSON path), each stage's options against the stage's declared ones,
/// references to earlier stages, and every input file that is not an earlier stage's output.
/// \throws ConfigError naming the file and the JSON path; InputDataError for a missing input.
ValidatedPipeline validate_pipeline(const PipelineRequest& request, const core::StageRegistry& registry);

/// Validates, then runs every stage (reusing unchanged ones) and writes the report.
/// Returns the run's summary (pipeline.json's "run" part).
nlohmann::json run_pipeline(const PipelineRequest& request, const core::StageRegistry& registry, core::Log& log);

}  // namespace runout::pipeline
