// runout: the command-line driver. Parses the command line into a stage configuration,
// runs the stage, and turns exceptions into exit codes: 0 success, 1 runtime failure,
// 2 usage or input error. Only this file catches.

#include <sys/prctl.h>
#include <unistd.h>

#include <algorithm>
#include <csignal>
#include <cstdlib>
#include <filesystem>
#include <CLI/CLI.hpp>
#include <functional>
#include <iostream>
#include <map>
#include <memory>
#include <optional>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>
#include <vector>

#include "runout/core/error.hpp"
#include "runout/core/interrupt.hpp"
#include "runout/core/json_file.hpp"
#include "runout/core/log.hpp"
#include "runout/core/stage.hpp"
#include "runout/core/version.hpp"
#include "runout/io/raster.hpp"
#include "runout/pipeline/pipeline.hpp"
#include "runout/pipeline/starter.hpp"
#include "runout/simulate/simulate_stage.hpp"
#include "runout/terrain/terrain_stage.hpp"
#include "process_group.hpp"

namespace {

constexpr int kExitSuccess = 0;
constexpr int kExitFailure = 1;
constexpr int kExitUsage = 2;

/// "tolerance_m" -> "tolerance-m": flags use dashes, JSON keys underscores.
/// Levenshtein's edit distance between two flags (insertions, deletions, substitutions).
std::size_t edit_distance(const std::string& a, const std::string& b) {
  std::vector<std::size_t> row(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    std::size_t diagonal = row[0];
    row[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const std::size_t above = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diagonal + (a[i - 1] == b[j - 1] ? 0 : 1)});
      diagonal = above;
    }
  }
  return row[b.size()];
}

/// The first argument after the subcommand `app` that is not one of its flags, and its closest
/// flag (by edit distance, if within a third of its length), for "unknown option ... did you mean".
std::string unknown_flag_message(CLI::App& app, int argc, char** argv) {
  for (int k = 1; k < argc; ++k) {
    std::string token = argv[k];
    if (token.rfind("--", 0) != 0) continue;
    token = token.substr(0, token.find('='));
    if (app.get_option_no_throw(token) != nullptr) continue;
    std::string closest;
    std::size_t best = std::string::npos;
    for (const CLI::Option* option : app.get_options())
      for (const std::string& name : option->get_lnames())
        if (const std::size_t d = edit_distance(token.substr(2), name); d < best) {
          best = d;
          closest = "--" + name;
        }
    std::string message = "runout " + app.get_name() + ": unknown option " + token;
    if (best <= std::max<std::size_t>(2, token.size() / 3)) message += " (did you mean " + closest + "?)";
    return message + "; `runout " + app.get_name() + " --help` lists the options";
  }
  return {};
}

/// The value a flag takes, for --help: FLOAT, INT, BOOL, PATH, JSON, a string's choices, TEXT.
std::string type_label(const runout::core::OptionSpec& spec) {
  using runout::core::OptionType;
  switch (spec.type) {
    case OptionType::number: return "FLOAT";
    case OptionType::integer: return "INT";
    case OptionType::boolean: return "BOOL";
    case OptionType::path: return "PATH";
    case OptionType::array:
    case OptionType::object: return "JSON";
    case OptionType::string: break;
  }
  if (spec.choices.empty()) return "TEXT";
  std::string choices;
  for (const auto& choice : spec.choices) choices += (choices.empty() ? "" : "|") + choice;
  return "{" + choices + "}";
}

std::string flag_name(const std::string& key) {
  std::string flag = key;
  for (char& c : flag)
    if (c == '_') c = '-';
  return flag;
}

std::string defaults_text(const runout::core::OptionSpec& spec) {
  std::string text = spec.description;
  if (!spec.default_value.is_null()) text += " [default: " + spec.default_value.dump() + "]";
  if (spec.required) text += " (required)";
  return text;
}

/// The most threads --threads takes: four per core of this machine. More only slow a run down
/// (2000 on 2 cores ran 100 times slower) and are surely a typing slip.
int max_threads() { return 4 * static_cast<int>(std::max(1u, std::thread::hardware_concurrency())); }

