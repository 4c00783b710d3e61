#include "runout/core/json_file.hpp"

#include <fstream>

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

}  // namespace runout::core
