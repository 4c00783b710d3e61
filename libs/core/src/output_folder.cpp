#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <fstream>
#include <system_error>

#include "runout/core/error.hpp"
#include "runout/core/files.hpp"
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

/// One published file and the digest of its content (empty while a publication is under way).
struct ManifestEntry {
  std::string name, digest;
};

/// The manifest's lines, `NAME` or `NAME<TAB>DIGEST`.
std::vector<ManifestEntry> read_manifest(const fs::path& folder) {
  std::vector<ManifestEntry> entries;
  std::ifstream in(folder / OutputFolder::kManifest);
  for (std::string line; std::getline(in, line);) {
    const auto tab = line.find('\t');
    ManifestEntry entry{line.substr(0, tab), tab == std::string::npos ? std::string() : line.substr(tab + 1)};
    if (plain_name(entry.name)) entries.push_back(std::move(entry));
  }
  return entries;
}

std::vector<std::string> names_of(const std::vector<ManifestEntry>& entries) {
  std::vector<std::string> names;
  for (const auto& entry : entries) names.push_back(entry.name);
  return names;
}

std::string manifest_text(const std::vector<ManifestEntry>& entries) {
  std::string text;
  for (const auto& entry : entries) text += entry.name + (entry.digest.empty() ? "" : "\t" + entry.digest) + "\n";
  return text;
}

/// Writes the manifest under a temporary name and renames it, so it is whole or absent.
void write_manifest(const fs::path& folder, const std::vector<ManifestEntry>& entries) {
  const fs::path path = folder / OutputFolder::kManifest;
  const fs::path partial = folder / staged_name(OutputFolder::kManifest);
  write_file(partial, manifest_text(entries), "list of published files");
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
  const std::vector<std::string> previous = names_of(read_manifest(folder_));
  const auto is_new = [&](const std::string& name) {
    return std::find(file_names_.begin(), file_names_.end(), name) != file_names_.end();
  };
  // The digests are taken from the staged files, so they are what this run wrote.
  std::vector<ManifestEntry> published;
  for (const auto& name : file_names_) published.push_back({name, hex(file_digest(folder_ / staged_name(name)))});
  // Publishing in an order that a kill at any point leaves recoverable: first the manifest
  // names every file of both runs (so the next commit can clean up whatever is left), then
  // the summary (the last staged file) goes, so the folder no longer claims to be complete,
  // then the earlier run's files that this one does not write, then the renames with the
  // summary last, and finally the manifest names this run's files alone, with their digests.
  std::vector<ManifestEntry> both;
  for (const auto& name : previous) both.push_back({name, ""});
  for (const auto& name : file_names_)
    if (std::find(previous.begin(), previous.end(), name) == previous.end()) both.push_back({name, ""});
  write_manifest(folder_, both);
  if (!file_names_.empty()) remove_file(folder_ / file_names_.back());
  for (const auto& name : previous)
    if (!is_new(name)) remove_file(folder_ / name);
  for (const auto& name : file_names_) {
    fs::rename(folder_ / staged_name(name), folder_ / name, code);
    if (code) throw Error("output '" + (folder_ / name).string() + "': cannot finalise (" + code.message() + ")");
  }
  write_manifest(folder_, published);
  committed_ = true;
}

std::optional<std::string> OutputFolder::published_digest(const fs::path& folder, std::string* why_not, Verify verify) {
  const auto say = [&](const std::string& reason) -> std::optional<std::string> {
    if (why_not != nullptr) *why_not = reason;
    return std::nullopt;
  };
  std::error_code code;
  if (!fs::is_regular_file(folder / kManifest, code)) return say("it holds no list of published files");
  const std::vector<ManifestEntry> entries = read_manifest(folder);
  if (entries.empty()) return say("its list of published files is empty");
  for (const auto& entry : entries) {
    if (entry.digest.empty()) return say("its publication did not finish");
    const fs::path path = folder / entry.name;
    if (!fs::is_regular_file(path, code)) return say(entry.name + " is missing");
    if (verify == Verify::manifest) continue;
    try {
      if (hex(file_digest(path)) != entry.digest) return say(entry.name + " changed after it was written");
    } catch (const Error&) {
      return say(entry.name + " cannot be read");
    }
  }
  return hex(fingerprint(manifest_text(entries)));
}

}  // namespace runout::core
