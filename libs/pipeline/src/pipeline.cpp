#include "runout/pipeline/pipeline.hpp"
#include "runout/pipeline/ensemble.hpp"
#include "runout/pipeline/rank_coordination.hpp"
#include "runout/post/probability.hpp"
#include "runout/terrain/polygon.hpp"
#include "runout/io/crs.hpp"
#include "runout/io/terrain_file.hpp"

#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <csignal>
#include <cstring>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <ctime>
#include <fstream>
#include <map>
#include <optional>
#include <regex>
#include <set>
#include <sstream>
#include <tuple>
#include <variant>

#include "runout/core/error.hpp"
#include "runout/core/files.hpp"
#include "runout/core/interrupt.hpp"
#include "runout/core/json_file.hpp"
#include "runout/core/output_folder.hpp"
#include "runout/core/version.hpp"
#include "runout/io/polygons.hpp"
#include "runout/io/raster.hpp"
#include "runout/io/vector.hpp"
#include "runout/fill/fill_stage.hpp"
#include "runout/post/compare.hpp"
#include "runout/post/figure.hpp"
#include "runout/post/post_stage.hpp"
#include "runout/simulate/simulate_stage.hpp"
#include "runout/site/site_stage.hpp"
#include "runout/terrain/terrain_stage.hpp"

