#include "runout/core/json_file.hpp"

#include <fstream>
#include <vector>
#include <sstream>

#include "runout/core/error.hpp"
#include "runout/core/files.hpp"

namespace runout::core {

namespace {

/// Deeper than any configuration needs; a file nested 1e5 deep crashed the recursive walks
/// over it (the $include resolution, the option checks) with a stack overflow.
constexpr int kMaxJsonDepth = 64;

struct TooDeep {};

}  // namespace

nlohmann::json read_json_file(const std::filesystem::path& path) {
  std::error_code code;
  if (std::filesystem::is_directory(path, code)) throw InputDataError("'" + path.string() + "': is a folder, not a JSON file");
  // A FIFO or a device would block the read for ever, or never end.
  if (std::filesystem::exists(path, code) && !std::filesystem::is_regular_file(path, code))
    throw InputDataError("'" + path.string() + "': is not a regular file (a FIFO, a device or a socket)");
  std::ifstream stream(path);
  if (!stream) throw InputDataError("'" + path.string() + "': cannot open (missing or unreadable)");
  const auto bound_depth = [](int depth, nlohmann::json::parse_event_t, nlohmann::json&) {
    if (depth > kMaxJsonDepth) throw TooDeep{};
    return true;
  };
  try {
    return nlohmann::json::parse(stream, bound_depth);
  } catch (const TooDeep&) {
    throw InputDataError("'" + path.string() + "': nested deeper than " + std::to_string(kMaxJsonDepth) + " levels");
  } catch (const nlohmann::json::parse_error& error) {
    throw InputDataError("'" + path.string() + "': not valid JSON at byte " + std::to_string(error.byte));
  } catch (const nlohmann::json::exception& error) {
    // A number beyond double's range (1e999) and the like.
    throw InputDataError("'" + path.string() + "': not usable JSON: " + error.what());
  }
}

std::string abbreviated(const std::string& text, std::size_t most) {
  if (text.size() <= most) return text;
  return text.substr(0, most) + "... (" + std::to_string(text.size()) + " characters)";
}

std::optional<nlohmann::json> parse_json_text(const std::string& text, const std::string& what) {
  const auto bound_depth = [](int depth, nlohmann::json::parse_event_t, nlohmann::json&) {
    if (depth > kMaxJsonDepth) throw TooDeep{};
    return true;
  };
  try {
    nlohmann::json value = nlohmann::json::parse(text, bound_depth, false);
    if (value.is_discarded()) return std::nullopt;
    return value;
  } catch (const TooDeep&) {
    throw InputDataError(what + ": nested deeper than " + std::to_string(kMaxJsonDepth) + " levels");
  } catch (const nlohmann::json::exception&) {
    return std::nullopt;
  }
}

void write_json_file(const std::filesystem::path& path, const nlohmann::json& value) {
  write_file(path, value.dump(2) + "\n", "JSON file");
}

using nlohmann::json;
namespace fs = std::filesystem;

json resolve_includes(const json& value, const std::string& where, int depth) {
  if (depth > 8) throw ConfigError(where + ": $include nested deeper than 8 (a cycle?)");
  if (value.is_object()) {
    if (value.contains("$include")) {
      // {"$include": "file.json", "$patch": {...}}: the file's content with an RFC 7386 merge
      // patch applied (e.g. a material of Table 1 with reduced fluid stiffness).
      if (!value.at("$include").is_string() || value.size() > 2 || (value.size() == 2 && !value.contains("$patch")))
        throw ConfigError(where + ": {\"$include\": \"file.json\"} takes one file name and optionally \"$patch\"");
      const std::string file = value.at("$include").get<std::string>();
      if (!fs::exists(file)) throw InputDataError(where + "/$include: '" + file + "': " + not_found(file));
      json included = resolve_includes(core::read_json_file(file), file, depth + 1);
      if (value.contains("$patch")) included.merge_patch(value.at("$patch"));
      return included;
    }
    json out = json::object();
    for (const auto& [key, item] : value.items()) out[key] = resolve_includes(item, where + "/" + key, depth);
    return out;
  }
  if (value.is_array()) {
    json out = json::array();
    for (std::size_t k = 0; k < value.size(); ++k) out.push_back(resolve_includes(value[k], where + "/" + std::to_string(k), depth));
    return out;
  }
  return value;
}

json& json_at_path(json& root, const std::string& path, const std::string& where) {
  json* node = &root;
  std::stringstream steps(path);
  std::string step;
  std::vector<std::string> parts;
  while (std::getline(steps, step, '.')) parts.push_back(step);
  if (parts.empty()) throw ConfigError(where + ": empty key");
  for (std::size_t k = 0; k < parts.size(); ++k) {
    const bool last = k + 1 == parts.size();
    if (node->is_array()) {
      std::size_t index = 0;
      try {
        index = std::stoul(parts[k]);
      } catch (const std::exception&) {
        throw ConfigError(where + ": '" + parts[k] + "' must index an array");
      }
      if (index >= node->size()) throw ConfigError(where + ": index " + parts[k] + " is beyond the array's " + std::to_string(node->size()));
      node = &(*node)[index];
    } else if (node->is_object()) {
      if (!last && !node->contains(parts[k])) throw ConfigError(where + ": '" + parts[k] + "' does not exist");
      node = &(*node)[parts[k]];
    } else {
      throw ConfigError(where + ": '" + parts[k] + "' goes into a value that is neither object nor array");
    }
  }
  return *node;
}

std::vector<std::pair<std::string, std::string>> scalar_items(const nlohmann::json& parameters, const std::string& prefix) {
  std::vector<std::pair<std::string, std::string>> items;
  if (!parameters.is_object()) return items;
  for (const auto& [name, value] : parameters.items()) {
    if (value.is_number() || value.is_boolean()) items.emplace_back(prefix + name, value.dump());
    else if (value.is_string() && value.get<std::string>().find('/') == std::string::npos) items.emplace_back(prefix + name, value.get<std::string>());
  }
  return items;
}

std::vector<std::pair<std::string, std::string>> stage_provenance(const std::string& stage, const nlohmann::json& parameters) {
  std::vector<std::pair<std::string, std::string>> items{{"stage", stage}};
  const auto scalars = scalar_items(parameters, stage + ".");
  items.insert(items.end(), scalars.begin(), scalars.end());
  return items;
}

}  // namespace runout::core
