#include "runout/core/output_folder.hpp"

#include <fcntl.h>
#include <signal.h>
#include <sys/file.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <fstream>
#include <system_error>

#include "runout/core/error.hpp"
#include "runout/core/files.hpp"
#include "runout/core/log.hpp"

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

/// One published file and the digest of its content (empty while a publication is under way,
/// and for a file claimed by name: claim_file).
struct ManifestEntry {
  std::string name, digest;
};

/// A manifest's lines, `NAME` or `NAME<TAB>DIGEST`.
std::vector<ManifestEntry> read_manifest_file(const fs::path& path) {
  std::vector<ManifestEntry> entries;
  std::ifstream in(path);
  for (std::string line; std::getline(in, line);) {
    const auto tab = line.find('\t');
    ManifestEntry entry{line.substr(0, tab), tab == std::string::npos ? std::string() : line.substr(tab + 1)};
    if (plain_name(entry.name)) entries.push_back(std::move(entry));
  }
  return entries;
}

std::vector<ManifestEntry> read_manifest(const fs::path& folder, const std::string& owner) {
  return read_manifest_file(folder / OutputFolder::manifest_name(owner));
}

bool is_manifest(const std::string& name) { return name.rfind(OutputFolder::kManifest, 0) == 0; }

/// Every name any manifest in `folder` lists, of any owner.
std::vector<std::string> names_runout_wrote(const fs::path& folder) {
  std::vector<std::string> names;
  std::error_code code;
  for (const auto& entry : fs::directory_iterator(folder, code)) {
    const std::string name = entry.path().filename().string();
    if (!is_manifest(name) || staging_process(name) > 0) continue;
    for (const auto& listed : read_manifest_file(entry.path())) names.push_back(listed.name);
  }
  std::sort(names.begin(), names.end());
  return names;
}

bool listed(const std::vector<std::string>& sorted_names, const std::string& name) {
  return std::binary_search(sorted_names.begin(), sorted_names.end(), name);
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

/// Writes `owner`'s manifest under a temporary name and renames it, so it is whole or absent.
void write_manifest(const fs::path& folder, const std::string& owner, const std::vector<ManifestEntry>& entries) {
  const std::string name = OutputFolder::manifest_name(owner);
  const fs::path path = folder / name;
  const fs::path partial = folder / staged_name(name);
  write_file(partial, manifest_text(entries), "list of published files");
  std::error_code code;
  fs::rename(partial, path, code);
  if (code) throw Error("output '" + path.string() + "': cannot finalise (" + code.message() + ")");
}

/// Removes an earlier publication's file that this one does not write again, if it still
/// holds what was published (a file edited since is no longer only runout's: it stays).
void remove_stale_file(const fs::path& path, const std::string& digest) {
  std::error_code code;
  if (!fs::is_regular_file(fs::symlink_status(path, code))) return;
  if (!digest.empty()) {
    try {
      if (hex(file_digest(path)) != digest) return;
    } catch (const Error&) {
      return;
    }
  }
  fs::remove(path, code);
  if (code) throw Error("output '" + path.string() + "': cannot remove the earlier run's file (" + code.message() + ")");
}

/// Whether `name` is runout's bookkeeping rather than an output: a manifest, the lock (or the
/// lock being made), a staged or partial file.
bool is_bookkeeping(const std::string& name, const std::vector<std::string>& sorted_listed) {
  if (is_manifest(name) || staging_process(name) > 0) return true;
  if (name.rfind(FolderLock::kName, 0) == 0) return true;
  const std::string partial = ".partial";  // write_file_whole's NAME.partial, of a listed NAME
  return name.size() > partial.size() && name.compare(name.size() - partial.size(), partial.size(), partial) == 0 &&
         listed(sorted_listed, name.substr(0, name.size() - partial.size()));
}

}  // namespace

std::string OutputFolder::manifest_name(const std::string& owner) { return owner.empty() ? kManifest : std::string(kManifest) + "." + owner; }