namespace runout::pipeline {

void register_all_stages(core::StageRegistry& registry) {
  terrain::register_stages(registry);
  fill::register_stages(registry);
  simulate::register_stages(registry);
  post::register_stages(registry);
  site::register_stages(registry);
}

namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using Clock = std::chrono::steady_clock;

const char* const sweep_type = "sweep";
/// An ensemble is a sweep whose cases are drawn from distributions (runout/pipeline/ensemble.hpp).
const char* const ensemble_type = "ensemble";

/// A pipeline step that runs a chain of earlier stages once per case.
bool is_sweep_like(const std::string& type) { return type == sweep_type || type == ensemble_type; }

/// The owner of the pipeline's own files (report, log, keys, sweep tables) in its manifests.
const std::string kOwner = "pipeline";

/// `path`, made a file of the pipeline's (core::claim_file) before it is written: a user's file
/// of that name is never replaced.
fs::path owned(const fs::path& path) {
  std::error_code code;
  fs::create_directories(path.parent_path(), code);
  core::claim_file(path.parent_path(), kOwner, path.filename().string());
  return path;
}

/// The names the pipeline writes beside the cases' folders of a sweep or an ensemble.
const std::vector<std::string>& sweep_file_names() {
  static const std::vector<std::string> names{"sweep.csv", "sweep.json", "members.csv", "ensemble.json", "sweep_L_M.png",
                                              "sweep_peak_kinetic_energy.png", "sweep_speed_error.png", "pipeline.json",
                                              "pipeline.log", "report.md"};
  return names;
}

/// Checks that `object` has only `allowed` keys, `required` among them, of the JSON types given.
void check_keys(const json& object, const std::string& where, const std::map<std::string, json::value_t>& allowed,
                const std::set<std::string>& required) {
  if (!object.is_object()) throw ConfigError(where + ": must be a JSON object");
  for (const auto& [key, value] : object.items()) {
    const auto found = allowed.find(key);
    if (found == allowed.end()) {
      std::string known;
      for (const auto& [name, type] : allowed) known += (known.empty() ? "" : ", ") + name;
      throw ConfigError(where + "/" + key + ": unknown key (known: " + known + ")");
    }
    const bool number_ok = found->second == json::value_t::number_float && value.is_number();
    if (value.type() != found->second && !number_ok)
      throw ConfigError(where + "/" + key + ": has the wrong type (got " + value.dump() + ")");
  }
  for (const auto& key : required)
    if (!object.contains(key)) throw ConfigError(where + "/" + key + ": required key is missing");
}


/// "stage.key.path=value" -> (stage, key path, value); the value is JSON if it parses, else text.
std::tuple<std::string, std::string, json> parse_override(const std::string& text) {
  const auto equals = text.find('=');
  const auto dot = text.find('.');
  if (equals == std::string::npos || dot == std::string::npos || dot > equals || dot == 0 || dot + 1 == equals)
    throw ConfigError("--set '" + core::abbreviated(text) + "': expected stage.key=value");
  const std::string value_text = text.substr(equals + 1);
  const std::optional<json> parsed = core::parse_json_text(value_text, "--set '" + text.substr(0, equals) + "'");
  const json value = parsed ? *parsed : json(value_text);
  return {text.substr(0, dot), text.substr(dot + 1, equals - dot - 1), value};
}

/// Replaces {name} in every string of `value` by `folders[name]`; names not there are errors.
json substitute(const json& value, const std::map<std::string, std::string>& folders, const std::string& where, bool* used = nullptr) {
  if (value.is_string()) {
    static const std::regex placeholder(R"(\{([A-Za-z0-9_]+)\})");
    const std::string text = value.get<std::string>();
    std::string out;
    auto begin = std::sregex_iterator(text.begin(), text.end(), placeholder);
    std::size_t last = 0;
    for (auto it = begin; it != std::sregex_iterator(); ++it) {
      const auto found = folders.find((*it)[1].str());
      if (found == folders.end())
        throw ConfigError(where + ": '{" + (*it)[1].str() + "}' names no earlier stage (use the name of a stage listed above)");
      out += text.substr(last, static_cast<std::size_t>(it->position()) - last) + found->second;
      last = static_cast<std::size_t>(it->position() + it->length());
      if (used != nullptr) *used = true;
    }
    return out + text.substr(last);
  }
  if (value.is_object()) {
    json out = json::object();
    for (const auto& [key, item] : value.items()) out[key] = substitute(item, folders, where + "/" + key, used);
    return out;
  }
  if (value.is_array()) {
    json out = json::array();
    for (std::size_t k = 0; k < value.size(); ++k) out.push_back(substitute(value[k], folders, where + "/" + std::to_string(k), used));
    return out;
  }
  return value;
}

/// One stage as it will run: its type, folder and complete options.
struct PlannedStage {
  std::string name, type;
  fs::path folder;
  json options;                          ///< with "output" and every placeholder resolved
  /// `options` with the stage's defaults filled in, for the reuse key: a default that changes
  /// between builds of one release (fill's k0_on did) must not leave a stale result "reused".
  json options_with_defaults;
  std::vector<std::string> inputs;       ///< files read that no stage of the pipeline writes
  std::vector<std::string> upstream;     ///< names of the stages whose folders it reads
  /// In a sweep's case: the pipeline's own stage, which the case's options leave unchanged and
  /// which reads no stage the case changes. The case reads its folder and never runs it again.
  bool pipeline_own = false;
};

/// A sweep: cases of overrides over a chain of earlier stages.
struct PlannedSweep {
  std::string name;
  fs::path folder;
  std::string parameter;                 ///< for numeric sweeps ("fill.dx_m"), else ""
  std::string parameter_label;           ///< its short name in labels, folders and plots ("m0"); default: the parameter
  std::vector<std::string> labels;
  std::vector<json> values;              ///< the parameter's value per case (null for named cases)
  std::optional<std::size_t> reference;  ///< the case the others' errors are measured against
  /// Published values to draw beside the cases' (a paper's figures): label, parameter values,
  /// and any of L_M_m, L_M_deposit_m, peak_kinetic_energy_J as lists of the same length (null
  /// where the source gives none).
  json published = nullptr;
  std::vector<std::vector<PlannedStage>> cases;
  std::vector<fs::path> case_folders;    ///< per case: the folder of its own stages
  /// Per case: its overrides leave every stage of the chain as the pipeline's own, so its
  /// results are those stages' (run once, not twice).
  std::vector<bool> same_as_pipeline;
  /// For an ensemble: the design its members were drawn from and each member's values.
  std::optional<EnsembleDesign> ensemble;
  std::vector<std::vector<json>> member_values;
  std::vector<double> thickness_thresholds, speed_thresholds;  ///< of the exceedance maps [m], [m/s]
};

/// What a sweep's cases are planned from: the stages before it, by name.
struct EarlierStages {
  std::map<std::string, std::string> folders;  ///< with "run", the run folder
  std::map<std::string, json> raw_options;     ///< as the pipeline gives them
  std::map<std::string, std::string> types;
  std::map<std::string, PlannedStage> planned;  ///< the plain stages as they run
};

struct Plan {
  json effective;
  fs::path run_folder;
  std::vector<std::variant<PlannedStage, PlannedSweep>> steps;
};

/// Files an options object names (strings of path options) that exist outside the run.
void collect_inputs(const core::Stage& stage, const json& options, const std::string& where, bool check, std::vector<std::string>& inputs,
                    const std::string& run_folder) {
  for (const auto& spec : stage.options().specs()) {
    if (spec.type != core::OptionType::path || spec.name == "output" || !options.contains(spec.name)) continue;
    const std::string path = options.at(spec.name).get<std::string>();
    const std::string normal = fs::path(path).lexically_normal().string();
    if (normal == run_folder || normal.rfind(run_folder + "/", 0) == 0) continue;  // an earlier stage's output: checked when it exists
    if (check && !fs::exists(path)) throw InputDataError(where + "/" + spec.name + ": '" + path + "': " + core::not_found(path));
    inputs.push_back(path);
  }
}

/// Validates `options` of `stage` (the stage's own checks: unknown keys, types, bounds), with
/// the JSON path of the pipeline file in the message.
void validate_options(const core::Stage& stage, const json& options, const std::string& where) {
  try {
    stage.plan(options, where);  // the plan itself is made again when the stage runs
  } catch (const ConfigError& e) {
    // "file: /stages/2/options: /dx_m: ..." reads better as ".../options/dx_m: ...".
    std::string message = e.what();
    for (const std::string& joint : {where + ": " + stage.name() + ": /", where + ": /"})
      if (message.rfind(joint, 0) == 0) {
        message = where + "/" + message.substr(joint.size());
        break;
      }
    throw ConfigError(message);
  }
}

PlannedStage plan_stage(const core::StageRegistry& registry, const std::string& name, const std::string& type, const json& raw_options,
                        const fs::path& folder, const std::map<std::string, std::string>& folders, const std::string& where,
                        const std::string& run_folder) {
  const core::Stage& stage = registry.get(type);
  if (raw_options.contains("output")) throw ConfigError(where + "/output: set by the pipeline (the stage's folder in the run)");
  PlannedStage planned;
  planned.name = name;
  planned.type = type;
  planned.folder = folder;
  planned.options = substitute(raw_options, folders, where);
  planned.options["output"] = folder.string();
  validate_options(stage, planned.options, where);
  planned.options_with_defaults = stage.options().validate(planned.options, where);
  collect_inputs(stage, planned.options, where, true, planned.inputs, run_folder);
  const std::string text = raw_options.dump();
  for (const auto& [other, other_folder] : folders)
    if (other != "run" && text.find("{" + other + "}") != std::string::npos) planned.upstream.push_back(other);
  return planned;
}

/// Checks a sweep's published values (one list of numbers or nulls per figure, as long as
/// `values`) and keeps them in `sweep`. \throws ConfigError naming the entry.
void check_published(const json& published, const std::string& at, PlannedSweep& sweep) {
  check_keys(published, at,
             {{"label", json::value_t::string}, {"source", json::value_t::string}, {"values", json::value_t::array},
              {"L_M_m", json::value_t::array}, {"L_M_deposit_m", json::value_t::array},
              {"peak_kinetic_energy_J", json::value_t::array}},
             {"label", "values"});
  if (sweep.parameter.empty()) throw ConfigError(at + ": needs a sweep over a numeric parameter");
  for (const auto& [key, list] : published.items()) {
    if (!list.is_array()) continue;
    if (list.size() != published.at("values").size())
      throw ConfigError(at + "/" + key + ": has " + std::to_string(list.size()) + " entries, values has " +
                        std::to_string(published.at("values").size()));
    for (std::size_t position = 0; position < list.size(); ++position) {
      const json& item = list[position];
      if (!(item.is_null() && key != "values") && !(item.is_number() && std::isfinite(item.get<double>())))
        throw ConfigError(at + "/" + key + "/" + std::to_string(position) + ": must be a finite number" +
                          (key == "values" ? "" : " or null") + " (got " + core::abbreviated(item.dump()) + ")");
    }
  }
  sweep.published = published;
}

/// A sweep: a chain of earlier stages planned once per case, each case in its own folder.
/// `raw_options` and `types` hold the earlier stages' options and types by name.
PlannedSweep plan_sweep(const core::StageRegistry& registry, const std::string& name, const json& options, const fs::path& folder,
                        const EarlierStages& earlier, const std::string& where, const std::string& run_folder) {
  const auto& [folders, raw_options, types, pipeline_stages] = earlier;
  check_keys(options, where,
             {{"stages", json::value_t::array}, {"parameter", json::value_t::string}, {"values", json::value_t::array},
              {"cases", json::value_t::array}, {"description", json::value_t::string}, {"reference", json::value_t::string},
              {"published", json::value_t::object}, {"label", json::value_t::string}},
             {"stages"});
  if (options.contains("parameter") == options.contains("cases") || options.contains("parameter") != options.contains("values"))
    throw ConfigError(where + ": give either parameter with values, or cases");
  PlannedSweep sweep;
  sweep.name = name;
  sweep.folder = folder;
  std::vector<json> sets;
  if (options.contains("parameter")) {
    sweep.parameter = options.at("parameter").get<std::string>();
    sweep.parameter_label = options.value("label", sweep.parameter);
    if (options.at("values").empty()) throw ConfigError(where + "/values: lists no value");
    for (const auto& value : options.at("values")) {
      sweep.labels.push_back(sweep.parameter_label + "=" + (value.is_string() ? value.get<std::string>() : value.dump()));
      sweep.values.push_back(value);
      sets.push_back(json{{sweep.parameter, value}});
    }
  } else {
    if (options.contains("label")) throw ConfigError(where + "/label: names the parameter of a sweep over values; cases have their own labels");
    for (std::size_t c = 0; c < options.at("cases").size(); ++c) {
      const json& item = options.at("cases")[c];
      const std::string case_where = where + "/cases/" + std::to_string(c);
      check_keys(item, case_where, {{"label", json::value_t::string}, {"set", json::value_t::object}}, {"label", "set"});
      sweep.labels.push_back(item.at("label").get<std::string>());
      sweep.values.push_back(nullptr);
      sets.push_back(item.at("set"));
    }
  }
  if (options.contains("published")) check_published(options.at("published"), where + "/published", sweep);
  if (options.contains("reference")) {
    const auto found = std::find(sweep.labels.begin(), sweep.labels.end(), options.at("reference").get<std::string>());
    if (found == sweep.labels.end()) throw ConfigError(where + "/reference: names no case of the sweep");
    sweep.reference = static_cast<std::size_t>(found - sweep.labels.begin());
  }
  std::vector<std::string> chain;
  for (const auto& stage_name : options.at("stages")) {
    if (!stage_name.is_string() || !types.count(stage_name.get<std::string>()) || is_sweep_like(types.at(stage_name.get<std::string>())))
      throw ConfigError(where + "/stages: " + stage_name.dump() + " is not an earlier stage of the pipeline");
    chain.push_back(stage_name.get<std::string>());
  }
  std::vector<std::string> case_folder_names;
  for (std::size_t c = 0; c < sets.size(); ++c) {
    const std::string case_where = where + (options.contains("cases") ? "/cases/" + std::to_string(c) : "/values/" + std::to_string(c));
    std::map<std::string, json> case_options;
    for (const auto& stage_name : chain) case_options[stage_name] = raw_options.at(stage_name);
    for (const auto& [target, value] : sets[c].items()) {
      const auto dot = target.find('.');
      const std::string stage_name = target.substr(0, dot);
      if (dot == std::string::npos || !case_options.count(stage_name))
        throw ConfigError(case_where + ": '" + target + "' must be stage.key with the stage one of the sweep's stages");
      core::json_at_path(case_options[stage_name], target.substr(dot + 1), case_where + ": '" + target + "'") = value;
    }
    bool unchanged = true;
    for (const auto& stage_name : chain) unchanged = unchanged && case_options.at(stage_name) == raw_options.at(stage_name);
    sweep.same_as_pipeline.push_back(unchanged);
    // Labels become folder names, only through the one function that keeps them inside the
    // sweep's folder. Two cases of one folder would overwrite each other's results.
    const std::string folder_name = core::folder_name_for_label(sweep.labels[c], case_where, sweep_file_names());
    for (std::size_t before = 0; before < c; ++before) {
      if (sweep.labels[before] == sweep.labels[c])
        throw ConfigError(case_where + ": the label '" + sweep.labels[c] + "' is the same as case " + std::to_string(before) + "'s");
      if (case_folder_names[before] == folder_name)
        throw ConfigError(case_where + ": the label '" + sweep.labels[c] + "' makes the same folder name, '" + folder_name +
                          "', as case " + std::to_string(before) + "'s ('" + sweep.labels[before] + "')");
    }
    case_folder_names.push_back(folder_name);
    sweep.case_folders.push_back(folder / folder_name);
    std::map<std::string, std::string> case_folders = folders;
    std::vector<PlannedStage> stages;
    std::vector<std::string> own;  // the chain's stages this case runs in its own folders
    for (const auto& stage_name : chain) {
      // A stage the case leaves as the pipeline's, reading none the case changes, is the
      // pipeline's: its folder is read, not copied (a member varying only the friction shares
      // the pipeline's fill).
      const std::string text = case_options.at(stage_name).dump();
      const bool reads_own = std::any_of(own.begin(), own.end(), [&](const std::string& o) { return text.find("{" + o + "}") != std::string::npos; });
      if (!reads_own && case_options.at(stage_name) == raw_options.at(stage_name)) {
        stages.push_back(pipeline_stages.at(stage_name));
        stages.back().pipeline_own = true;
        continue;
      }
      own.push_back(stage_name);
      const fs::path stage_folder = folder / folder_name / stage_name;
      stages.push_back(plan_stage(registry, stage_name, types.at(stage_name), case_options.at(stage_name), stage_folder, case_folders,
                                  case_where + " (stage " + stage_name + ")", run_folder));
      case_folders[stage_name] = stage_folder.lexically_normal().string();
    }
    sweep.cases.push_back(std::move(stages));
  }
  return sweep;
}

/// An ensemble: its members drawn from the design, each a case of a sweep over the chain with
/// the member's values as overrides (labels member_000, ...). Every member's stages are planned,
/// so a drawn value that a stage refuses (a normal m0 above 1) is an error naming the member.
PlannedSweep plan_ensemble(const core::StageRegistry& registry, const std::string& name, const json& options, const fs::path& folder,
                           const EarlierStages& earlier, const std::string& where, const std::string& run_folder) {
  check_keys(options, where,
             {{"stages", json::value_t::array}, {"parameters", json::value_t::object}, {"sampling", json::value_t::string},
              {"members", json::value_t::number_float}, {"seed", json::value_t::number_float}, {"description", json::value_t::string},
              {"thickness_thresholds_m", json::value_t::array}, {"speed_thresholds_m_s", json::value_t::array}},
             {"stages", "parameters"});
  const auto thresholds = [&](const char* key, std::vector<double> fallback) {
    if (!options.contains(key)) return fallback;
    std::vector<double> values;
    for (const auto& v : options.at(key)) {
      if (!v.is_number() || !(v.get<double>() >= 0.0) || !std::isfinite(v.get<double>()))
        throw ConfigError(where + "/" + key + ": must list numbers >= 0 (got " + v.dump() + ")");
      values.push_back(v.get<double>());
    }
    if (values.empty() || values.size() > 16) throw ConfigError(where + "/" + key + ": must list 1 to 16 thresholds");
    return values;
  };
  const EnsembleDesign design = parse_ensemble_design(options, where);
  const std::vector<std::vector<json>> values = sample_members(design);
  const int digits = static_cast<int>(std::to_string(design.members - 1).size());
  json cases = json::array();
  for (std::size_t m = 0; m < values.size(); ++m) {
    char label[48];  // members <= 10000: at most 5 digits
    std::snprintf(label, sizeof label, "member_%0*zu", std::clamp(digits, 3, 8), m);
    json set = json::object();
    for (std::size_t k = 0; k < design.parameters.size(); ++k) set[design.parameters[k].target] = values[m][k];
    cases.push_back({{"label", label}, {"set", set}});
  }
  PlannedSweep sweep =
      plan_sweep(registry, name, {{"stages", options.at("stages")}, {"cases", cases}}, folder, earlier, where, run_folder);
  sweep.ensemble = design;
  sweep.member_values = values;
  sweep.thickness_thresholds = thresholds("thickness_thresholds_m", {0.5, 2.0});
  sweep.speed_thresholds = thresholds("speed_thresholds_m_s", {1.0, 5.0});
  return sweep;
}

/// A simulate stage that gives materials for the particles of an earlier fill stage: those
/// carry the fill's material table, and simulate refuses a second one when it runs; say so
/// before anything runs. \throws ConfigError naming the key.
void check_one_material_table(const std::string& type, const json& options, const std::map<std::string, std::string>& types,
                              const std::string& where) {
  if (type != "simulate" || !options.contains("materials") || !options.value("particles", json()).is_string()) return;
  static const std::regex placeholder(R"(^\{([a-z][a-z0-9_]*)\}/.*)");
  std::smatch match;
  const std::string particles = options.at("particles").get<std::string>();
  if (!std::regex_match(particles, match, placeholder)) return;
  const auto found = types.find(match[1].str());
  if (found != types.end() && found->second == "fill")
    throw ConfigError(where + "/materials: the particles of stage " + match[1].str() +
                      " carry the material table that fill made them with; give the materials to " + match[1].str() + ", not here");
}

/// The pipeline file with its includes resolved, its keys and stage entries checked and the
/// command line's overrides applied.
json read_pipeline(const PipelineRequest& request, const core::StageRegistry& registry) {
  const std::string file = request.file.string();
  if (!fs::exists(request.file)) throw InputDataError("pipeline '" + file + "': does not exist");
  json pipeline = core::resolve_includes(core::read_json_file(request.file), file);
  check_keys(pipeline, file + ":",
             {{"name", json::value_t::string}, {"description", json::value_t::string}, {"output", json::value_t::string}, {"stages", json::value_t::array}},
             {"name", "stages"});
  if (!pipeline.contains("output") && request.output.empty()) throw ConfigError(file + ": /output: required key is missing (or give --output)");
  if (pipeline.at("stages").empty()) throw ConfigError(file + ": /stages: lists no stage");
  std::set<std::string> names;
  for (std::size_t k = 0; k < pipeline.at("stages").size(); ++k) {
    json& entry = pipeline["stages"][k];
    const std::string where = file + ": /stages/" + std::to_string(k);
    check_keys(entry, where, {{"name", json::value_t::string}, {"stage", json::value_t::string}, {"options", json::value_t::object}},
               {"name", "stage"});
    const std::string name = entry.at("name").get<std::string>();
    if (!std::regex_match(name, std::regex("[a-z][a-z0-9_]*"))) throw ConfigError(where + "/name: '" + name + "' must be lower-case letters, digits, _");
    if (name == "run" || !names.insert(name).second) throw ConfigError(where + "/name: '" + name + "' is used twice (or is 'run')");
    if (!is_sweep_like(entry.at("stage").get<std::string>())) registry.get(entry.at("stage").get<std::string>());  // a known stage
    if (!entry.contains("options")) entry["options"] = json::object();
  }
  for (const auto& text : request.overrides) {
    const auto [stage_name, key, value] = parse_override(text);
    auto found = std::find_if(pipeline["stages"].begin(), pipeline["stages"].end(), [&](const json& s) { return s.at("name") == stage_name; });
    if (found == pipeline["stages"].end()) throw ConfigError("--set '" + text + "': no stage named '" + stage_name + "'");
    core::json_at_path((*found)["options"], key, "--set '" + text + "'") = value;
  }

  return pipeline;
}

Plan make_plan(const PipelineRequest& request, const core::StageRegistry& registry) {
  const std::string file = request.file.string();
  const json pipeline = read_pipeline(request, registry);
  Plan plan;
  plan.effective = pipeline;
  plan.run_folder = request.output.empty() ? fs::path(pipeline.at("output").get<std::string>()) : request.output;
  std::string run_folder = plan.run_folder.lexically_normal().string();
  if (run_folder.size() > 1 && run_folder.back() == '/') run_folder.pop_back();  // "-o out/x/"
  EarlierStages earlier;
  earlier.folders["run"] = run_folder;
  for (std::size_t k = 0; k < pipeline.at("stages").size(); ++k) {
    const json& entry = pipeline["stages"][k];
    const std::string where = file + ": /stages/" + std::to_string(k) + "/options";
    const std::string name = entry.at("name").get<std::string>(), type = entry.at("stage").get<std::string>();
    const fs::path folder = plan.run_folder / name;
    json options = entry.at("options");
    // A map is titled with what the run is, not where it lies.
    if (type == "post" && !options.contains("title")) options["title"] = pipeline.at("name");
    if (type == ensemble_type) {
      plan.steps.emplace_back(plan_ensemble(registry, name, options, folder, earlier, where, run_folder));
    } else if (type != sweep_type) {
      check_one_material_table(type, options, earlier.types, where);
      plan.steps.emplace_back(plan_stage(registry, name, type, options, folder, earlier.folders, where, run_folder));
      earlier.planned[name] = std::get<PlannedStage>(plan.steps.back());
    } else {
      plan.steps.emplace_back(plan_sweep(registry, name, options, folder, earlier, where, run_folder));
    }
    earlier.folders[name] = folder.lexically_normal().string();
    earlier.raw_options[name] = options;
    earlier.types[name] = type;
  }
  return plan;
}

/// The reuse key of a planned stage: its type and options (defaults filled in), the keys of the stages it reads,
/// the program's release, and the size and time of every outside input file.
std::string stage_key(const PlannedStage& stage, const std::map<std::string, std::string>& keys) {
  // The release, not the commit: a rebuild between releases keeps its results (--force reruns).
  std::string text = std::string(version()) + "\n" + stage.type + "\n" + stage.options_with_defaults.dump() + "\n";
  for (const auto& name : stage.upstream) text += name + "=" + (keys.count(name) ? keys.at(name) : "") + "\n";
  for (const auto& input : stage.inputs) {
    std::error_code code;
    const auto size = fs::file_size(input, code);
    const auto time = fs::last_write_time(input, code).time_since_epoch().count();
    text += input + ":" + std::to_string(size) + ":" + std::to_string(time) + "\n";
  }
  return core::hex(core::fingerprint(text));
}

class RunLog {
 public:
  RunLog(const fs::path& path, core::Log& log) : path_(owned(path)), file_(path, std::ios::app), log_(log) {}
  const fs::path& path() const { return path_; }
  void line(const std::string& message) {
    log_.info(message);
    const auto now = std::chrono::system_clock::to_time_t(std::chrono::system_clock::now());
    char stamp[32];
    std::strftime(stamp, sizeof stamp, "%Y-%m-%dT%H:%M:%SZ", std::gmtime(&now));
    file_ << stamp << " " << message << "\n" << std::flush;
  }

