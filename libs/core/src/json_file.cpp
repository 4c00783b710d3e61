#include "runout/core/json_file.hpp"

#include <fstream>

#include "runout/core/error.hpp"

namespace runout::core {

nlohmann::json read_json_file(const std::filesystem::path& path) {
  std::ifstream stream(path);
  if (!stream) throw InputDataError("'" + path.string() + "': cannot open (missing or unreadable)");
  try {
    return nlohmann::json::parse(stream);
  } catch (const nlohmann::json::parse_error& error) {
    throw InputDataError("'" + path.string() + "': not valid JSON at byte " + std::to_string(error.byte));
  }
}

void write_json_file(const std::filesystem::path& path, const nlohmann::json& value) {
  std::ofstream stream(path);
  stream << value.dump(2) << '\n';
  stream.close();
  if (!stream) throw Error("'" + path.string() + "': cannot write");
}

}  // namespace runout::core
