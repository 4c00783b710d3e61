#pragma once
/// \file
/// Reading configuration JSON with errors that name the file and position, and writing
/// summaries (`<stage>.json`) atomically.

#include <filesystem>
#include <optional>
#include <string>
#include <utility>
#include <vector>
#include <nlohmann/json.hpp>

namespace runout::core {

/// Parses a JSON file. \throws InputDataError naming the file (missing, unreadable, or the
/// byte offset of a syntax error).
nlohmann::json read_json_file(const std::filesystem::path& path);

/// Parses JSON text given on a command line (a `--set` value); nothing if it is not JSON.
/// \throws InputDataError naming `what` if it nests deeper than a configuration can.
std::optional<nlohmann::json> parse_json_text(const std::string& text, const std::string& what);

/// `text` cut to its first `most` characters with the full length said, for an error message
/// that quotes what the user gave (a one-line error stays one line, not megabytes).
std::string abbreviated(const std::string& text, std::size_t most = 160);

/// Replaces every {"$include": "file.json"} object of `value` by the file's content
/// (recursively, at most 8 deep), with an optional "$patch" (RFC 7386 merge patch) applied, so
/// that one material table serves every configuration. File names are as given (relative to the
/// working folder, as every path of a configuration).
/// \throws ConfigError for a malformed include, InputDataError for a missing file.
nlohmann::json resolve_includes(const nlohmann::json& value, const std::string& where, int depth = 0);

/// The value at a dotted path ("materials.0.parameters.dilatancy") inside `root`, created if
/// the last step is missing. \throws ConfigError naming `where` if an inner step does not
/// exist or indexes past an array.
nlohmann::json& json_at_path(nlohmann::json& root, const std::string& path, const std::string& where);

/// The scalar members of the object `parameters` as (PREFIX + name, text) pairs, for a raster's
/// provenance metadata: numbers and booleans as JSON writes them, strings as they are; file paths
/// (strings with a '/') and structured values left out (paths name one machine's folders).
std::vector<std::pair<std::string, std::string>> scalar_items(const nlohmann::json& parameters, const std::string& prefix);

/// A stage's raster provenance: ("stage", `stage`), then scalar_items(parameters, stage + ".").
std::vector<std::pair<std::string, std::string>> stage_provenance(const std::string& stage, const nlohmann::json& parameters);

/// Writes `value` as indented JSON to `path` (the caller stages it through an OutputFolder).
/// \throws Error if the file cannot be written.
void write_json_file(const std::filesystem::path& path, const nlohmann::json& value);

}  // namespace runout::core