 private:
  fs::path path_;
  std::ofstream file_;
  core::Log& log_;
};

/// Runs one planned stage unless its last successful run had the same key and its folder still
/// holds what that run wrote; returns its record. `keys` gains the stage's key joined with the
/// digest of its outputs, so a stage reading them reruns whenever they change.
json run_stage(const PlannedStage& stage, const core::StageRegistry& registry, core::Log& log, int threads, bool force, bool share_folder,
               RunLog& run_log, std::map<std::string, std::string>& keys, const std::string& label) {
  core::throw_if_interrupted("pipeline: " + label, "; rerun the pipeline to go on from here");
  const std::string key = stage_key(stage, keys);
  const fs::path key_file = stage.folder / ".pipeline-key";
  const fs::path summary_file = stage.folder / (stage.type + ".json");
  // The key file holds the key and the digest of the outputs the pipeline saw published.
  std::string previous, previous_digest;
  if (fs::exists(key_file)) {
    std::ifstream in(key_file);
    std::getline(in, previous);
    std::getline(in, previous_digest);
  }
  json record = {{"name", stage.name}, {"stage", stage.type}, {"folder", stage.folder.string()}, {"key", key}};
  std::string why_not;
  std::optional<std::string> digest;
  if (previous == key && !force) {
    digest = core::OutputFolder::published_digest(stage.folder, stage.type, &why_not);
    if (digest && *digest != previous_digest) {
      why_not = "its outputs were rewritten outside this pipeline";
      digest.reset();
    }
    if (!digest && fs::exists(summary_file)) run_log.line("pipeline: " + label + ": not reused: " + why_not);
  }
  if (digest) {
    run_log.line("pipeline: " + label + ": unchanged since its last run, reused");
    record["status"] = "reused";
    record["seconds"] = 0.0;
  } else {
    // A folder left by other options, or by a run outside the pipeline, is stale: the stage
    // starts over (its publication replaces what it wrote there before, and nothing else). A
    // folder without a summary under the same key is a killed run: it resumes.
    const bool start_over = force || (!previous.empty() && previous != key) || fs::exists(summary_file);
    run_log.line("pipeline: " + label + ": running " + stage.type);
    const auto start = Clock::now();
    core::RunContext context{log, threads, "pipeline stage " + label, share_folder, start_over};
    registry.get(stage.type).run(stage.options, context);
    const double seconds = std::chrono::duration<double>(Clock::now() - start).count();
    // The stage hashed its files as it published them: the manifest is enough here.
    digest = core::OutputFolder::published_digest(stage.folder, stage.type, &why_not, core::OutputFolder::Verify::manifest);
    if (!digest) throw Error("pipeline: " + label + ": its outputs in '" + stage.folder.string() + "' are not whole: " + why_not);
    core::write_owned_file(key_file, kOwner, key + "\n" + *digest + "\n", "pipeline key");
    run_log.line("pipeline: " + label + ": done in " + std::to_string(seconds) + " s");
    record["status"] = "ran";
    record["seconds"] = seconds;
  }
  keys[stage.name] = core::hex(core::fingerprint(key + "\n" + *digest));
  if (fs::exists(summary_file)) {
    const json summary = core::read_json_file(summary_file);
    record["figures"] = summary.value("figures", json::object());
    // The stage's own wall time, also for a reused stage (the time its result cost).
    record["seconds_this_run"] = record["seconds"];
    if (summary.contains("seconds") && summary["seconds"].contains("total")) record["seconds"] = summary["seconds"]["total"];
  }
  return record;
}

double number_or_nan(const json& figures, const std::string& pointer) {
  const json::json_pointer p(pointer);
  return figures.contains(p) && figures.at(p).is_number() ? figures.at(p).get<double>() : std::nan("");
}

/// The figures a sweep table shows, as (column, JSON pointer into post.json's figures, unit).
const std::vector<std::array<const char*, 3>>& sweep_columns() {
  static const std::vector<std::array<const char*, 3>> columns{
      {"L_M", "/L_M_m", "m"},
      {"L_M_deposit", "/L_M_deposit_m", "m"},
      {"H_M", "/H_M_m", "m"},
      {"equivalent_friction_angle", "/equivalent_friction_angle_deg", "deg"},
      {"fahrboeschung", "/fahrboeschung", "-"},
      {"deposit_area", "/deposit/area_m2", "m2"},
      {"peak_kinetic_energy", "/peak_kinetic_energy/kinetic_energy_J", "J"},
      {"peak_speed", "/peak_speed/speed_m_s", "m/s"},
      {"intersection_over_union", "/comparison/intersection_over_union", "-"}};
  return columns;
}

/// Gathers the post figures of every case into sweep.csv / sweep.json and, for a numeric
/// parameter, plots L_M and the peak kinetic energy against it.
json gather_sweep(const PlannedSweep& sweep, const std::vector<std::vector<json>>& records) {
  json rows = json::array();
  fs::create_directories(sweep.folder);
  std::ostringstream csv;
  csv.precision(10);
  csv << "case,value,wall_seconds";
  for (const auto& column : sweep_columns()) csv << "," << column[0] << "_" << column[2];
  csv << "\n";
  post::PlotSeries lm{"L_M (largest displacement)", {}, {}, true, true}, lm_deposit{"L_M of the main deposit", {}, {}, true, true},
      energy{"", {}, {}, true, true};
  for (std::size_t c = 0; c < records.size(); ++c) {
    json figures = json::object();
    double seconds = 0.0;
    for (const auto& record : records[c]) {
      seconds += record.value("seconds", 0.0);
      if (record.at("stage") == "post") figures = record.value("figures", json::object());
    }
    json row = {{"case", sweep.labels[c]}, {"value", sweep.values[c]}, {"wall_seconds", seconds}};
    csv << core::csv_field(sweep.labels[c]) << "," << (sweep.values[c].is_null() ? "" : core::csv_field(sweep.values[c].dump())) << ","
        << seconds;
    for (const auto& column : sweep_columns()) {
      const double v = number_or_nan(figures, column[1]);
      row[column[0]] = std::isfinite(v) ? json(v) : json(nullptr);
      csv << ",";
      if (std::isfinite(v)) csv << v;
    }
    csv << "\n";
    if (sweep.values[c].is_number()) {
      const double x = sweep.values[c].get<double>();
      lm.x.push_back(x);
      lm.y.push_back(number_or_nan(figures, "/L_M_m"));
      lm_deposit.x.push_back(x);
      lm_deposit.y.push_back(number_or_nan(figures, "/L_M_deposit_m"));
      energy.x.push_back(x);
      energy.y.push_back(number_or_nan(figures, "/peak_kinetic_energy/kinetic_energy_J"));
    }
    rows.push_back(row);
  }
  core::write_owned_file(sweep.folder / "sweep.csv", kOwner, csv.str(), "sweep table");
  json plots = json::array();
  const auto finite = [](const post::PlotSeries& s) { return std::any_of(s.y.begin(), s.y.end(), [](double v) { return std::isfinite(v); }); };
  // The published figures, drawn as points only: a paper's values are samples, not a curve.
  const auto published_series = [&](const char* key, const std::string& what) -> std::optional<post::PlotSeries> {
    if (sweep.published.is_null() || !sweep.published.contains(key)) return std::nullopt;
    post::PlotSeries series{sweep.published.at("label").get<std::string>() + ", " + what, {}, {}, true, false};
    for (std::size_t k = 0; k < sweep.published.at("values").size(); ++k) {
      const json& y = sweep.published.at(key)[k];
      if (!y.is_number()) continue;
      series.x.push_back(sweep.published.at("values")[k].get<double>());
      series.y.push_back(y.get<double>());
    }
    return series;
  };
  if (!lm.x.empty() && finite(lm)) {
    post::LinePlot plot{"L_M against " + sweep.parameter_label, sweep.parameter_label, "L_M [m]", {lm, lm_deposit}, {}, true};
    if (auto s = published_series("L_M_m", "L_M")) plot.series.push_back(*s);
    if (auto s = published_series("L_M_deposit_m", "L_M of the deposit")) plot.series.push_back(*s);
    post::write_line_plot_png(owned(sweep.folder / "sweep_L_M.png"), plot);
    plots.push_back((sweep.folder / "sweep_L_M.png").string());
  }
  if (!energy.x.empty() && finite(energy)) {
    // Logarithmic: a bifurcation puts the peak energies of two branches orders of magnitude apart.
    if (!sweep.published.is_null()) energy.label = "this run";
    post::LinePlot plot{"Peak kinetic energy against " + sweep.parameter_label, sweep.parameter_label, "peak E_k [J]", {energy}, {}, false};
    plot.log_y = std::all_of(energy.y.begin(), energy.y.end(), [](double v) { return !std::isfinite(v) || v > 0.0; });
    if (auto s = published_series("peak_kinetic_energy_J", "peak E_k")) plot.series.push_back(*s);
    if (!plot.log_y) plot.y_from_zero = true;
    post::write_line_plot_png(owned(sweep.folder / "sweep_peak_kinetic_energy.png"), plot);
    plots.push_back((sweep.folder / "sweep_peak_kinetic_energy.png").string());
  }
  if (sweep.reference) {
    // Speed against error: each case's wall time against its relative error in L_M and H_M and
    // the IoU of its deposit outline with the reference case's.
    const std::size_t r = *sweep.reference;
    const auto outline_of = [&](std::size_t c) -> std::optional<std::string> {
      for (const auto& record : records[c])
        if (record.at("stage") == "post") {
          const fs::path file = fs::path(record.at("folder").get<std::string>()) / "deposit_outline.gpkg";
          if (!fs::exists(file)) return std::nullopt;
          std::vector<std::vector<std::array<double, 3>>> rings;
          for (const auto& feature : io::read_vector(file, "deposit outline", {}).features)
            for (const auto& part : feature.parts) rings.push_back(part);
          return io::polygon_wkt_of_rings(rings);
        }
      return std::nullopt;
    };
    const auto reference_outline = outline_of(r);
    post::PlotSeries lm_error{"L_M", {}, {}, true, false}, hm_error{"H_M", {}, {}, true, false}, iou_error{"1 - IoU of the deposit", {}, {}, true, false};
    for (std::size_t c = 0; c < rows.size(); ++c) {
      json& row = rows[c];
      const auto relative = [&](const char* key) {
        const json& mine = row.at(key);
        const json& theirs = rows[r].at(key);
        return mine.is_number() && theirs.is_number() && theirs.get<double>() != 0
                   ? json(std::abs(mine.get<double>() - theirs.get<double>()) / std::abs(theirs.get<double>()))
                   : json(nullptr);
      };
      row["L_M_error"] = relative("L_M_deposit");
      row["H_M_error"] = relative("H_M");
      row["deposit_iou_with_reference"] = nullptr;
      if (const auto mine = outline_of(c); mine && reference_outline)
        row["deposit_iou_with_reference"] = post::compare_outlines(*mine, *reference_outline, 0.0, 5.0).intersection_over_union;
      const double seconds = row.at("wall_seconds").get<double>();
      const auto add = [&](post::PlotSeries& series, const json& value, double scale) {
        series.x.push_back(seconds);
        series.y.push_back(value.is_number() ? scale * value.get<double>() : std::nan(""));
      };
      add(lm_error, row["L_M_error"], 100.0);
      add(hm_error, row["H_M_error"], 100.0);
      add(iou_error, row["deposit_iou_with_reference"].is_number() ? json(1.0 - row["deposit_iou_with_reference"].get<double>()) : json(nullptr), 100.0);
    }
    post::LinePlot plot{"Speed against error (reference: " + sweep.labels[r] + ")", "wall time of the case [s]", "error [%]",
                        {lm_error, hm_error, iou_error}, {}, true};
    for (std::size_t c = 0; c < rows.size(); ++c) plot.notes.push_back({lm_error.x[c], lm_error.y[c], sweep.labels[c]});
    post::write_line_plot_png(owned(sweep.folder / "sweep_speed_error.png"), plot);
    plots.push_back((sweep.folder / "sweep_speed_error.png").string());
  }
  const json summary = {{"stage", "sweep"}, {"name", sweep.name}, {"parameter", sweep.parameter}, {"label", sweep.parameter_label}, {"rows", rows}, {"plots", plots},
                        {"reference", sweep.reference ? json(sweep.labels[*sweep.reference]) : json(nullptr)}};
  core::write_json_file(owned(sweep.folder / "sweep.json"), summary);
  return summary;
}

std::string format_number(double v);

/// The record of the stage a member's chain stopped at, if it failed or its rank was lost.
std::optional<json> member_failure(const std::vector<json>& member) {
  for (const auto& record : member) {
    const std::string status = record.value("status", "");
    if (status == "failed" || status == "killed" || status == "lost") return record;
  }
  return std::nullopt;
}

/// One PNG map of an ensemble: a band of its rasters in viridis, cells below `clear_below`
/// left clear, the outline of the cells at or above it in black.
struct EnsembleMap {
  std::string file, title, band_label, outline_label, clear_note;
  std::vector<float> values;
  double clear_below = 0.0;
};

/// Draws `maps` (all on `grid`) over the terrain hillshade of the members' post stage, with its
/// surveyed outline and `surveyed_label` when it has one; the terrain is sampled once for all.
void write_ensemble_maps(const PlannedSweep& sweep, const io::GridGeometry& grid, const std::string& crs_wkt, const std::vector<EnsembleMap>& maps) {
  const PlannedStage* post_stage = nullptr;
  for (const auto& stage : sweep.cases.front())
    if (stage.type == "post") post_stage = &stage;
  post::DepositMap frame;
  frame.crs_name = io::describe_crs(crs_wkt).name + " (grid north up)";
  frame.thickness_grid = grid;
  std::optional<TriangleMesh> terrain;
  if (post_stage && post_stage->options.contains("terrain")) terrain = io::read_terrain_hdf5(post_stage->options.at("terrain").get<std::string>());
  if (post_stage && post_stage->options.contains("surveyed_outline")) {
    const json& options = post_stage->options;
    const std::string assign_crs =
        options.contains("assign_crs") ? io::crs_wkt_from_user_input(options.at("assign_crs").get<std::string>(), "post: /assign_crs") : "";
    frame.surveyed_outline = terrain::read_polygon_rings(options.at("surveyed_outline").get<std::string>(), "surveyed outline", crs_wkt, assign_crs);
    frame.surveyed_label = post_stage->options.value("surveyed_label", std::string("surveyed outline"));
  }
  post::frame_map_over_terrain(frame, terrain ? &*terrain : nullptr);
  for (const auto& drawn : maps) {
    post::DepositMap map = frame;
    map.title = drawn.title;
    map.thickness.assign(drawn.values.begin(), drawn.values.end());
    map.threshold_m = drawn.clear_below;
    map.thickness_label = drawn.band_label;
    map.clear_note = drawn.clear_note;
    map.outline_label = drawn.outline_label;
    map.simulated_outline = post::threshold_rings(grid, crs_wkt, map.thickness, map.threshold_m);
    post::write_deposit_map_png(owned(sweep.folder / drawn.file), map);
  }
}

/// The ensemble's maps on one grid over the post rasters of the members that finished (the union
/// of their extents on the first member's cells; GDAL's area-weighted warp puts each member on
/// it, which on the shared DEM lattice copies the cells): P(final thickness > t), P(largest
/// thickness over time > t) and P(largest speed > v) per threshold, and the p10, p50 and p90 of
/// the final thickness, each band also drawn as a PNG map. Returns the files written and what
/// is in them.
json write_probability_maps(const PlannedSweep& sweep, const std::vector<std::vector<json>>& records) {
  std::vector<fs::path> post_folders;
  for (const auto& member : records) {
    if (member_failure(member)) continue;  // the maps are of the members that finished
    for (const auto& record : member)
      if (record.at("stage") == "post") post_folders.push_back(record.at("folder").get<std::string>());
  }
  if (post_folders.empty()) return {{"maps", nullptr}, {"why_none", "no member's chain ended in a post stage that ran"}};
  const auto read = [](const fs::path& file) { return io::read_elevation_raster(file, "ensemble member raster", {}); };
  const io::Raster first = read(post_folders.front() / "deposit_thickness.tif");
  io::GridGeometry grid = first.grid;
  double east = grid.origin_x + grid.columns * grid.cell_width, south = grid.origin_y - grid.rows * grid.cell_height;
  std::vector<std::map<std::string, io::Raster>> rasters(post_folders.size());
  bool with_max = true;
  for (std::size_t m = 0; m < post_folders.size(); ++m) {
    for (const char* name : {"deposit_thickness", "max_thickness", "max_speed"}) {
      const fs::path file = post_folders[m] / (std::string(name) + ".tif");
      if (!fs::exists(file)) {
        with_max = false;
        continue;
      }
      const io::Raster& raster = rasters[m].emplace(name, read(file)).first->second;
      grid.origin_x = std::min(grid.origin_x, raster.grid.origin_x);
      grid.origin_y = std::max(grid.origin_y, raster.grid.origin_y);
      east = std::max(east, raster.grid.origin_x + raster.grid.columns * raster.grid.cell_width);
      south = std::min(south, raster.grid.origin_y - raster.grid.rows * raster.grid.cell_height);
    }
  }
  grid.columns = static_cast<int>(std::ceil((east - grid.origin_x) / grid.cell_width - 1e-6));
  grid.rows = static_cast<int>(std::ceil((grid.origin_y - south) / grid.cell_height - 1e-6));
  const auto aligned = [&](const char* name) {
    std::vector<std::vector<float>> members;
    for (auto& member : rasters) members.push_back(io::resample_onto_grid(member.at(name), grid));
    return members;
  };
  json files = json::array();
  const auto write = [&](const char* file, const std::vector<std::vector<float>>& bands, const std::vector<std::string>& names) {
    std::vector<const std::vector<float>*> pointers;
    for (const auto& band : bands) pointers.push_back(&band);
    io::write_geotiff(owned(sweep.folder / file), grid, first.crs_wkt, pointers, names);
    files.push_back((sweep.folder / file).string());
  };
  // Each band is drawn too: the exceedances as probabilities (clear where no member passed the
  // threshold), the percentiles as thicknesses (clear below the first thickness threshold).
  const std::size_t members = post_folders.size();
  const std::string of_members = " (" + std::to_string(members) + " members)";
  std::vector<EnsembleMap> maps;
  const auto exceedance = [&](const char* file, const char* what, const char* unit, const std::vector<std::vector<float>>& values,
                              const std::vector<double>& thresholds) {
    std::vector<std::vector<float>> bands;
    std::vector<std::string> names;
    for (const double t : thresholds) {
      bands.push_back(post::exceedance_probability(values, t));
      names.push_back(std::string("P(") + what + " > " + format_number(t) + " " + unit + ")");
      std::string picture = fs::path(file).stem().string() + "_" + format_number(t) + unit + ".png";
      std::replace(picture.begin(), picture.end(), '/', '_');
      maps.push_back({picture, sweep.name + ": " + names.back() + of_members, names.back(), "some member above " + format_number(t) + " " + unit,
                      "clear where no member is above it", bands.back(), 0.5 / static_cast<double>(members)});
    }
    write(file, bands, names);
  };
  const std::vector<std::vector<float>> final_thickness = aligned("deposit_thickness");
  exceedance("exceedance_final_thickness.tif", "final thickness", "m", final_thickness, sweep.thickness_thresholds);
  const std::vector<std::pair<double, const char*>> percentiles = {{0.1, "p10"}, {0.5, "p50"}, {0.9, "p90"}};
  std::vector<std::vector<float>> percentile_bands;
  std::vector<std::string> percentile_names;
  const double thin = sweep.thickness_thresholds.front();
  for (const auto& [share, name] : percentiles) {
    percentile_bands.push_back(post::member_percentile(final_thickness, share));
    percentile_names.push_back(std::string(name) + " of the final thickness [m]");
    maps.push_back({std::string("thickness_") + name + ".png", sweep.name + ": " + name + " of the final thickness" + of_members,
                    percentile_names.back(), std::string(name) + " above " + format_number(thin) + " m", "", percentile_bands.back(), thin});
  }
  write("thickness_percentiles.tif", percentile_bands, percentile_names);
  std::vector<float> reached = post::exceedance_probability(final_thickness, thin);
  std::string reached_what = "final thickness";  // short: the colour bar's title
  if (with_max) {
    const std::vector<std::vector<float>> max_thickness = aligned("max_thickness");
    exceedance("exceedance_max_thickness.tif", "largest thickness over time", "m", max_thickness, sweep.thickness_thresholds);
    exceedance("exceedance_max_speed.tif", "largest speed", "m/s", aligned("max_speed"), sweep.speed_thresholds);
    reached = post::exceedance_probability(max_thickness, thin);
    reached_what = "max. thickness";
  }
  // The headline map: the probability that a place is reached (the band of the first
  // threshold, drawn under its own name in place of that band's picture).
  const std::string reached_band = with_max ? "exceedance_max_thickness_" : "exceedance_final_thickness_";
  maps.erase(std::remove_if(maps.begin(), maps.end(), [&](const EnsembleMap& m) { return m.file == reached_band + format_number(thin) + "m.png"; }),
             maps.end());
  maps.insert(maps.begin(), EnsembleMap{"probability_reached.png", sweep.name + ": probability of being reached" + of_members,
                                        "P(" + reached_what + " > " + format_number(thin) + " m)", "reached by any member", "clear where no member reached",
                                        reached, 0.5 / static_cast<double>(members)});
  write_ensemble_maps(sweep, grid, first.crs_wkt, maps);
  for (const auto& map : maps) files.push_back((sweep.folder / map.file).string());
  return {{"maps", files},
          {"members", members},
          {"grid", {{"west_m", grid.origin_x}, {"north_m", grid.origin_y}, {"cell_m", grid.cell_width}, {"columns", grid.columns}, {"rows", grid.rows}}},
          {"thickness_thresholds_m", sweep.thickness_thresholds},
          {"speed_thresholds_m_s", sweep.speed_thresholds},
          {"over_time", with_max}};
}

/// An ensemble's table beside its sweep's: members.csv, every member's values and figures, and
/// in ensemble.json the design and each parameter's Spearman rank correlation with each figure.
json gather_ensemble(const PlannedSweep& sweep, const std::vector<std::vector<json>>& records, json summary) {
  const EnsembleDesign& design = *sweep.ensemble;
  const json& rows = summary.at("rows");
  std::ostringstream csv;
  csv.precision(10);
  csv << "member,status";
  for (const auto& p : design.parameters) csv << "," << core::csv_field(p.label);
  csv << ",wall_seconds";
  for (const auto& column : sweep_columns()) csv << "," << column[0] << "_" << column[2];
  csv << "\n";
  for (std::size_t m = 0; m < rows.size(); ++m) {
    const auto failure = member_failure(records[m]);
    csv << sweep.labels[m] << "," << (failure ? failure->at("status").get<std::string>() : "ran");
    for (const json& value : sweep.member_values[m]) csv << "," << core::csv_field(value.is_string() ? value.get<std::string>() : value.dump());
    csv << "," << rows[m].at("wall_seconds").get<double>();
    for (const auto& column : sweep_columns()) {
      csv << ",";
      if (rows[m].at(column[0]).is_number()) csv << rows[m].at(column[0]).get<double>();
    }
    csv << "\n";
  }
  core::write_owned_file(sweep.folder / "members.csv", kOwner, csv.str(), "ensemble table");
  json correlations = json::object();
  for (std::size_t k = 0; k < design.parameters.size(); ++k) {
    std::vector<double> x;
    for (const auto& values : sweep.member_values) x.push_back(values[k].is_number() ? values[k].get<double>() : std::nan(""));
    json of_parameter = json::object();
    for (const auto& column : sweep_columns()) {
      std::vector<double> y;
      for (const auto& row : rows) y.push_back(row.at(column[0]).is_number() ? row.at(column[0]).get<double>() : std::nan(""));
      const double rho = spearman_rank_correlation(x, y);
      of_parameter[column[0]] = std::isfinite(rho) ? json(rho) : json(nullptr);
    }
    correlations[design.parameters[k].label] = of_parameter;
  }
  const char* sampling = design.sampling == EnsembleDesign::Sampling::latin_hypercube ? "latin_hypercube"
                         : design.sampling == EnsembleDesign::Sampling::monte_carlo   ? "monte_carlo"
                                                                                      : "grid";
  json parameters = json::array();
  for (const auto& p : design.parameters) parameters.push_back({{"target", p.target}, {"label", p.label}});
  json failures = json::array();
  for (std::size_t m = 0; m < records.size(); ++m)
    if (const auto failure = member_failure(records[m])) {
      json entry = {{"member", sweep.labels[m]}, {"status", failure->at("status")}, {"error", failure->at("error")}};
      if (entry["status"] == "failed") entry["stage"] = failure->at("name");  // a lost rank's stage is not known
      if (failure->contains("rank")) entry["rank"] = failure->at("rank");
      failures.push_back(entry);
    }
  summary["stage"] = "ensemble";
  summary["ensemble"] = {{"failed_members", failures},
                         {"sampling", sampling}, {"members", design.members}, {"seed", design.seed}, {"parameters", parameters},
                         {"rank_correlations", correlations}, {"table", (sweep.folder / "members.csv").string()},
                         {"probability_maps", write_probability_maps(sweep, records)}};
  core::write_json_file(owned(sweep.folder / "ensemble.json"), summary);
  return summary;
}

std::string relative_to(const fs::path& file, const fs::path& folder) {
  return fs::absolute(file).lexically_normal().lexically_relative(fs::absolute(folder).lexically_normal()).string();
}

std::string format_number(double v) {
  if (!std::isfinite(v)) return "—";
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, std::abs(v) >= 1e5 || (std::abs(v) < 1e-2 && v != 0) ? "%.3g" : "%.4g", v);
  return buffer;
}

