#pragma once
/// \file
/// Reading configuration JSON with errors that name the file and position, and writing
/// summaries (`<stage>.json`) atomically.

#include <filesystem>
#include <nlohmann/json.hpp>

namespace runout::core {

/// Parses a JSON file. \throws InputDataError naming the file (missing, unreadable, or the
/// byte offset of a syntax error).
nlohmann::json read_json_file(const std::filesystem::path& path);

/// Writes `value` as indented JSON to `path` (the caller stages it through an OutputFolder).
/// \throws Error if the file cannot be written.
void write_json_file(const std::filesystem::path& path, const nlohmann::json& value);

}  // namespace runout::core
