#pragma once
/// \file
/// Reading configuration JSON with errors that name the file and position, and writing
/// summaries (`<stage>.json`) atomically.

#include <filesystem>
#include <optional>
#include <string>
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

/// Writes `value` as indented JSON to `path` (the caller stages it through an OutputFolder).
/// \throws Error if the file cannot be written.
void write_json_file(const std::filesystem::path& path, const nlohmann::json& value);

}  // namespace runout::core