/// The ensemble's part of the report: its design, the members that failed, each parameter's
/// rank correlation with the main figures, and the maps it wrote.
void write_ensemble_section(std::ostringstream& md, const json& ensemble, const fs::path& run_folder) {
  md << "\nEnsemble: " << ensemble.at("members").get<std::size_t>() << " members, " << ensemble.at("sampling").get<std::string>();
  if (ensemble.at("sampling") != "grid") md << ", seed " << ensemble.at("seed").get<std::uint64_t>();
  md << "; " << ensemble.at("failed_members").size() << " did not finish (failed, killed or lost; a rerun runs them).\n";
  for (const auto& failure : ensemble.at("failed_members"))
    md << "- " << failure.at("member").get<std::string>() << " (" << failure.at("status").get<std::string>() << "): " << failure.at("error").get<std::string>()
       << "\n";
  const std::vector<std::pair<const char*, const char*>> figures = {
      {"L_M_deposit", "L_M, main deposit"}, {"L_M", "L_M"}, {"H_M", "H_M"}, {"deposit_area", "area"}, {"peak_kinetic_energy", "peak E_k"}};
  md << "\nSpearman rank correlation of each parameter with the figures (the influence of the parameter; |rho| near 1: strong)\n\n| parameter";
  for (const auto& [key, name] : figures) md << " | " << name;
  md << " |\n|---";
  for (std::size_t k = 0; k < figures.size(); ++k) md << "|---";
  md << "|\n";
  for (const auto& [parameter, correlations] : ensemble.at("rank_correlations").items()) {
    md << "| " << parameter;
    for (const auto& [key, name] : figures)
      md << " | " << (correlations.contains(key) && correlations.at(key).is_number() ? format_number(correlations.at(key).get<double>()) : "—");
    md << " |\n";
  }
  const json& maps = ensemble.at("probability_maps").at("maps");
  if (maps.is_array()) {
    md << "\nProbability maps (GeoTIFF):";
    for (const auto& map : maps) md << " `" << relative_to(map.get<std::string>(), run_folder) << "`";
    md << "\n";
  }
}