/// CLI11's check of --threads, with its bounds in plain numbers.
std::string thread_count_check(const std::string& text) {
  std::size_t used = 0;
  long value = -1;
  try {
    value = std::stol(text, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used != text.size() || value < 0 || value > max_threads())
    return "must be a whole number from 0 (all cores) to " + std::to_string(max_threads()) + " (4 per core here), got '" + text + "'";
  return "";
}

/// Everything one subcommand collects from the command line.
struct StageCommand {
  const runout::core::Stage* stage = nullptr;
  CLI::App* app = nullptr;
  std::string config_file;
  std::vector<std::string> set_overrides;
  std::map<std::string, std::string> flag_values;  ///< option key -> text
  bool print_schema = false;
  bool dry_run = false;
};

/// libgomp's spin before a waiting thread sleeps, as runout sets it (bound_openmp_spinning).
constexpr const char* kSpinCount = "1000";

/// OpenMP's threads wait for each other at every barrier of a step by spinning, by default for
/// some 300,000 turns (libgomp) before they sleep. On cores another program shares (a second run,
/// an ensemble's members, a workstation's other work), a waiting thread spins on the core the
/// thread it waits for needs: two 2-thread runs of the demo's scene on 2 cores took 77 s at once
/// where one after the other took 13 s. A spin of 1,000 turns cost nothing measurable on idle
/// cores (6.47 s against 6.44 s) and brought the shared case to 12.9 s (docs/benchmarks.md).
/// libgomp reads the setting when it loads, before main, so runout sets it and runs itself again,
/// once, unless the user chose a wait policy (GOMP_SPINCOUNT or OMP_WAIT_POLICY). If it cannot
/// run itself again, it goes on with libgomp's default.
void bound_openmp_spinning(char** argv) {
  if (std::getenv("GOMP_SPINCOUNT") != nullptr || std::getenv("OMP_WAIT_POLICY") != nullptr) return;
  if (setenv("GOMP_SPINCOUNT", kSpinCount, 1) != 0) return;
  execv("/proc/self/exe", argv);
}

/// The OpenMP wait policy in force, for --info: the user's, or the spin runout set.
nlohmann::json openmp_wait_json() {
  const char* policy = std::getenv("OMP_WAIT_POLICY");
  const char* spin = std::getenv("GOMP_SPINCOUNT");
  return {{"OMP_WAIT_POLICY", policy != nullptr ? nlohmann::json(policy) : nlohmann::json(nullptr)},
          {"GOMP_SPINCOUNT", spin != nullptr ? nlohmann::json(spin) : nlohmann::json(nullptr)}};
}

nlohmann::json info_json(const runout::core::StageRegistry& registry) {
  const runout::simulate::OpenMpInfo openmp = runout::simulate::openmp_info();
  nlohmann::json stages = nlohmann::json::array();
  for (const auto* stage : registry.stages())
    stages.push_back({{"name", stage->name()}, {"description", stage->description()}, {"options", stage->options().json_schema()}});
  return {{"runout", runout::version_line()},
          {"features",
           {{"gdal", runout::io::gdal_release_name()}, {"cgal", runout::terrain::cgal_version()}, {"vtk", RUNOUT_VTK_VERSION},
            {"hdf5", RUNOUT_HDF5_VERSION},
            {"openmp", openmp.enabled},
            {"openmp_specification", openmp.enabled ? nlohmann::json(openmp.specification) : nlohmann::json(nullptr)},
            {"default_threads", openmp.default_threads},
            {"openmp_wait", openmp_wait_json()},
            {"mpi", runout::app::mpi_built()},
            {"gpu", false}}},
          {"stages", stages}};
}

/// Builds the stage configuration: the --config file, then --set overrides, then flags.
nlohmann::json build_config(const StageCommand& command, std::string& source) {
  const auto& options = command.stage->options();
  nlohmann::json config = nlohmann::json::object();
  source = "command line";
  if (!command.config_file.empty()) {
    config = runout::core::read_json_file(command.config_file);
    source = command.config_file;
    if (!config.is_object()) throw runout::ConfigError(command.config_file + ": must hold a JSON object");
    // {"$include": ...} as in pipelines (a material table from data/materials, say).
    config = runout::core::resolve_includes(config, command.config_file);
  }
  for (const auto& assignment : command.set_overrides) {
    const auto equals = assignment.find('=');
    if (equals == std::string::npos || equals == 0)
      throw runout::ConfigError("--set '" + assignment + "': expected key=value");
    const std::string key = assignment.substr(0, equals), value_text = assignment.substr(equals + 1);
    // A dotted key reaches into a structured option, as a pipeline's --set does:
    // materials.0.parameters.density_kg_m3=2600.
    const auto dot = key.find('.');
    const std::string option = key.substr(0, dot);
    const auto* spec = options.find(option);
    if (const std::string* replacement = spec == nullptr ? options.retirement(option) : nullptr)
      throw runout::ConfigError("--set: '" + option + "' is no longer an option of " + command.stage->name() + ": " + *replacement);
    if (spec == nullptr) throw runout::ConfigError("--set: unknown option '" + option + "' for " + command.stage->name());
    if (dot == std::string::npos) {
      config[key] = options.parse_text(*spec, value_text, "--set " + key);
      continue;
    }
    if (!config.contains(option))
      throw runout::ConfigError("--set '" + key + "': " + option + " is not given to reach into (give it whole, in --config or as --set " +
                                option + "=JSON)");
    const std::optional<nlohmann::json> parsed = runout::core::parse_json_text(value_text, "--set '" + key + "'");
    runout::core::json_at_path(config[option], key.substr(dot + 1), "--set '" + key + "'") = parsed ? *parsed : nlohmann::json(value_text);
  }
  for (const auto& [key, text] : command.flag_values) config[key] = options.parse_text(*options.find(key), text, "--" + flag_name(key));
  return config;
}

/// Runs `work` and turns the project's exceptions into one line on stderr and an exit code:
/// 2 for bad configuration or input, 1 for a runtime failure.
int guarded(const std::string& prefix, const std::function<int()>& work) {
  try {
    return work();
  } catch (const runout::Interrupted& e) {
    std::cerr << "runout " << e.what() << '\n';  // "runout simulate: interrupted by SIGINT; the last checkpoint ..."
    return 128 + e.signal_number();  // as a shell reports a program ended by that signal
  } catch (const runout::ConfigError& e) {
    std::cerr << prefix << "error: " << e.what() << '\n';
    return kExitUsage;
  } catch (const runout::InputDataError& e) {
    std::cerr << prefix << "error: " << e.what() << '\n';
    return kExitUsage;
  } catch (const std::exception& e) {
    std::cerr << prefix << "failed: " << e.what() << '\n';
    return kExitFailure;
  }
}

/// One subcommand per registered stage in `app`, its flags from the stage's declared options;
/// parsing fills `commands` (sized to the stages, and kept in place: the flags point into it).
void add_stage_commands(CLI::App& app, const runout::core::StageRegistry& registry, std::vector<StageCommand>& commands) {
  std::size_t index = 0;
  for (const auto* stage : registry.stages()) {
    StageCommand& command = commands[index++];
    command.stage = stage;
    command.app = app.add_subcommand(stage->name(), stage->description());
    command.app->add_option("-c,--config", command.config_file, "JSON file with this stage's options");
    command.app->add_option("--set", command.set_overrides, "Override an option: key=value (repeatable)");
    command.app->add_flag("--schema", command.print_schema, "Print the JSON Schema of the options and exit");
    command.app->add_flag("--dry-run", command.dry_run,
                          "Check the whole configuration (every option and the options that need or exclude each other) and exit; "
                          "reads no input file, writes nothing");
    for (const auto& spec : stage->options().specs()) {
      std::string names = "--" + flag_name(spec.name);
      if (spec.name == "output") names = "-o," + names;
      command.app
          ->add_option_function<std::string>(
              names, [&command, key = spec.name](const std::string& text) { command.flag_values[key] = text; }, defaults_text(spec))
          ->type_name(type_label(spec));
    }
  }
}

/// `runout pipeline run|validate FILE`: stages chained by a JSON file (docs/pipelines.md).
struct PipelineCommands {
  CLI::App *app = nullptr, *run = nullptr, *validate = nullptr;
};

/// Adds the pipeline subcommands to `app`; parsing fills `request` and `output` (the run folder).
PipelineCommands add_pipeline_commands(CLI::App& app, runout::pipeline::PipelineRequest& request, std::string& output) {
  PipelineCommands commands;
  commands.app = app.add_subcommand("pipeline", "Run or validate a pipeline: a JSON file chaining stages (docs/pipelines.md)");
  commands.app->require_subcommand(1);
  commands.run = commands.app->add_subcommand("run", "Validate the whole pipeline, then run it (unchanged stages are reused)");
  commands.validate = commands.app->add_subcommand("validate", "Validate the whole pipeline and print what would run");
  commands.run->add_flag("--force", request.force, "Run every stage, even those unchanged since their last run");
  // Given by the pipeline to the process it starts for one member of an ensemble; not for users.
  commands.run->add_option("--member", request.member_spec, "Run the one ensemble member this file names (the pipeline starts such processes)")
      ->group("");
  commands.run
      ->add_option("--lost-rank-after", request.lost_rank_after_s,
                   "Under mpirun: seconds without a heartbeat after which a rank counts as lost, and the member it ran with it")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  for (CLI::App* sub : {commands.run, commands.validate}) {
    sub->add_option("file", request.file, "Pipeline JSON file")->required();
    sub->add_option("--set", request.overrides, "Override a stage option: stage.key=value, key a dotted path (repeatable)");
    sub->add_option("-o,--output", output, "Run folder; default: the pipeline's \"output\"");
  }
  return commands;
}

/// Readies `request` for an ensemble's members. In a member's own process (--member), ties the
/// process to the pipeline that started it, so that it ends with it (killed or not) rather than
/// run on alone writing into its folders; false if that pipeline has already ended. Else, for
/// `pipeline run`, gives the command line of this program that runs the member's process (the
/// pipeline adds --member; none where the program cannot name itself: members then run in it).
bool ready_for_members(runout::pipeline::PipelineRequest& request, const std::string& log_level, bool running) {
  if (!request.member_spec.empty()) {
    prctl(PR_SET_PDEATHSIG, SIGKILL);
    return getppid() != 1;
  }
  std::error_code code;
  const std::filesystem::path self = std::filesystem::read_symlink("/proc/self/exe", code);
  if (!running || code) return true;
  request.member_command = {self.string(), "--threads", std::to_string(request.threads), "--log-level", log_level};
  if (request.share_folder) request.member_command.push_back("--share-folder");
  request.member_command.insert(request.member_command.end(), {"pipeline", "run", request.file.string()});
  for (const auto& assignment : request.overrides) request.member_command.insert(request.member_command.end(), {"--set", assignment});
  if (!request.output.empty()) request.member_command.insert(request.member_command.end(), {"--output", request.output.string()});
  if (request.force) request.member_command.push_back("--force");
  return true;
}

/// `runout pipeline validate|run`: prints what would run, or runs it (rank 0 alone prints the
/// report's path when the run is spread over MPI ranks).
int run_pipeline_command(runout::pipeline::PipelineRequest& request, const runout::core::StageRegistry& registry,
                         const std::string& log_level, bool validate_only) {
  return guarded("runout pipeline: ", [&] {
    runout::core::Log log(runout::core::parse_log_level(log_level));
    if (validate_only) {
      const auto validated = runout::pipeline::validate_pipeline(request, registry);
      std::cout << "pipeline '" << request.file.string() << "' is valid: " << validated.stage_count << " stages (" << validated.sweep_cases
                << " sweep cases) into " << validated.run_folder.string() << '\n';
      // What a run would do now: each stage and case, run or reused.
      for (const auto& entry : validated.would_run)
        std::cout << "  " << entry.at("label").get<std::string>() << " (" << entry.at("stage").get<std::string>()
                  << "): " << entry.at("status").get<std::string>() << '\n';
      return kExitSuccess;
    }
    const auto run = runout::pipeline::run_pipeline(request, registry, log);
    if (run.contains("report")) std::cout << "pipeline done: report " << run.at("report").get<std::string>() << '\n';
    return kExitSuccess;
  });
}

/// Parses the command line into `app`; the exit code when parsing ends the program (help,
/// version, a usage error: an unknown stage flag is named with its closest known one).
std::optional<int> parse_command_line(CLI::App& app, const std::vector<StageCommand>& commands, int argc, char** argv) {
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ExtrasError& e) {
    for (const auto& command : commands)
      if (command.app->parsed())
        if (const std::string message = unknown_flag_message(*command.app, argc, argv); !message.empty()) {
          std::cerr << message << '\n';
          return kExitUsage;
        }
    std::cerr << "runout: " << e.what() << " (a subcommand not recognized? known: ";
    for (std::size_t i = 0; i < commands.size(); ++i) std::cerr << (i ? ", " : "") << commands[i].stage->name();
    std::cerr << ")\n";
    return kExitUsage;
  } catch (const CLI::ParseError& e) {
    std::cerr << "runout: " << e.what() << '\n';
    return kExitUsage;
  }
  return std::nullopt;
}

