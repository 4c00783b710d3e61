#pragma once
/// \file
/// All-or-nothing output into a folder runout shares with nobody's files but its own: a stage
/// writes every file under a temporary name and renames them all at the end, so a failed or
/// killed run never leaves a file that looks complete; it deletes or replaces only what it
/// wrote itself, never a file of the run's inputs nor one that runout did not write.
///
/// Ownership. Each writer (a stage, by its name; the pipeline) keeps its own manifest in the
/// folder, `.runout-outputs.<owner>`, naming what it published there with a digest of each
/// file's content. A publication removes what the same owner published before and does not
/// write again (a shorter run into the folder of a longer one leaves none of the longer one's
/// files to be read as its own), and only while that file still holds what was written; the
/// files of another stage in the same folder (site's rasters beside terrain's TIN, a simulate
/// run beside its post) are never touched. A folder holding a file that no manifest names (a
/// user's DEM, notes) is refused as an output unless the caller says to share it, and even then
/// such a file is never removed or replaced.
///
/// Publication order. The last file staged -- the stage's summary -- is removed first and
/// published last: a folder whose summary is there is complete, and one killed while
/// publishing is put right by the next run into it.

#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "runout/core/folder_lock.hpp"

namespace runout::core {

class Log;

/// Who writes into an output folder, and what it must leave alone.
struct OutputRules {
  /// The writer's name (the stage's), which names its manifest; empty: the manifest of
  /// releases before per-owner manifests, `.runout-outputs`.
  std::string owner;
  /// Files the run reads: never replaced or removed, wherever they lie.
  std::vector<std::filesystem::path> inputs;
  /// Write beside files runout did not write (they are still never touched).
  bool share_folder = false;
  /// Where a stale lock's removal is reported (may be null).
  Log* log = nullptr;
};

/// An output folder whose files become visible only on commit().
class OutputFolder {
 public:
  /// Creates `folder` (and parents) if it does not exist, takes its lock (folder_lock.hpp),
  /// and removes the staged files that a process no longer running left in it (a killed run's
  /// `.NAME.partial-PID`).
  /// \throws InputDataError if it exists and is not a folder, cannot be created, is in use by
  /// another run, holds a file runout did not write (unless `rules.share_folder`), or holds an
  /// input of this run that the owner's last publication wrote (this one would replace it).
  explicit OutputFolder(std::filesystem::path folder, OutputRules rules = {});
  /// Without commit(): removes every staged file, and the folder if this object created it
  /// and it is left empty.
  ~OutputFolder();
  OutputFolder(const OutputFolder&) = delete;
  OutputFolder& operator=(const OutputFolder&) = delete;

  /// Path to write `file_name` to now; it is renamed to `folder/file_name` on commit().
  /// \throws InputDataError if `folder/file_name` is an input of the run.
  std::filesystem::path stage(const std::string& file_name);
  /// Final path of `file_name` (valid after commit()).
  std::filesystem::path final_path(const std::string& file_name) const { return folder_ / file_name; }
  /// Publishes the staged files: removes what this owner's last publication here wrote and
  /// this one does not, then renames every staged file to its final name, the last staged one
  /// last.
  /// \throws Error if a staged file is missing, a file that runout did not write is in the way
  /// (before anything is touched), or a file cannot be removed or renamed.
  void commit();

  /// What published_digest() reads: every file again (`content`), or only the manifest, for
  /// a folder just published, whose digests were taken from the files as they were written.
  enum class Verify { content, manifest };
  /// The digest of what `owner`'s last publication in `folder` wrote: one value for every
  /// file its manifest names and its content, so a stage rerun by hand or a file edited since
  /// gives another value. Nothing if a file is missing, its content no longer matches the
  /// digest recorded at publication (with Verify::content), or the publication did not
  /// finish; `why_not` then says which.
  static std::optional<std::string> published_digest(const std::filesystem::path& folder, const std::string& owner,
                                                     std::string* why_not = nullptr, Verify verify = Verify::content);

  /// Names of the files staged so far, in staging order.
  const std::vector<std::string>& file_names() const { return file_names_; }
  const std::filesystem::path& folder() const { return folder_; }

  /// The manifest's file name of releases before per-owner manifests, and the stem of each
  /// owner's (`.runout-outputs.terrain`).
  static constexpr const char* kManifest = ".runout-outputs";
  /// The file name of `owner`'s manifest.
  static std::string manifest_name(const std::string& owner);
  /// A folder published by a release before per-owner manifests holds one `.runout-outputs`
  /// naming every file of the stage that wrote it: when it names `<owner>.json` and `owner`
  /// has no manifest there yet, it becomes `owner`'s (renamed, content kept), so the folder's
  /// files stay runout's and a pipeline reuses them.
  static void adopt_earlier_manifest(const std::filesystem::path& folder, const std::string& owner);

 private:
  std::filesystem::path folder_;
  OutputRules rules_;
  bool created_folder_ = false;
  bool committed_ = false;
  std::optional<FolderLock> lock_;
  std::vector<std::string> file_names_;
};

/// The files in `folder` that runout did not write: not named by any manifest there, and not
/// runout's own bookkeeping (manifests, its lock, staged and partial files). Folders inside
/// are not files and are not listed. Sorted; empty if `folder` does not exist.
std::vector<std::string> foreign_files(const std::filesystem::path& folder);

/// \throws InputDataError "output 'FOLDER': holds 'NAME', which runout did not write ..." if
/// `folder` holds such a file.
void refuse_foreign_files(const std::filesystem::path& folder);

/// Makes `folder/name` a file of `owner`'s (listed in its manifest, without a digest) before
/// it is written by other means than an OutputFolder (a pipeline's report, its log).
/// \throws InputDataError if a file of that name is there that runout did not write.
void claim_file(const std::filesystem::path& folder, const std::string& owner, const std::string& name);

/// Makes the existing `folder/name` a file of `owner`'s, as claim_file() does, for a file an
/// earlier release of runout wrote without listing it (the caller has recognised it as such).
void adopt_file(const std::filesystem::path& folder, const std::string& owner, const std::string& name);

/// claim_file(), then core::write_file_whole().
void write_owned_file(const std::filesystem::path& path, const std::string& owner, std::string_view bytes, const std::string& what);

/// Whether `a` and `b` name the same existing file (false if either does not exist).
bool same_file(const std::filesystem::path& a, const std::filesystem::path& b);

}  // namespace runout::core
