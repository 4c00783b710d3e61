#include <unistd.h>

#include <system_error>

#include "runout/core/error.hpp"
#include "runout/core/output_folder.hpp"

namespace runout::core {

namespace fs = std::filesystem;

namespace {
std::string staged_name(const std::string& file_name) {
  return "." + file_name + ".partial-" + std::to_string(getpid());
}
}  // namespace

OutputFolder::OutputFolder(fs::path folder) : folder_(std::move(folder)) {
  std::error_code code;
  if (fs::exists(folder_, code)) {
    if (!fs::is_directory(folder_, code))
      throw InputDataError("output '" + folder_.string() + "': exists and is not a folder");
    return;
  }
  // Remember the first missing ancestor too, so a failed run leaves no empty folders behind.
  if (!fs::create_directories(folder_, code) || code)
    throw InputDataError("output '" + folder_.string() + "': cannot create folder (" + code.message() + ")");
  created_folder_ = true;
}

OutputFolder::~OutputFolder() {
  if (committed_) return;
  std::error_code code;
  for (const auto& name : file_names_) fs::remove(folder_ / staged_name(name), code);
  if (created_folder_ && fs::is_empty(folder_, code)) fs::remove(folder_, code);
}

fs::path OutputFolder::stage(const std::string& file_name) {
  for (const auto& name : file_names_)
    if (name == file_name) return folder_ / staged_name(file_name);
  file_names_.push_back(file_name);
  return folder_ / staged_name(file_name);
}

void OutputFolder::commit() {
  for (const auto& name : file_names_) {
    std::error_code code;
    fs::rename(folder_ / staged_name(name), folder_ / name, code);
    if (code) throw Error("output '" + (folder_ / name).string() + "': cannot finalise (" + code.message() + ")");
  }
  committed_ = true;
}

}  // namespace runout::core