/// `runout init FOLDER`: the starter pipeline and its README (pipeline/starter.hpp).
int run_init_command(const std::string& folder) {
  return guarded("runout init: ", [&] {
    runout::pipeline::write_starter(folder);
    std::cout << "runout init: wrote " << (std::filesystem::path(folder) / "pipeline.json").string() << " and README.md; "
              << "put your DEM and release there and follow README.md\n";
    return kExitSuccess;
  });
}

}  // namespace

int main(int argc, char** argv) {
  bound_openmp_spinning(argv);
  // Under mpirun, every rank runs this program; MPI is initialised before the command line is
  // read (MPI_Init may take its own arguments out of it) and finalised when main returns.
  const std::unique_ptr<runout::app::MpiProcesses> mpi = runout::app::MpiProcesses::start_if_launched(argc, argv);
  // SIGINT / SIGTERM end a run at its next step with a line saying what was kept.
  runout::core::install_interrupt_handlers();
  runout::core::StageRegistry registry;
  runout::pipeline::register_all_stages(registry);
  runout::io::initialise_gdal();

  CLI::App app{"runout: fluidized-landslide runout simulation over real terrain (SPH, Liang et al. 2017)", "runout"};
  app.set_version_flag("--version", runout::version_line());
  bool print_info = false;
  std::string log_level = "info";
  int threads = 0;
  app.add_flag("--info", print_info, "Print compiled-in features and registered stages as JSON");
  app.add_option("-v,--log-level", log_level, "debug, info, warning, error or quiet")->capture_default_str();
  bool share_folder = false;
  app.add_option("--threads", threads, "Threads a stage may use; 0 = all cores (or OMP_NUM_THREADS)")
      ->check(CLI::Validator(thread_count_check, "0.." + std::to_string(max_threads())))
      ->capture_default_str();
  app.add_flag("--share-folder", share_folder,
               "Write into output folders that hold files runout did not write (they are never removed or replaced)");

  std::vector<StageCommand> commands(registry.stages().size());
  add_stage_commands(app, registry, commands);

  runout::pipeline::PipelineRequest pipeline_request;
  std::string pipeline_output;
  const PipelineCommands pipeline = add_pipeline_commands(app, pipeline_request, pipeline_output);
  CLI::App *pipeline_app = pipeline.app, *pipeline_run = pipeline.run, *pipeline_validate = pipeline.validate;
  std::string init_folder;
  CLI::App* init = app.add_subcommand("init", "Write a pipeline to start an event from (a DEM and a release polygon with a depth) into a folder");
  init->add_option("folder", init_folder, "Folder for pipeline.json and README.md (created if missing)")->required();

  if (const std::optional<int> ended = parse_command_line(app, commands, argc, argv)) return *ended;

  if (print_info) {
    std::cout << info_json(registry).dump(2) << '\n';
    return kExitSuccess;
  }
  const bool spread = mpi && mpi->size() > 1;
  if (spread && !pipeline_run->parsed()) {
    if (mpi->rank() == 0) std::cerr << "runout: under mpirun with more than one rank only `pipeline run` runs (its ensembles spread over the ranks)\n";
    return kExitUsage;
  }
  if (init->parsed()) return run_init_command(init_folder);
  if (pipeline_app->parsed()) {
    pipeline_request.output = pipeline_output;
    pipeline_request.threads = threads;
    pipeline_request.share_folder = share_folder;
    pipeline_request.processes = mpi.get();
    if (!ready_for_members(pipeline_request, log_level, pipeline_run->parsed())) return kExitFailure;
    const int code = run_pipeline_command(pipeline_request, registry, log_level, pipeline_validate->parsed());
    // A rank that fails takes the others down with it, rather than leave them to find out from
    // its heartbeat (docs/pipelines.md, "On MPI").
    if (code != kExitSuccess && spread) mpi->abort(code);
    return code;
  }
  const StageCommand* chosen = nullptr;
  for (const auto& command : commands)
    if (command.app->parsed()) chosen = &command;
  if (chosen == nullptr) {
    std::cerr << app.help();
    std::cerr << "runout: name a subcommand\n";
    return kExitUsage;
  }
  if (chosen->print_schema) {
    std::cout << chosen->stage->options().json_schema().dump(2) << '\n';
    return kExitSuccess;
  }

  return guarded("runout " + chosen->stage->name() + ": ", [&] {
    runout::core::Log log(runout::core::parse_log_level(log_level));
    std::string source;
    const nlohmann::json config = build_config(*chosen, source);
    runout::core::RunContext context{log, threads, source, share_folder};
    log.debug(runout::version_line());
    if (chosen->dry_run) {
      chosen->stage->plan(config, source);
      std::cout << chosen->stage->name() << ": the configuration from " << source << " is valid\n";
      return kExitSuccess;
    }
    chosen->stage->run(config, context);
    return kExitSuccess;
  });
}
