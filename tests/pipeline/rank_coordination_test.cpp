// Ranks working together through the run folder, without MPI: every member claimed exactly
// once (also when four ranks race for them), each rank's own members first; outcomes carried
// to rank 0; a rank whose heartbeat stops counted as lost with the member it held, and the
// others' work kept, and every rank told at the end; a rank waiting for a step of a lost rank 0
// stopped with an error.

#include "runout/pipeline/rank_coordination.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <filesystem>
#include <memory>
#include <set>
#include <thread>
#include <vector>

#include "runout/core/error.hpp"
#include "support.hpp"

namespace {

using runout::pipeline::MemberOutcome;
using runout::pipeline::RankCoordination;
namespace fs = std::filesystem;

TEST(RankCoordination, ClaimsEveryMemberOnceEachRanksOwnFirst) {
  const fs::path folder = runout::test::temp_path("ranks_claims");
  fs::create_directories(folder / ".ranks" / "an-earlier-run");
  RankCoordination rank0(folder, "run", 0, 2, 60.0);
  EXPECT_FALSE(fs::exists(folder / ".ranks" / "an-earlier-run")) << "rank 0 removes what earlier runs left";
  RankCoordination rank1(folder, "run", 1, 2, 60.0);
  const std::vector<bool> skip = {false, false, true, false, false};  // member 2 is the pipeline's own
  EXPECT_EQ(rank1.claim_member("e", skip), 1u);  // its own: 1, 3
  EXPECT_EQ(rank0.claim_member("e", skip), 0u);  // its own: 0, (2), 4
  EXPECT_EQ(rank0.claim_member("e", skip), 4u);
  EXPECT_EQ(rank0.claim_member("e", skip), 3u) << "then what rank 1 left unclaimed";
  EXPECT_EQ(rank0.claim_member("e", skip), std::nullopt);
  EXPECT_EQ(rank1.claim_member("e", skip), std::nullopt) << "its member 3 was taken";
  rank0.record_outcome("e", 0, {MemberOutcome::Status::ran, "", "", 0});
  rank0.record_outcome("e", 4, {MemberOutcome::Status::ran, "", "", 0});
  rank0.record_outcome("e", 3, {MemberOutcome::Status::failed, "simulate", "simulate: a bad material", 0});
  rank1.record_outcome("e", 1, {MemberOutcome::Status::ran, "", "", 1});
  const auto outcomes = rank0.wait_for_members("e", skip, [](const std::string&) {});
  ASSERT_EQ(outcomes.size(), 5u);
  EXPECT_FALSE(outcomes[2].has_value());
  EXPECT_EQ(outcomes[1]->rank, 1);
  EXPECT_EQ(outcomes[1]->status, MemberOutcome::Status::ran);
  EXPECT_EQ(outcomes[3]->status, MemberOutcome::Status::failed);
  EXPECT_EQ(outcomes[3]->stage, "simulate");
  EXPECT_EQ(outcomes[3]->error, "simulate: a bad material");
  rank0.mark_run_done();
  EXPECT_TRUE(rank1.wait_for_run_end()) << "no rank lost: MPI_Finalize is safe";
}

TEST(RankCoordination, RacingRanksClaimEachMemberExactlyOnce) {
  const fs::path folder = runout::test::temp_path("ranks_race");
  constexpr int ranks = 4;
  constexpr std::size_t members = 300;
  std::vector<std::unique_ptr<RankCoordination>> coordinations;
  for (int r = 0; r < ranks; ++r) coordinations.push_back(std::make_unique<RankCoordination>(folder, "run", r, ranks, 60.0));
  std::vector<std::atomic<int>> claims(members);
  std::vector<std::thread> threads;
  for (int r = 0; r < ranks; ++r)
    threads.emplace_back([&, r] {
      while (const auto member = coordinations[r]->claim_member("e", std::vector<bool>(members, false))) ++claims[*member];
    });
  for (auto& thread : threads) thread.join();
  for (std::size_t m = 0; m < members; ++m) EXPECT_EQ(claims[m].load(), 1) << "member " << m;
}

TEST(RankCoordination, ARankWhoseHeartbeatStopsCostsOnlyTheMemberItHeld) {
  const fs::path folder = runout::test::temp_path("ranks_lost");
  constexpr double lost_after_s = 0.4;
  RankCoordination rank0(folder, "run", 0, 2, lost_after_s);
  const std::vector<bool> skip(4, false);
  {
    RankCoordination rank1(folder, "run", 1, 2, lost_after_s);
    EXPECT_EQ(rank1.claim_member("e", skip), 1u);
    rank1.record_outcome("e", 1, {MemberOutcome::Status::ran, "", "", 1});
    EXPECT_EQ(rank1.claim_member("e", skip), 3u);
  }  // rank 1 stops beating while it holds member 3: it died running it
  std::vector<std::size_t> mine;
  while (const auto member = rank0.claim_member("e", skip)) {
    mine.push_back(*member);
    rank0.record_outcome("e", *member, {MemberOutcome::Status::ran, "", "", 0});
  }
  EXPECT_EQ(mine, (std::vector<std::size_t>{0, 2}));
  const auto start = std::chrono::steady_clock::now();
  std::string noted;
  const auto outcomes = rank0.wait_for_members("e", skip, [&](const std::string& what) { noted = what; });
  const double waited = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  EXPECT_GE(waited, lost_after_s) << "lost only once silent for longer than allowed";
  EXPECT_LT(waited, lost_after_s + 2.0);
  EXPECT_EQ(noted, "waiting for 1 members on the other ranks");
  EXPECT_EQ(outcomes[1]->status, MemberOutcome::Status::ran) << "what rank 1 finished before it died is kept";
  EXPECT_EQ(outcomes[3]->status, MemberOutcome::Status::lost);
  EXPECT_EQ(outcomes[3]->rank, 1);
  EXPECT_NE(outcomes[3]->error.find("lost: rank 1 (host "), std::string::npos) << outcomes[3]->error;
  EXPECT_NE(outcomes[3]->error.find("a rerun runs it again"), std::string::npos) << outcomes[3]->error;
  // The ranks still alive learn at the end that one was lost (and leave out MPI_Finalize).
  EXPECT_EQ(rank0.lost_ranks(), (std::set<int>{1}));
  rank0.mark_run_done();
  RankCoordination survivor(folder, "run", 1, 2, lost_after_s);
  EXPECT_FALSE(survivor.wait_for_run_end());
}

TEST(RankCoordination, RanksWaitForRankZerosStepsAndStopWhenItIsLost) {
  const fs::path folder = runout::test::temp_path("ranks_steps");
  constexpr double lost_after_s = 0.3;
  RankCoordination rank1(folder, "run", 1, 2, lost_after_s);
  {
    RankCoordination rank0(folder, "run", 0, 2, lost_after_s);
    std::thread later([&] {
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
      rank0.mark_step_done(0);
    });
    rank1.wait_for_step(0);  // returns once the step is marked
    later.join();
  }  // rank 0 is gone before it marks step 1
  try {
    rank1.wait_for_step(1);
    FAIL() << "waited past a lost rank 0";
  } catch (const runout::Error& e) {
    EXPECT_NE(std::string(e.what()).find("waited for step 2 in vain: rank 0 (host "), std::string::npos) << e.what();
  }
}

}  // namespace
