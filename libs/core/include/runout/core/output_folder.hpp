#pragma once
/// \file
/// All-or-nothing output: a stage writes every file under a temporary name in its output
/// folder and renames them all at the end, so a failed or killed run never leaves a file that
/// looks complete.
///
/// A stage owns its folder: what an earlier run published there and this one does not write
/// is removed when this one publishes (a manifest, `.runout-outputs`, names what was
/// published), so a shorter run into the folder of a longer one leaves none of the longer
/// one's files to be read as its own. Files the manifest does not name (a user's) are never
/// touched. The last file staged -- the stage's summary -- is removed first and published
/// last: a folder whose summary is there is complete, and one killed while publishing is put
/// right by the next run into it. The manifest records a digest of each file's content, taken
/// before it is published, so a reader can tell the files are the ones this stage wrote.

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace runout::core {

/// An output folder whose files become visible only on commit().
class OutputFolder {
 public:
  /// Creates `folder` (and parents) if it does not exist, and removes the staged files that a
  /// process no longer running left in it (a killed run's `.NAME.partial-PID`).
  /// \throws InputDataError if it exists and is not a folder, or cannot be created.
  explicit OutputFolder(std::filesystem::path folder);
  /// Without commit(): removes every staged file, and the folder if this object created it
  /// and it is left empty.
  ~OutputFolder();
  OutputFolder(const OutputFolder&) = delete;
  OutputFolder& operator=(const OutputFolder&) = delete;

  /// Path to write `file_name` to now; it is renamed to `folder/file_name` on commit().
  std::filesystem::path stage(const std::string& file_name);
  /// Final path of `file_name` (valid after commit()).
  std::filesystem::path final_path(const std::string& file_name) const { return folder_ / file_name; }
  /// Publishes the staged files: removes what the last publication here wrote and this one
  /// does not, then renames every staged file to its final name, the last staged one last.
  /// \throws Error if a staged file is missing or a file cannot be removed or renamed.
  void commit();

  /// What published_digest() reads: every file again (`content`), or only the manifest, for
  /// a folder just published, whose digests were taken from the files as they were written.
  enum class Verify { content, manifest };
  /// The digest of what the last publication in `folder` wrote: one value for every file the
  /// manifest names and its content, so a stage rerun by hand or a file edited since gives
  /// another value. Nothing if a file is missing, its content no longer matches the digest
  /// recorded at publication (with Verify::content), or the publication did not finish;
  /// `why_not` then says which.
  static std::optional<std::string> published_digest(const std::filesystem::path& folder, std::string* why_not = nullptr,
                                                     Verify verify = Verify::content);

  /// Names of the files staged so far, in staging order.
  const std::vector<std::string>& file_names() const { return file_names_; }
  const std::filesystem::path& folder() const { return folder_; }

  /// The manifest's file name.
  static constexpr const char* kManifest = ".runout-outputs";

 private:
  std::filesystem::path folder_;
  bool created_folder_ = false;
  bool committed_ = false;
  std::vector<std::string> file_names_;
};

}  // namespace runout::core
