#include "runout/pipeline/rank_coordination.hpp"

#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <fstream>
#include <iterator>
#include <sstream>

#include <nlohmann/json.hpp>

#include "runout/core/error.hpp"
#include "runout/core/files.hpp"
#include "runout/core/json_file.hpp"

namespace runout::pipeline {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

std::string host_name() {
  char name[256] = {};
  if (gethostname(name, sizeof name - 1) != 0) return "unknown host";
  return name;
}

/// The whole file, or "" when it is not there (yet). Opening it again each time is what makes
/// NFS fetch its current content (close-to-open consistency).
std::string read_text(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  return in ? std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>()) : std::string();
}

}  // namespace

const char* status_name(MemberOutcome::Status status) {
  switch (status) {
    case MemberOutcome::Status::ran: return "ran";
    case MemberOutcome::Status::failed: return "failed";
    case MemberOutcome::Status::killed: return "killed";
    case MemberOutcome::Status::lost: return "lost";
  }
  return "ran";
}

json outcome_to_json(const MemberOutcome& outcome) {
  return {{"status", status_name(outcome.status)}, {"stage", outcome.stage}, {"error", outcome.error}, {"rank", outcome.rank}};
}

MemberOutcome outcome_from_json(const json& record) {
  try {
    MemberOutcome outcome{MemberOutcome::Status::ran, record.at("stage").get<std::string>(), record.at("error").get<std::string>(),
                          record.at("rank").get<int>()};
    const std::string name = record.at("status").get<std::string>();
    for (const auto status : {MemberOutcome::Status::ran, MemberOutcome::Status::failed, MemberOutcome::Status::killed, MemberOutcome::Status::lost})
      if (name == status_name(status)) {
        outcome.status = status;
        return outcome;
      }
  } catch (const json::exception&) {
  }
  throw Error("pipeline: " + core::abbreviated(record.dump()) + " is no member outcome");
}

RankCoordination::RankCoordination(const fs::path& run_folder, const std::string& run_id, int rank, int size, double lost_after_s)
    : folder_(run_folder / ".ranks" / run_id), rank_(rank), size_(size), lost_after_s_(lost_after_s) {
  if (!(lost_after_s > 0)) throw ConfigError("pipeline: the time after which a silent rank counts as lost must be positive");
  poll_interval_ = std::chrono::duration<double>(std::min(0.2, lost_after_s / 10));
  std::error_code code;
  fs::create_directories(folder_, code);
  if (code) throw Error("pipeline: cannot create the ranks' folder '" + folder_.string() + "' (" + code.message() + ")");
  if (rank_ == 0)
    for (const auto& entry : fs::directory_iterator(folder_.parent_path()))
      if (entry.path().filename() != folder_.filename()) fs::remove_all(entry.path(), code);  // an earlier run's
  beat();  // the first beat is there before this rank claims anything
  heartbeat_ = std::thread([this] {
    std::unique_lock<std::mutex> lock(mutex_);
    const auto interval = std::chrono::duration<double>(lost_after_s_ / 5);
    while (!stop_signal_.wait_for(lock, interval, [this] { return stopping_; })) {
      try {
        beat();
      } catch (const Error&) {
        // A file system that fails for a moment: the next beat tries again, and a rank that
        // cannot beat for lost_after_s counts as lost, which is what it then is to the others.
      }
    }
  });
}

RankCoordination::~RankCoordination() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stopping_ = true;
  }
  stop_signal_.notify_all();
  heartbeat_.join();
}

void RankCoordination::beat() {
  const json content = {{"beat", ++beats_}, {"rank", rank_}, {"host", host_name()}, {"process", static_cast<long>(getpid())}};
  core::write_file_whole(folder_ / ("rank-" + std::to_string(rank_) + ".beat"), content.dump() + "\n", "rank heartbeat");
}

std::string RankCoordination::why_lost(int rank) {
  const std::string content = read_text(folder_ / ("rank-" + std::to_string(rank) + ".beat"));
  const auto now = Clock::now();
  auto found = seen_beats_.find(rank);
  if (found == seen_beats_.end() || found->second.content != content) {
    seen_beats_[rank] = {content, now};
    return "";
  }
  const double silent = std::chrono::duration<double>(now - found->second.changed).count();
  if (silent <= lost_after_s_) return "";
  std::string who = "rank " + std::to_string(rank);
  try {
    const json beat = json::parse(content);
    who += " (host " + beat.at("host").get<std::string>() + ", process " + std::to_string(beat.at("process").get<long>()) + ")";
  } catch (const json::exception&) {
  }
  lost_ranks_.insert(rank);
  std::ostringstream message;
  message << who << " stopped: its heartbeat did not change for " << silent << " s (more than the " << lost_after_s_ << " s allowed)";
  return message.str();
}

fs::path RankCoordination::member_file(const std::string& ensemble, std::size_t member, const char* kind) const {
  return folder_ / ensemble / (std::string(kind) + "-" + std::to_string(member));
}