/// report.md: what ran, the figures of every post stage with its pictures, every sweep's table.
void write_report(const Plan& plan, const json& records, const std::vector<json>& sweeps, double seconds) {
  std::ostringstream md;
  md << "# " << plan.effective.at("name").get<std::string>() << "\n\n";
  if (plan.effective.contains("description")) md << plan.effective.at("description").get<std::string>() << "\n\n";
  md << "Run by " << version_line() << " in " << format_number(seconds) << " s of wall time. The effective pipeline is `pipeline.json`, the log "
     << "`pipeline.log`; every stage's folder holds its outputs and its `<stage>.json`.\n\n";
  md << "| stage | type | status | wall time of its run [s] |\n|---|---|---|---|\n";
  for (const auto& record : records)
    md << "| " << record.at("name").get<std::string>() << " | " << record.at("stage").get<std::string>() << " | "
       << record.value("status", "") << " | " << format_number(record.value("seconds", 0.0)) << " |\n";
  for (const auto& record : records) {
    if (record.at("stage") != "post") continue;
    const json& f = record.value("figures", json::object());
    md << "\n## Runout figures (" << record.at("name").get<std::string>() << ")\n\n| figure | value |\n|---|---|\n";
    const std::vector<std::pair<std::string, std::string>> rows{{"L_M, largest displacement [m]", "/L_M_m"},
                                                                {"L_M of the main deposit [m]", "/L_M_deposit_m"},
                                                                {"H_M, largest drop [m]", "/H_M_m"},
                                                                {"equivalent friction angle atan(H_M/L_M) [deg]", "/equivalent_friction_angle_deg"},
                                                                {"Fahrböschung H/L, crown to toe", "/fahrboeschung"},
                                                                {"deposit area [m²]", "/deposit/area_m2"},
                                                                {"deposit volume [m³]", "/deposit/volume_m3"},
                                                                {"peak kinetic energy [J]", "/peak_kinetic_energy/kinetic_energy_J"},
                                                                {"time of the peak [s]", "/peak_kinetic_energy/time_s"},
                                                                {"peak speed [m/s]", "/peak_speed/speed_m_s"},
                                                                {"IoU with the surveyed outline", "/comparison/intersection_over_union"},
                                                                {"critical success index", "/comparison/critical_success_index"},
                                                                {"Hausdorff distance [m]", "/comparison/hausdorff_distance_m"}};
    for (const auto& [label, pointer] : rows)
      if (const double v = number_or_nan(f, pointer); std::isfinite(v)) md << "| " << label << " | " << format_number(v) << " |\n";
    const fs::path folder = record.at("folder").get<std::string>();
    for (const char* picture : {"deposit_map.png", "kinetic_energy.png"})
      if (fs::exists(folder / picture)) md << "\n![" << picture << "](" << relative_to(folder / picture, plan.run_folder) << ")\n";
  }
  for (const auto& sweep : sweeps) {
    md << "\n## Sweep " << sweep.at("name").get<std::string>() << "\n\n| case | wall time [s]";
    for (const auto& column : sweep_columns()) md << " | " << column[0] << " [" << column[2] << "]";
    md << " |\n|---|---";
    for (std::size_t k = 0; k < sweep_columns().size(); ++k) md << "|---";
    md << "|\n";
    for (const auto& row : sweep.at("rows")) {
      md << "| " << row.at("case").get<std::string>() << " | " << format_number(row.at("wall_seconds").get<double>());
      for (const auto& column : sweep_columns())
        md << " | " << (row.at(column[0]).is_number() ? format_number(row.at(column[0]).get<double>()) : "—");
      md << " |\n";
    }
    if (!sweep.at("reference").is_null()) {
      md << "\nAgainst the reference case (" << sweep.at("reference").get<std::string>()
         << "): relative error of L_M (of the main deposit) and H_M, and the IoU of the deposit outlines.\n\n"
         << "| case | wall time [s] | L_M error [%] | H_M error [%] | deposit IoU with the reference |\n|---|---|---|---|---|\n";
      for (const auto& row : sweep.at("rows")) {
        const auto cell = [](const json& v, double scale) { return v.is_number() ? format_number(scale * v.get<double>()) : std::string("—"); };
        md << "| " << row.at("case").get<std::string>() << " | " << format_number(row.at("wall_seconds").get<double>()) << " | "
           << cell(row.at("L_M_error"), 100.0) << " | " << cell(row.at("H_M_error"), 100.0) << " | " << cell(row.at("deposit_iou_with_reference"), 1.0)
           << " |\n";
      }
    }
    for (const auto& plot : sweep.at("plots")) md << "\n![" << fs::path(plot.get<std::string>()).filename().string() << "](" << relative_to(plot.get<std::string>(), plan.run_folder) << ")\n";
    if (sweep.contains("ensemble")) write_ensemble_section(md, sweep.at("ensemble"), plan.run_folder);
  }
  core::write_owned_file(plan.run_folder / "report.md", kOwner, md.str(), "pipeline report");
}

}  // namespace