void OutputFolder::adopt_earlier_manifest(const fs::path& folder, const std::string& owner) {
  std::error_code code;
  const fs::path earlier = folder / kManifest, own = folder / manifest_name(owner);
  if (owner.empty() || fs::exists(own, code) || !fs::is_regular_file(earlier, code)) return;
  const std::vector<ManifestEntry> entries = read_manifest_file(earlier);
  if (std::none_of(entries.begin(), entries.end(), [&](const ManifestEntry& e) { return e.name == owner + ".json"; })) return;
  fs::rename(earlier, own, code);
  if (code) throw Error("output '" + earlier.string() + "': cannot adopt it as " + own.filename().string() + " (" + code.message() + ")");
}

bool same_file(const fs::path& a, const fs::path& b) {
  std::error_code code;
  const bool same = fs::equivalent(a, b, code);
  return !code && same;
}

std::vector<std::string> foreign_files(const fs::path& folder) {
  std::vector<std::string> foreign;
  std::error_code code;
  if (!fs::is_directory(folder, code)) return foreign;
  const std::vector<std::string> runout_wrote = names_runout_wrote(folder);
  for (const auto& entry : fs::directory_iterator(folder, code)) {
    if (fs::is_directory(fs::symlink_status(entry.path(), code))) continue;
    const std::string name = entry.path().filename().string();
    if (!listed(runout_wrote, name) && !is_bookkeeping(name, runout_wrote)) foreign.push_back(name);
  }
  std::sort(foreign.begin(), foreign.end());
  return foreign;
}

void refuse_foreign_files(const fs::path& folder) {
  const std::vector<std::string> foreign = foreign_files(folder);
  if (foreign.empty()) return;
  const std::string others = foreign.size() > 1 ? " and " + std::to_string(foreign.size() - 1) + " other files" : "";
  throw InputDataError("output '" + folder.string() + "': holds '" + foreign.front() + "'" + others +
                       ", which runout did not write; give a new or empty folder, or --share-folder to write beside them "
                       "(they are never touched)");
}

