#pragma once
/// \file
/// All-or-nothing output: a stage writes every file under a temporary name in its output
/// folder and renames them all at the end, so a failed or killed run never leaves a file that
/// looks complete.

#include <filesystem>
#include <string>
#include <vector>

namespace runout::core {

/// An output folder whose files become visible only on commit().
class OutputFolder {
 public:
  /// Creates `folder` (and parents) if it does not exist.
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
  /// Renames every staged file to its final name. \throws Error if a staged file is missing.
  void commit();

  /// Names of the files staged so far, in staging order.
  const std::vector<std::string>& file_names() const { return file_names_; }
  const std::filesystem::path& folder() const { return folder_; }

 private:
  std::filesystem::path folder_;
  bool created_folder_ = false;
  bool committed_ = false;
  std::vector<std::string> file_names_;
};

}  // namespace runout::core
