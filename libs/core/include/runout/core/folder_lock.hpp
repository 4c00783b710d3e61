#pragma once
/// \file
/// One run at a time per output folder: an advisory lock file, `.runout-lock`, holding the
/// holder's process id, host, start time and command. It is made whole and then linked into
/// place (link() fails if the name exists, atomically, on NFS too), and removed when the
/// holder ends or unwinds. A lock left by a process of this host that no longer runs (a run
/// killed with SIGKILL, a crash) is stale: it is named and taken over. A lock of another host
/// cannot be checked from here: it is refused with the way to remove it.

#include <filesystem>
#include <string>

namespace runout::core {

class FolderLock {
 public:
  /// Takes the lock of `folder`, which must exist; `holder` says what holds it ("terrain",
  /// "pipeline run demo.json"). `stale_note`, if given, receives a line when a stale lock was
  /// taken over (empty otherwise).
  /// \throws InputDataError "output 'FOLDER': in use by process PID on HOST since ... (HOLDER)".
  FolderLock(std::filesystem::path folder, const std::string& holder, std::string* stale_note = nullptr);
  /// Releases the lock (if this process still holds it).
  ~FolderLock();
  FolderLock(const FolderLock&) = delete;
  FolderLock& operator=(const FolderLock&) = delete;

  static constexpr const char* kName = ".runout-lock";

 private:
  std::filesystem::path path_;
  bool held_ = false;  ///< false where this process already held it (an outer lock of the same folder)
};

}  // namespace runout::core
