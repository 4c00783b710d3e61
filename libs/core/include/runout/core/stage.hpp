#pragma once
/// \file
/// The stage interface and registry. Each stage (site, terrain, fill, simulate, post) declares
/// its options, plans (parses and checks the whole configuration) and only then executes; the
/// CLI and the pipeline runner find stages by name here.

#include <chrono>
#include <functional>
#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "runout/core/log.hpp"
#include "runout/core/options.hpp"
#include "runout/core/output_folder.hpp"

namespace runout::core {

/// What a running stage may use besides its configuration (no global state).
struct RunContext {
  Log& log;
  int threads = 0;              ///< OpenMP threads the stage may use; 0 = OpenMP's default (all cores)
  std::string config_source;    ///< where the configuration came from, for messages
  /// Write into an output folder that holds files runout did not write (never touching them).
  bool share_folder = false;
  /// Discard an interrupted run's work left in the output folder (a checkpoint) instead of
  /// resuming it: a pipeline's --force, or a stage whose options changed since.
  bool start_over = false;
};

/// A stage's configuration parsed into its typed form and checked as a whole (every key, every
/// option that needs or excludes another, the models it names created), ready to be carried out.
/// Stage::plan() makes one without reading any input file; execute() then does the work.
class StagePlan {
 public:
  virtual ~StagePlan() = default;
  /// The folder the stage publishes into (its `output` option).
  virtual std::filesystem::path output_folder() const = 0;
  /// Reads and checks every input (an InputDataError before any output is written), does the
  /// work and stages every output file in `folder`. Returns the summary's own fields (inputs,
  /// parameters, figures, ...): Stage::run adds the header, the file list and the time.
  virtual nlohmann::json execute(RunContext& context, OutputFolder& folder) = 0;
  /// Runs after the stage has published (simulate removes its work folder here).
  virtual void after_publish() {}
};

/// The stage whose outputs a path option of another stage reads, in a pipeline ("{fill}/particles.h5"):
/// its name and type; both empty for a file from outside the pipeline.
struct Producer {
  std::string name, type;
};
using ProducerOf = std::function<Producer(const std::string& option)>;

/// One step of the pipeline. Lifecycle: plan() checks the whole configuration (what `pipeline
/// validate` and `--dry-run` call), run() plans, executes and publishes.
class Stage {
 public:
  virtual ~Stage() = default;
  /// Registry key and subcommand name, e.g. "terrain".
  virtual std::string name() const = 0;
  /// One line for `--help` and `--info`.
  virtual std::string description() const = 0;
  /// The declared options.
  virtual const OptionSet& options() const = 0;
  /// Parses a raw configuration into the stage's plan, as far as it can be checked without
  /// reading any input file. Pure: reads no file, writes none.
  /// 	hrows ConfigError naming `source` and the key.
  virtual std::unique_ptr<StagePlan> plan(const nlohmann::json& config, const std::string& source) const = 0;
  /// The rules a stage has about the stages it reads from, checked by a pipeline before
  /// anything runs (simulate: particles made by fill carry their material table, so no second
  /// one). \throws ConfigError naming `where` and the key. Default: none.
  virtual void check_producers(const nlohmann::json& options, const ProducerOf& producer_of, const std::string& where) const {
    (void)options, (void)producer_of, (void)where;
  }
  /// Plans, executes and publishes: the timer, the summary header, `<name>.json` and the
  /// atomic publication are the same for every stage. Returns the summary.
  /// 	hrows ConfigError / InputDataError on bad input (before any output exists), Error on a
  /// runtime failure.
  nlohmann::json run(const nlohmann::json& config, RunContext& context) const;
  /// What run() does once planned: executes `plan`, made by plan() from `config` (a pipeline
  /// runs the plan its validation made), and publishes.
  nlohmann::json run_plan(StagePlan& plan, const nlohmann::json& config, RunContext& context) const;
};

/// The files and folders a stage's configuration names to read (the values of its path options
/// but `output`): its publication never replaces or removes them.
std::vector<std::filesystem::path> input_paths(const OptionSet& options, const nlohmann::json& config);

/// The stage whose plan is a `TPlan`, made from the configuration checked against `options`
/// (defaults filled in) and its source: `TPlan(const nlohmann::json&, const std::string&)`.
template <typename TPlan>
class PlannedStage final : public Stage {
 public:
  using ProducerCheck = std::function<void(const nlohmann::json&, const ProducerOf&, const std::string&)>;
  PlannedStage(std::string name, std::string description, OptionSet options, ProducerCheck check_producers = {})
      : name_(std::move(name)), description_(std::move(description)), options_(std::move(options)), check_producers_(std::move(check_producers)) {}
  std::string name() const override { return name_; }
  std::string description() const override { return description_; }
  const OptionSet& options() const override { return options_; }
  std::unique_ptr<StagePlan> plan(const nlohmann::json& config, const std::string& source) const override {
    return std::make_unique<TPlan>(options_.validate(config, source), source);
  }
  void check_producers(const nlohmann::json& options, const ProducerOf& producer_of, const std::string& where) const override {
    if (check_producers_) check_producers_(options, producer_of, where);
  }

 private:
  std::string name_, description_;
  OptionSet options_;
  ProducerCheck check_producers_;
};

/// Stages by name.
class StageRegistry {
 public:
  /// \throws std::logic_error if a stage of that name is already registered.
  void add(std::unique_ptr<Stage> stage);
  /// The stage called `name`. \throws ConfigError "not recognized", listing the known names.
  const Stage& get(std::string_view name) const;
  /// Registered stages in registration order.
  std::vector<const Stage*> stages() const;

 private:
  std::vector<std::unique_ptr<Stage>> stages_;
};

}  // namespace runout::core