ValidatedPipeline validate_pipeline(const PipelineRequest& request, const core::StageRegistry& registry) {
  const Plan plan = make_plan(request, registry);
  ValidatedPipeline result;
  result.effective = plan.effective;
  result.run_folder = plan.run_folder;
  for (const auto& step : plan.steps) {
    ++result.stage_count;
    if (const auto* sweep = std::get_if<PlannedSweep>(&step)) result.sweep_cases += sweep->cases.size();
  }
  return result;
}

/// Runs a member's chain in this process, stopping at the first stage that fails.
MemberOutcome run_member_here(const std::vector<PlannedStage>& chain, const PipelineRequest& request, const core::StageRegistry& registry,
                              core::Log& log, RunLog& run_log, std::map<std::string, std::string> keys, const std::string& label, int rank) {
  MemberOutcome outcome;
  outcome.rank = rank;
  for (const auto& stage : chain) {
    if (stage.pipeline_own) continue;  // run by the pipeline before the ensemble: its key is in `keys`
    try {
      run_stage(stage, registry, log, request.threads, request.force, request.share_folder, run_log, keys, label + " " + stage.name);
    } catch (const Error& e) {
      run_log.line("pipeline: " + label + " " + stage.name + ": failed, the ensemble goes on: " + e.what());
      return {MemberOutcome::Status::failed, stage.name, e.what(), rank};
    }
  }
  return outcome;
}