void RankCoordination::mark_step_done(std::size_t step) const {
  core::write_file_whole(folder_ / ("step-" + std::to_string(step) + ".done"), "done\n", "pipeline step marker");
}

void RankCoordination::wait_for_step(std::size_t step) {
  const fs::path marker = folder_ / ("step-" + std::to_string(step) + ".done");
  while (!fs::exists(marker)) {
    const std::string lost = why_lost(0);
    if (!lost.empty()) throw Error("pipeline: rank " + std::to_string(rank_) + " waited for step " + std::to_string(step + 1) + " in vain: " + lost);
    std::this_thread::sleep_for(poll_interval_);
  }
}

std::optional<std::size_t> RankCoordination::claim_member(const std::string& ensemble, const std::vector<bool>& skip) {
  std::error_code code;
  fs::create_directories(folder_ / ensemble, code);
  if (code) throw Error("pipeline: cannot create '" + (folder_ / ensemble).string() + "' (" + code.message() + ")");
  // This rank's order: its own members (m = rank mod size), then every member by number. A
  // member once claimed stays claimed, so the order is walked once.
  const std::size_t count = skip.size(), ranks = static_cast<std::size_t>(size_), own = static_cast<std::size_t>(rank_);
  std::size_t& cursor = claim_cursor_[ensemble];
  const std::size_t own_count = own < count ? (count - own + ranks - 1) / ranks : 0;
  for (; cursor < own_count + count; ++cursor) {
    const std::size_t member = cursor < own_count ? own + cursor * ranks : cursor - own_count;
    if (skip[member]) continue;
    const fs::path claim = member_file(ensemble, member, "claim");
    // The claim is written whole under this rank's own name, then linked to the member's name:
    // of the ranks that try, exactly one link succeeds (atomic also on NFS), and a reader never
    // sees a claim without its rank.
    const fs::path mine = claim.string() + ".rank-" + std::to_string(rank_);
    core::write_file(mine, json{{"rank", rank_}, {"host", host_name()}, {"process", static_cast<long>(getpid())}}.dump() + "\n", "member claim");
    const int linked = ::link(mine.c_str(), claim.c_str());
    const int link_error = errno;
    fs::remove(mine, code);
    if (linked != 0) {
      if (link_error == EEXIST) continue;
      throw Error("pipeline: cannot claim member " + std::to_string(member) + " ('" + claim.string() + "': " + std::strerror(link_error) + ")");
    }
    ++cursor;
    return member;
  }
  return std::nullopt;
}

void RankCoordination::record_outcome(const std::string& ensemble, std::size_t member, const MemberOutcome& outcome) const {
  core::write_file_whole(member_file(ensemble, member, "outcome"), outcome_to_json(outcome).dump() + "\n", "member outcome");
}

std::vector<std::optional<MemberOutcome>> RankCoordination::wait_for_members(const std::string& ensemble, const std::vector<bool>& skip,
                                                                             const std::function<void(const std::string&)>& note) {
  std::vector<std::optional<MemberOutcome>> outcomes(skip.size());
  bool noted = false;
  for (;;) {
    std::size_t waiting = 0;
    for (std::size_t m = 0; m < skip.size(); ++m) {
      if (skip[m] || outcomes[m]) continue;
      const std::string text = read_text(member_file(ensemble, m, "outcome"));
      if (!text.empty()) {  // written whole (renamed into place)
        outcomes[m] = outcome_from_json(json::parse(text));
        continue;
      }
      const std::string claim = read_text(member_file(ensemble, m, "claim"));
      if (claim.empty()) {  // not claimed: cannot be once rank 0 has claimed what it could, but wait rather than guess
        ++waiting;
        continue;
      }
      const int rank = json::parse(claim).at("rank").get<int>();
      const std::string lost = why_lost(rank);
      if (lost.empty()) {
        ++waiting;
        continue;
      }
      outcomes[m] = MemberOutcome{MemberOutcome::Status::lost, "", "lost: " + lost + " while it ran this member; a rerun runs it again", rank};
    }
    if (waiting == 0) return outcomes;
    if (!noted) note("waiting for " + std::to_string(waiting) + " members on the other ranks");
    noted = true;
    std::this_thread::sleep_for(poll_interval_);
  }
}

void RankCoordination::mark_run_done() const {
  core::write_file_whole(folder_ / "run.done", json{{"lost_ranks", lost_ranks_}}.dump() + "\n", "pipeline end marker");
}

bool RankCoordination::wait_for_run_end() {
  const fs::path marker = folder_ / "run.done";
  for (;;) {
    const std::string text = read_text(marker);
    if (!text.empty()) {  // written whole (renamed into place)
      const json done = json::parse(text);
      for (const int rank : done.at("lost_ranks")) lost_ranks_.insert(rank);
      return lost_ranks_.empty();
    }
    if (!why_lost(0).empty()) return false;
    std::this_thread::sleep_for(poll_interval_);
  }
}

}  // namespace runout::pipeline
