#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <fstream>
#include <system_error>

#include "runout/core/error.hpp"
#include "runout/core/output_folder.hpp"

namespace runout::core {

namespace fs = std::filesystem;

namespace {

constexpr const char* kPartial = ".partial-";

std::string staged_name(const std::string& file_name) { return "." + file_name + kPartial + std::to_string(getpid()); }

/// The process id in a staged name `.NAME.partial-PID`, or 0 if `name` is not one.
pid_t staging_process(const std::string& name) {
  const auto at = name.rfind(kPartial);
  if (name.empty() || name[0] != '.' || at == std::string::npos) return 0;
  const std::string digits = name.substr(at + std::char_traits<char>::length(kPartial));
  if (digits.empty() || digits.size() > 9 || !std::all_of(digits.begin(), digits.end(), [](char c) { return c >= '0' && c <= '9'; }))
    return 0;
  return static_cast<pid_t>(std::stol(digits));
}

/// A plain file name (no folder part), as the manifest may hold.
bool plain_name(const std::string& name) {
  return !name.empty() && name != "." && name != ".." && name.find('/') == std::string::npos;
}

std::vector<std::string> read_manifest(const fs::path& folder) {
  std::vector<std::string> names;
  std::ifstream in(folder / OutputFolder::kManifest);
  for (std::string line; std::getline(in, line);)
    if (plain_name(line)) names.push_back(line);
  return names;
}

/// Writes the manifest under a temporary name and renames it, so it is whole or absent.
void write_manifest(const fs::path& folder, const std::vector<std::string>& names) {
  const fs::path path = folder / OutputFolder::kManifest;
  const fs::path partial = folder / staged_name(OutputFolder::kManifest);
  {
    std::ofstream out(partial, std::ios::trunc);
    for (const auto& name : names) out << name << '\n';
    out.flush();
    if (!out) throw Error("output '" + path.string() + "': cannot write the list of published files");
  }
  std::error_code code;
  fs::rename(partial, path, code);
  if (code) throw Error("output '" + path.string() + "': cannot finalise (" + code.message() + ")");
}

void remove_file(const fs::path& path) {
  std::error_code code;
  if (!fs::is_regular_file(fs::symlink_status(path, code))) return;
  fs::remove(path, code);
  if (code) throw Error("output '" + path.string() + "': cannot remove the earlier run's file (" + code.message() + ")");
}

}  // namespace

OutputFolder::OutputFolder(fs::path folder) : folder_(std::move(folder)) {
  std::error_code code;
  if (fs::exists(folder_, code)) {
    if (!fs::is_directory(folder_, code))
      throw InputDataError("output '" + folder_.string() + "': exists and is not a folder");
    // A killed run's staged files: never renamed, never to be.
    for (const auto& entry : fs::directory_iterator(folder_, code)) {
      const pid_t owner = staging_process(entry.path().filename().string());
      if (owner > 0 && owner != getpid() && kill(owner, 0) != 0 && errno == ESRCH) {
        std::error_code ignored;
        fs::remove(entry.path(), ignored);
      }
    }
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
  std::error_code code;
  for (const auto& name : file_names_)
    if (!fs::exists(folder_ / staged_name(name), code))
      throw Error("output '" + (folder_ / name).string() + "': its staged file is missing");
  const std::vector<std::string> previous = read_manifest(folder_);
  const auto is_new = [&](const std::string& name) {
    return std::find(file_names_.begin(), file_names_.end(), name) != file_names_.end();
  };
  // Publishing in an order that a kill at any point leaves recoverable: first the manifest
  // names every file of both runs (so the next commit can clean up whatever is left), then
  // the summary (the last staged file) goes, so the folder no longer claims to be complete,
  // then the earlier run's files that this one does not write, then the renames with the
  // summary last, and finally the manifest names this run's files alone.
  std::vector<std::string> both = previous;
  for (const auto& name : file_names_)
    if (std::find(both.begin(), both.end(), name) == both.end()) both.push_back(name);
  write_manifest(folder_, both);
  if (!file_names_.empty()) remove_file(folder_ / file_names_.back());
  for (const auto& name : previous)
    if (!is_new(name)) remove_file(folder_ / name);
  for (const auto& name : file_names_) {
    fs::rename(folder_ / staged_name(name), folder_ / name, code);
    if (code) throw Error("output '" + (folder_ / name).string() + "': cannot finalise (" + code.message() + ")");
  }
  write_manifest(folder_, file_names_);
  committed_ = true;
}

}  // namespace runout::core