/// The environment of a member's process: this one's without the MPI launcher's variables, so
/// that the member's program runs on its own and does not try to join the ranks.
std::vector<std::string> member_environment() {
  std::vector<std::string> environment;
  for (char** entry = environ; *entry != nullptr; ++entry) {
    const std::string text = *entry;
    if (text.rfind("OMPI_", 0) == 0 || text.rfind("PMIX_", 0) == 0 || text.rfind("PMI_", 0) == 0) continue;
    environment.push_back(text);
  }
  return environment;
}

/// Runs member `member` of the ensemble at step `step` in a process of its own (the pipeline's
/// command with --member), waiting for it: a member that crashes or is killed costs itself.
MemberOutcome run_member_in_process(const PlannedSweep& sweep, std::size_t step, std::size_t member, const PipelineRequest& request,
                                    RunLog& run_log, const std::map<std::string, std::string>& keys, const std::string& label, int rank) {
  const fs::path& case_folder = sweep.case_folders[member];
  fs::create_directories(case_folder);
  const fs::path spec = case_folder / ".member.json", outcome_file = case_folder / ".member-outcome.json";
  std::error_code code;
  fs::remove(outcome_file, code);
  core::write_json_file(owned(spec), {{"step", step}, {"member", member}, {"keys", keys}, {"label", label}, {"rank", rank},
                               {"log", run_log.path().string()}, {"outcome", outcome_file.string()}});
  std::vector<std::string> arguments = request.member_command;
  arguments.insert(arguments.end(), {"--member", spec.string()});
  std::vector<char*> argv;
  for (auto& argument : arguments) argv.push_back(argument.data());
  argv.push_back(nullptr);
  std::vector<std::string> environment = member_environment();
  std::vector<char*> envp;
  for (auto& entry : environment) envp.push_back(entry.data());
  envp.push_back(nullptr);
  pid_t child = 0;
  // posix_spawn, not fork: nothing of this process's memory (an MPI library's registered
  // buffers, say) is copied or touched before the member's program replaces it.
  if (const int failed = posix_spawn(&child, argv.front(), nullptr, nullptr, argv.data(), envp.data()); failed != 0)
    throw Error("pipeline: " + label + ": cannot start its process '" + arguments.front() + "' (" + std::strerror(failed) + ")");
  int status = 0;
  while (waitpid(child, &status, 0) < 0)
    if (errno != EINTR) throw Error("pipeline: " + label + ": lost its process " + std::to_string(child) + " (" + std::strerror(errno) + ")");
  fs::remove(spec, code);
  if (WIFSIGNALED(status)) {
    const int signal = WTERMSIG(status);
    const std::string error = "killed: its process " + std::to_string(child) + " ended on signal " + std::to_string(signal) + " (" +
                              strsignal(signal) + (signal == SIGKILL ? ": the out-of-memory killer, a batch system's limit or a user" : "") +
                              "); a rerun runs it again";
    run_log.line("pipeline: " + label + ": " + error);
    return {MemberOutcome::Status::killed, "", error, rank};
  }
  if (fs::exists(outcome_file)) {
    const MemberOutcome outcome = outcome_from_json(core::read_json_file(outcome_file));
    fs::remove(outcome_file, code);
    return outcome;
  }
  const std::string error = "its process ended with exit code " + std::to_string(WEXITSTATUS(status)) + " before the member ran (its log says why)";
  run_log.line("pipeline: " + label + ": failed: " + error);
  return {MemberOutcome::Status::failed, "", error, rank};
}

/// Runs member `member` of the ensemble at step `step`: in a process of its own when the
/// request gives the command for one, else here.
MemberOutcome run_member(const PlannedSweep& sweep, std::size_t step, std::size_t member, const PipelineRequest& request,
                         const core::StageRegistry& registry, core::Log& log, RunLog& run_log, const std::map<std::string, std::string>& keys,
                         const std::string& label, int rank) {
  if (request.member_command.empty()) return run_member_here(sweep.cases[member], request, registry, log, run_log, keys, label, rank);
  return run_member_in_process(sweep, step, member, request, run_log, keys, label, rank);
}

/// This rank's share of an ensemble's members: it claims a member no rank has taken (its own
/// first), runs it and records how it ended, until every member is claimed.
void run_claimed_members(const PlannedSweep& sweep, std::size_t step, RankCoordination& ranks, const PipelineRequest& request,
                         const core::StageRegistry& registry, core::Log& log, RunLog& run_log, const std::map<std::string, std::string>& keys) {
  const std::string ensemble_key = "step-" + std::to_string(step);
  while (const auto claimed = ranks.claim_member(ensemble_key, sweep.same_as_pipeline)) {
    const std::size_t c = *claimed;
    const std::string label = sweep.name + " [" + std::to_string(c + 1) + "/" + std::to_string(sweep.cases.size()) + " " + sweep.labels[c] +
                              ", rank " + std::to_string(ranks.rank()) + "]";
    ranks.record_outcome(ensemble_key, c, run_member(sweep, step, c, request, registry, log, run_log, keys, label, ranks.rank()));
  }
}

/// A member's chain as the records of its stages, once `outcome` says how it ended: the stages
/// that ran are found done (reused); the one that failed, or the member killed or lost, is
/// recorded with its error and not run again (a rerun tries it).
std::vector<json> member_records(const std::vector<PlannedStage>& chain, const MemberOutcome& outcome, const core::StageRegistry& registry,
                                 core::Log& log, const PipelineRequest& request, RunLog& run_log, std::map<std::string, std::string>& keys,
                                 const std::string& label) {
  std::vector<json> stages;
  for (const auto& stage : chain) {
    const bool stopped_here = outcome.status == MemberOutcome::Status::failed ? outcome.stage == stage.name
                                                                              : outcome.status != MemberOutcome::Status::ran && !stage.pipeline_own;
    if (stopped_here) {
      if (outcome.rank != 0)
        run_log.line("pipeline: " + label + (outcome.status == MemberOutcome::Status::failed ? " " + stage.name : std::string()) + ": " +
                     status_name(outcome.status) + " on rank " + std::to_string(outcome.rank) + ": " + outcome.error);
      stages.push_back({{"name", stage.name}, {"stage", stage.type}, {"folder", stage.folder.string()}, {"status", status_name(outcome.status)},
                        {"error", outcome.error}, {"rank", outcome.rank}});
      break;
    }
    // The member's run took --force already: here its stages are only found done.
    stages.push_back(run_stage(stage, registry, log, request.threads, false, request.share_folder, run_log, keys, label + " " + stage.name));
  }
  return stages;
}

