#include "runout/core/folder_lock.hpp"

#include <signal.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstring>
#include <fstream>
#include <sstream>
#include <system_error>
#include <thread>

#include "runout/core/error.hpp"
#include "runout/core/files.hpp"
#include "runout/core/log.hpp"

namespace runout::core {

namespace fs = std::filesystem;

namespace {

std::string host_name() {
  char name[256] = {};
  if (::gethostname(name, sizeof name - 1) != 0) return "unknown";
  return name;
}

/// A lock file's fields: pid, host, since, holder (one "key value" line each).
struct LockHolder {
  long pid = 0;
  std::string host, since, holder;
};

LockHolder read_holder(const fs::path& path) {
  LockHolder holder;
  std::ifstream in(path);
  for (std::string line; std::getline(in, line);) {
    const auto space = line.find(' ');
    const std::string key = line.substr(0, space), value = space == std::string::npos ? "" : line.substr(space + 1);
    if (key == "pid") holder.pid = std::strtol(value.c_str(), nullptr, 10);
    if (key == "host") holder.host = value;
    if (key == "since") holder.since = value;
    if (key == "holder") holder.holder = value;
  }
  return holder;
}

/// Whether process `pid` of this host runs: it exists and is not a zombie (a run killed a
/// moment ago whose parent has not reaped it yet holds nothing).
bool process_runs(long pid) {
  if (pid <= 0 || (::kill(static_cast<pid_t>(pid), 0) != 0 && errno == ESRCH)) return false;
  std::ifstream stat("/proc/" + std::to_string(pid) + "/stat");
  std::string line;
  if (!std::getline(stat, line)) return true;  // no /proc: trust kill()
  const auto close = line.rfind(')');  // the command may hold spaces and parentheses
  return close == std::string::npos || close + 2 >= line.size() || line[close + 2] != 'Z';
}

/// Whether `pid` still runs after a grace of up to `grace_s` [s]: a run being killed (its
/// children by PR_SET_PDEATHSIG, say) takes a moment to end and release its folder.
bool still_runs_after(long pid, double grace_s) {
  for (int waited = 0; waited < static_cast<int>(grace_s * 10.0); ++waited) {
    if (!process_runs(pid)) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  return process_runs(pid);
}

}  // namespace

FolderLock::FolderLock(fs::path folder, const std::string& holder, std::string* stale_note) : path_(folder / kName) {
  if (stale_note != nullptr) stale_note->clear();
  const std::string host = host_name();
  const fs::path mine = folder / (std::string(kName) + "." + std::to_string(::getpid()));
  write_file(mine, "pid " + std::to_string(::getpid()) + "\nhost " + host + "\nsince " + utc_timestamp() + "\nholder " + holder + "\n",
             "lock file");
  std::error_code ignored;
  bool outer = false;
  for (int attempt = 0; attempt < 3 && !held_ && !outer; ++attempt) {
    if (::link(mine.c_str(), path_.c_str()) == 0) {
      held_ = true;
      continue;
    }
    const int error = errno;
    if (error != EEXIST) {
      fs::remove(mine, ignored);
      throw InputDataError("output '" + folder.string() + "': cannot lock it (" + std::strerror(error) + ")");
    }
    const LockHolder other = read_holder(path_);
    if (other.pid == ::getpid() && other.host == host) {
      outer = true;  // an outer lock of this process: it is released there
      continue;
    }
    if (other.host == host && !still_runs_after(other.pid, 2.0)) {
      if (stale_note != nullptr)
        *stale_note = "output '" + folder.string() + "': took over the stale lock of process " + std::to_string(other.pid) +
                      " (" + other.holder + ", since " + other.since + "), which ended without releasing it";
      fs::remove(path_, ignored);
      continue;
    }
    fs::remove(mine, ignored);
    std::ostringstream message;
    message << "output '" << folder.string() << "': in use by process " << other.pid << " on " << (other.host.empty() ? "an unknown host" : other.host)
            << (other.since.empty() ? "" : " since " + other.since) << (other.holder.empty() ? "" : " (" + other.holder + ")");
    if (other.host != host) message << "; if no run is using it, remove " << path_.string();
    throw InputDataError(message.str());
  }
  fs::remove(mine, ignored);
  if (!held_ && !outer) throw InputDataError("output '" + folder.string() + "': cannot take its lock " + path_.string() + " (it keeps reappearing)");
}

FolderLock::~FolderLock() {
  if (!held_) return;
  // Only a lock that still names this process: never one another run took over.
  if (read_holder(path_).pid != ::getpid()) return;
  std::error_code ignored;
  fs::remove(path_, ignored);
}

}  // namespace runout::core
