#pragma once
/// \file
/// How the ranks of one `pipeline run` under mpirun work together through files in the run
/// folder, which every rank sees (docs/pipelines.md, "Ensembles on MPI"). After the start no
/// rank waits on another through MPI, so a rank that dies mid-run stops no other: each rank
/// writes a heartbeat, claims an ensemble's members one at a time by creating a file no other
/// rank can also create, and records how each ended; rank 0 counts a member whose rank's
/// heartbeat stopped before it ended as lost, and gathers the rest.

#include <chrono>
#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <set>
#include <string>
#include <thread>
#include <vector>

namespace runout::pipeline {

/// How one member of an ensemble ended.
struct MemberOutcome {
  enum class Status { ran, failed, killed, lost };
  Status status = Status::ran;
  std::string stage;  ///< the stage it failed in (failed)
  std::string error;  ///< why it failed, was killed or was lost
  int rank = 0;       ///< the rank that ran it
};

/// "ran", "failed", "killed" or "lost".
const char* status_name(MemberOutcome::Status status);
/// The outcome as JSON: {"status", "stage", "error", "rank"}, and back.
/// \throws Error for JSON that is no outcome.
nlohmann::json outcome_to_json(const MemberOutcome& outcome);
MemberOutcome outcome_from_json(const nlohmann::json& record);

class RankCoordination {
 public:
  /// Joins run `run_id` (the same on every rank of the run, no other run's) in `run_folder` as
  /// `rank` of `size` and starts this rank's heartbeat, rewritten every lost_after_s / 5. A rank
  /// whose heartbeat has not changed for `lost_after_s` [s] (as this rank's clock measures it:
  /// the nodes' clocks need not agree) counts as lost. Rank 0 removes what earlier runs left.
  /// \throws Error if the folder cannot be written.
  RankCoordination(const std::filesystem::path& run_folder, const std::string& run_id, int rank, int size, double lost_after_s);
  /// Stops the heartbeat (the files stay: they say which rank ran which member).
  ~RankCoordination();
  RankCoordination(const RankCoordination&) = delete;
  RankCoordination& operator=(const RankCoordination&) = delete;

  int rank() const { return rank_; }
  int size() const { return size_; }
  /// The folder of this run's files: `<run folder>/.ranks/<run id>`.
  const std::filesystem::path& folder() const { return folder_; }

  /// Rank 0, once step `step` of the pipeline is done: the others may go on past it.
  void mark_step_done(std::size_t step) const;
  /// Until rank 0 has marked `step` done. \throws Error when rank 0 is lost first.
  void wait_for_step(std::size_t step);

  /// Claims for this rank the next member of ensemble `ensemble` (members 0 to skip.size() - 1,
  /// those with skip[m] left out) that no rank has claimed: this rank's own first (member m
  /// belongs to rank m mod size), then those the others left unclaimed. nullopt when every
  /// member is claimed.
  std::optional<std::size_t> claim_member(const std::string& ensemble, const std::vector<bool>& skip);
  /// Records how a member this rank claimed ended.
  void record_outcome(const std::string& ensemble, std::size_t member, const MemberOutcome& outcome) const;
  /// Rank 0, after claiming what it could: every member's outcome (nullopt for a skipped one),
  /// waiting for those the others run. A member whose rank is lost before it ends is `lost`.
  /// `note` hears what is being waited for, once.
  std::vector<std::optional<MemberOutcome>> wait_for_members(const std::string& ensemble, const std::vector<bool>& skip,
                                                             const std::function<void(const std::string&)>& note);

  /// Rank 0, at the end of the run: the others may stop, and are told whether a rank was lost.
  void mark_run_done() const;
  /// Ranks > 0: until rank 0 has marked the run done. False if a rank was lost (rank 0 included,
  /// if it goes silent first): then MPI_Finalize, which waits for every rank, must be left out.
  bool wait_for_run_end();
  /// The ranks this rank has found lost.
  const std::set<int>& lost_ranks() const { return lost_ranks_; }

 private:
  using Clock = std::chrono::steady_clock;
  /// Empty while `rank`'s heartbeat is alive; else why it counts as lost.
  std::string why_lost(int rank);
  std::filesystem::path member_file(const std::string& ensemble, std::size_t member, const char* kind) const;
  void beat();

  std::filesystem::path folder_;
  int rank_ = 0, size_ = 1;
  double lost_after_s_ = 120.0;
  std::chrono::duration<double> poll_interval_{0.2};
  std::uint64_t beats_ = 0;                          ///< written by beat() alone
  std::map<std::string, std::size_t> claim_cursor_;  ///< per ensemble: how far this rank's claiming order is taken
  struct SeenBeat {
    std::string content;
    Clock::time_point changed;
  };
  std::map<int, SeenBeat> seen_beats_;
  std::set<int> lost_ranks_;
  std::mutex mutex_;
  std::condition_variable stop_signal_;
  bool stopping_ = false;
  std::thread heartbeat_;
};

}  // namespace runout::pipeline