/// The cases of a sweep, or the members of an ensemble, run one after the other (an ensemble's
/// members here, or gathered from how they ended on their ranks: `outcomes`).
std::vector<std::vector<json>> run_cases(const PlannedSweep& sweep, std::size_t step, const std::vector<std::optional<MemberOutcome>>* outcomes,
                                         const PipelineRequest& request, const core::StageRegistry& registry, core::Log& log, RunLog& run_log,
                                         const std::map<std::string, std::string>& keys, const std::map<std::string, json>& stage_records) {
  std::vector<std::vector<json>> case_records;
  for (std::size_t c = 0; c < sweep.cases.size(); ++c) {
    std::map<std::string, std::string> case_keys = keys;
    std::vector<json> stages;
    const std::string case_label = sweep.name + " [" + std::to_string(c + 1) + "/" + std::to_string(sweep.cases.size()) + " " + sweep.labels[c] + "]";
    if (sweep.same_as_pipeline[c]) {
      run_log.line("pipeline: " + case_label + ": the pipeline's own stages, not run again");
      for (const auto& stage : sweep.cases[c]) {
        json record = stage_records.at(stage.name);
        record["status"] = "same as the pipeline's stage";
        stages.push_back(record);
      }
    } else if (sweep.ensemble) {
      // A member that fails or is killed is recorded with its error and the ensemble goes on;
      // a rerun reuses what finished and tries the rest again.
      const MemberOutcome outcome = outcomes ? *(*outcomes)[c] : run_member(sweep, step, c, request, registry, log, run_log, keys, case_label, 0);
      stages = member_records(sweep.cases[c], outcome, registry, log, request, run_log, case_keys, case_label);
    } else {
      for (const auto& stage : sweep.cases[c])
        stages.push_back(run_stage(stage, registry, log, request.threads, request.force && !stage.pipeline_own, request.share_folder, run_log,
                                   case_keys, case_label + " " + stage.name));
    }
    case_records.push_back(stages);
  }
  return case_records;
}

/// In a member's process (request.member_spec): the one member its spec names, with the keys
/// of the stages before it that the spec carries; how it ended goes to the spec's outcome file.
json run_one_member(const Plan& plan, const PipelineRequest& request, const core::StageRegistry& registry, core::Log& log) {
  const json spec = core::read_json_file(request.member_spec);
  const std::size_t step = spec.at("step").get<std::size_t>(), member = spec.at("member").get<std::size_t>();
  const PlannedSweep* sweep = step < plan.steps.size() ? std::get_if<PlannedSweep>(&plan.steps[step]) : nullptr;
  if (sweep == nullptr || !sweep->ensemble || member >= sweep->cases.size())
    throw ConfigError(request.member_spec.string() + ": names no member of an ensemble of " + request.file.string());
  RunLog run_log(spec.at("log").get<std::string>(), log);
  const MemberOutcome outcome = run_member_here(sweep->cases[member], request, registry, log, run_log, spec.at("keys").get<std::map<std::string, std::string>>(),
                                                spec.at("label").get<std::string>(), spec.at("rank").get<int>());
  const fs::path outcome_file = spec.at("outcome").get<std::string>();
  core::write_owned_file(outcome_file, kOwner, outcome_to_json(outcome).dump(2) + "\n", "member outcome");
  return outcome_to_json(outcome);
}

/// Every folder the plan writes into: the run folder, the stages', the sweeps' and their cases'.
std::vector<fs::path> planned_folders(const Plan& plan) {
  std::vector<fs::path> folders{plan.run_folder};
  for (const auto& step : plan.steps) {
    if (const auto* stage = std::get_if<PlannedStage>(&step)) {
      folders.push_back(stage->folder);
      continue;
    }
    const auto& sweep = std::get<PlannedSweep>(step);
    folders.push_back(sweep.folder);
    folders.insert(folders.end(), sweep.case_folders.begin(), sweep.case_folders.end());
    for (const auto& stages : sweep.cases)
      for (const auto& stage : stages)
        if (!stage.pipeline_own) folders.push_back(stage.folder);
  }
  return folders;
}

/// Readies the run folder before anything runs: creates it, takes its lock (held for the run),
/// and refuses a run whose folders hold files runout did not write (unless the request shares
/// them) or whose pipeline file is one this run writes.
/// \throws InputDataError naming the folder and a file.
void claim_run_folders(const Plan& plan, const PipelineRequest& request, core::Log& log, std::optional<core::FolderLock>& lock) {
  std::error_code code;
  fs::create_directories(plan.run_folder, code);
  if (code) throw InputDataError("output '" + plan.run_folder.string() + "': cannot create folder (" + code.message() + ")");
  for (const char* name : {"pipeline.json", "report.md", "pipeline.log"})
    if (core::same_file(request.file, plan.run_folder / name))
      throw InputDataError("pipeline '" + request.file.string() + "': is the " + name +
                           " this run writes into its run folder; copy it elsewhere to run it");
  std::string stale_note;
  lock.emplace(plan.run_folder, "runout pipeline run " + request.file.string(), &stale_note);
  if (!stale_note.empty()) log.warning(stale_note);
  if (!request.share_folder)
    for (const auto& folder : planned_folders(plan)) core::refuse_foreign_files(folder);
}

json run_pipeline(const PipelineRequest& request, const core::StageRegistry& registry, core::Log& log) {
  const auto start = Clock::now();
  const Plan plan = make_plan(request, registry);
  if (!request.member_spec.empty()) return run_one_member(plan, request, registry, log);
  const int rank = request.processes ? request.processes->rank() : 0;
  const bool spread = request.processes && request.processes->size() > 1;
  std::optional<core::FolderLock> lock;
  if (rank == 0) claim_run_folders(plan, request, log, lock);
  if (rank == 0) core::write_json_file(owned(plan.run_folder / "pipeline.json"), plan.effective);
  RunLog run_log(plan.run_folder / (rank == 0 ? std::string("pipeline.log") : "pipeline.rank-" + std::to_string(rank) + ".log"), log);
  run_log.line("pipeline: " + plan.effective.at("name").get<std::string>() + " into " + plan.run_folder.string() + " (" + version_line() + ")");
  // Spread over ranks, they work together through files in the run folder, not through MPI: a
  // rank that dies costs the member it was running and stops no other.
  std::optional<RankCoordination> ranks;
  if (spread) ranks.emplace(plan.run_folder, request.processes->run_id(), rank, request.processes->size(), request.lost_rank_after_s);
  std::map<std::string, std::string> keys;
  json records = json::array();
  std::map<std::string, json> stage_records;  // of the pipeline's own stages, by name
  std::vector<json> sweeps;
  // A stop asked for (SIGINT, SIGTERM) ends the run at the next point that checks, with a line
  // in the log saying where and that a rerun goes on from there.
  try {
    for (std::size_t step_index = 0; step_index < plan.steps.size(); ++step_index) {
      const auto& step = plan.steps[step_index];
      if (const auto* stage = std::get_if<PlannedStage>(&step)) {
        // Spread over ranks, rank 0 runs the stage and the others, once it is done, find it done
        // (reused), which gives them its key for the members after it. An error on rank 0 stops
        // every rank (the app's MPI_Abort).
        if (spread && rank != 0) ranks->wait_for_step(step_index);
        // (--force is rank 0's to act on: the others only pick up the stage's key.)
        records.push_back(
            run_stage(*stage, registry, log, request.threads, request.force && rank == 0, request.share_folder, run_log, keys, stage->name));
        if (spread && rank == 0) ranks->mark_step_done(step_index);
        stage_records[stage->name] = records.back();
        continue;
      }
      const PlannedSweep& sweep = std::get<PlannedSweep>(step);
      const auto sweep_start = Clock::now();
      std::vector<std::optional<MemberOutcome>> outcomes;
      if (spread && sweep.ensemble) {
        run_claimed_members(sweep, step_index, *ranks, request, registry, log, run_log, keys);
        if (rank == 0)
          outcomes = ranks->wait_for_members("step-" + std::to_string(step_index), sweep.same_as_pipeline, [&](const std::string& what) { run_log.line("pipeline: " + sweep.name + ": " + what); });
      }
      if (spread && rank != 0) continue;  // rank 0 runs sweeps and gathers the ensemble's members
      const auto case_records = run_cases(sweep, step_index, spread && sweep.ensemble ? &outcomes : nullptr, request, registry, log, run_log, keys, stage_records);
      sweeps.push_back(sweep.ensemble ? gather_ensemble(sweep, case_records, gather_sweep(sweep, case_records)) : gather_sweep(sweep, case_records));
      if (sweep.ensemble && !sweeps.back()["ensemble"]["failed_members"].empty())
        run_log.line("pipeline: " + sweep.name + ": " + std::to_string(sweeps.back()["ensemble"]["failed_members"].size()) + " of " +
                     std::to_string(sweep.cases.size()) + " members failed or were lost (ensemble.json lists why); a rerun tries them again");
      records.push_back({{"name", sweep.name}, {"stage", sweep.ensemble ? ensemble_type : sweep_type}, {"folder", sweep.folder.string()}, {"status", "ran"},
                         {"seconds", std::chrono::duration<double>(Clock::now() - sweep_start).count()}});
    }
  } catch (const Interrupted& stop) {
    run_log.line("pipeline: stopped: " + std::string(stop.what()));
    throw;
  }
  const double seconds = std::chrono::duration<double>(Clock::now() - start).count();
  if (spread && rank != 0) {
    run_log.line("pipeline: rank " + std::to_string(rank) + " done in " + std::to_string(seconds) + " s; rank 0 gathers");
    // Waiting here, not in MPI_Finalize, which a lost rank would hold up for ever.
    if (!ranks->wait_for_run_end()) request.processes->leave_without_finalize();
    return {{"rank", rank}, {"seconds", seconds}};
  }
  write_report(plan, records, sweeps, seconds);
  json effective = plan.effective;
  effective["run"] = {{"stages", records}, {"seconds", seconds}, {"report", (plan.run_folder / "report.md").string()}};
  core::write_json_file(owned(plan.run_folder / "pipeline.json"), effective);
  run_log.line("pipeline: done in " + std::to_string(seconds) + " s; report " + (plan.run_folder / "report.md").string());
  if (spread) {
    ranks->mark_run_done();
    if (!ranks->lost_ranks().empty()) request.processes->leave_without_finalize();
  }
  return effective["run"];
}

}  // namespace runout::pipeline