namespace {

/// Adds `name` to `owner`'s manifest in `folder` (refusing a file there that runout did not
/// write unless `adopt`).
void add_to_manifest(const fs::path& folder, const std::string& owner, const std::string& name, bool adopt) {
  // Several processes claim files in one folder at once (the ranks' logs, the members' specs
  // in the run folder): the manifest's read, change and rewrite under an advisory lock, or one
  // claim overwrites another's.
  const fs::path lock_path = folder / (OutputFolder::manifest_name(owner) + ".lock");
  const int lock = ::open(lock_path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (lock < 0) throw Error("output '" + lock_path.string() + "': cannot open (" + std::strerror(errno) + ")");
  while (::flock(lock, LOCK_EX) != 0 && errno == EINTR) {
  }
  struct Unlock {
    int fd;
    ~Unlock() { ::close(fd); }  // closing releases the flock
  } unlock{lock};
  std::vector<ManifestEntry> entries = read_manifest(folder, owner);
  if (std::any_of(entries.begin(), entries.end(), [&](const ManifestEntry& e) { return e.name == name; })) return;
  std::error_code code;
  if (!adopt && fs::exists(fs::symlink_status(folder / name, code)) && !listed(names_runout_wrote(folder), name))
    throw InputDataError("output '" + (folder / name).string() + "': a file runout did not write is in the way (move it, or choose another folder)");
  entries.push_back({name, ""});
  write_manifest(folder, owner, entries);
}

}  // namespace

void claim_file(const fs::path& folder, const std::string& owner, const std::string& name) { add_to_manifest(folder, owner, name, false); }

void adopt_file(const fs::path& folder, const std::string& owner, const std::string& name) { add_to_manifest(folder, owner, name, true); }

void write_owned_file(const fs::path& path, const std::string& owner, std::string_view bytes, const std::string& what) {
  claim_file(path.parent_path().empty() ? fs::path(".") : path.parent_path(), owner, path.filename().string());
  write_file_whole(path, bytes, what);
}

OutputFolder::OutputFolder(fs::path folder, OutputRules rules) : folder_(std::move(folder)), rules_(std::move(rules)) {
  std::error_code code;
  if (fs::exists(folder_, code)) {
    if (!fs::is_directory(folder_, code))
      throw InputDataError("output '" + folder_.string() + "': exists and is not a folder");
  } else {
    // Remember the first missing ancestor too, so a failed run leaves no empty folders behind.
    if (!fs::create_directories(folder_, code) || code)
      throw InputDataError("output '" + folder_.string() + "': cannot create folder (" + code.message() + ")");
    created_folder_ = true;
  }
  std::string stale_note;
  lock_.emplace(folder_, rules_.owner.empty() ? "runout" : "runout " + rules_.owner, &stale_note);
  if (!stale_note.empty() && rules_.log != nullptr) rules_.log->warning(stale_note);
  if (created_folder_) return;
  adopt_earlier_manifest(folder_, rules_.owner);
  if (!rules_.share_folder) refuse_foreign_files(folder_);
  // An input that this owner published here would be replaced or removed by this publication.
  for (const auto& entry : read_manifest(folder_, rules_.owner))
    for (const auto& input : rules_.inputs)
      if (same_file(folder_ / entry.name, input))
        throw InputDataError("output '" + folder_.string() + "': its " + entry.name + " is an input of this run ('" + input.string() +
                             "'), which this run would replace; write into another folder");
  // A killed run's staged files: never renamed, never to be.
  for (const auto& entry : fs::directory_iterator(folder_, code)) {
    const pid_t owner = staging_process(entry.path().filename().string());
    if (owner > 0 && owner != getpid() && kill(owner, 0) != 0 && errno == ESRCH) {
      std::error_code ignored;
      fs::remove(entry.path(), ignored);
    }
  }
}

OutputFolder::~OutputFolder() {
  if (committed_) return;
  std::error_code code;
  for (const auto& name : file_names_) fs::remove(folder_ / staged_name(name), code);
  lock_.reset();
  if (created_folder_ && fs::is_empty(folder_, code)) fs::remove(folder_, code);
}

fs::path OutputFolder::stage(const std::string& file_name) {
  for (const auto& name : file_names_)
    if (name == file_name) return folder_ / staged_name(file_name);
  for (const auto& input : rules_.inputs)
    if (same_file(folder_ / file_name, input))
      throw InputDataError("output '" + (folder_ / file_name).string() + "': is an input of this run ('" + input.string() +
                           "'); write into another folder");
  file_names_.push_back(file_name);
  return folder_ / staged_name(file_name);
}

void OutputFolder::commit() {
  std::error_code code;
  for (const auto& name : file_names_)
    if (!fs::exists(folder_ / staged_name(name), code))
      throw Error("output '" + (folder_ / name).string() + "': its staged file is missing");
  const std::vector<ManifestEntry> previous_entries = read_manifest(folder_, rules_.owner);
  const std::vector<std::string> previous = names_of(previous_entries);
  // Nothing is touched while a file this run would replace is not runout's.
  const std::vector<std::string> runout_wrote = names_runout_wrote(folder_);
  for (const auto& name : file_names_)
    if (fs::exists(fs::symlink_status(folder_ / name, code)) && !listed(runout_wrote, name))
      throw Error("output '" + (folder_ / name).string() + "': a file runout did not write is in the way (move it, or choose another folder)");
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
  std::vector<ManifestEntry> both = previous_entries;
  for (const auto& name : file_names_)
    if (std::find(previous.begin(), previous.end(), name) == previous.end()) both.push_back({name, ""});
  write_manifest(folder_, rules_.owner, both);
  if (!file_names_.empty()) {
    fs::remove(folder_ / file_names_.back(), code);
    if (code) throw Error("output '" + (folder_ / file_names_.back()).string() + "': cannot remove the earlier run's file (" + code.message() + ")");
  }
  for (const auto& entry : previous_entries)
    if (!is_new(entry.name)) remove_stale_file(folder_ / entry.name, entry.digest);
  for (const auto& name : file_names_) {
    fs::rename(folder_ / staged_name(name), folder_ / name, code);
    if (code) throw Error("output '" + (folder_ / name).string() + "': cannot finalise (" + code.message() + ")");
  }
  write_manifest(folder_, rules_.owner, published);
  committed_ = true;
}

std::optional<std::string> OutputFolder::published_digest(const fs::path& folder, const std::string& owner, std::string* why_not,
                                                          Verify verify) {
  const auto say = [&](const std::string& reason) -> std::optional<std::string> {
    if (why_not != nullptr) *why_not = reason;
    return std::nullopt;
  };
  std::error_code code;
  if (!fs::is_regular_file(folder / manifest_name(owner), code)) return say("it holds no list of published files");
  const std::vector<ManifestEntry> entries = read_manifest(folder, owner);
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
