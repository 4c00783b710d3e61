#include <gtest/gtest.h>

#include <sys/wait.h>
#include <unistd.h>

#include <fstream>
#include <set>

#include "runout/core/error.hpp"
#include "runout/core/output_folder.hpp"
#include "support.hpp"

namespace {

namespace fs = std::filesystem;
using runout::core::OutputFolder;

void write(const fs::path& path, const std::string& text) { std::ofstream(path) << text; }

TEST(OutputFolder, FilesAppearOnlyOnCommit) {
  const fs::path folder = runout::test::temp_path("output_folder_commit") / "out";
  {
    OutputFolder output(folder);
    write(output.stage("a.txt"), "a");
    write(output.stage("b.txt"), "b");
    EXPECT_FALSE(fs::exists(folder / "a.txt"));
    output.commit();
  }
  EXPECT_TRUE(fs::exists(folder / "a.txt"));
  EXPECT_TRUE(fs::exists(folder / "b.txt"));
  EXPECT_TRUE(fs::exists(folder / OutputFolder::kManifest));
  EXPECT_EQ(std::distance(fs::directory_iterator(folder), fs::directory_iterator()), 3);
}

/// The names in `folder`, hidden ones included.
std::set<std::string> names_in(const fs::path& folder) {
  std::set<std::string> names;
  for (const auto& entry : fs::directory_iterator(folder)) names.insert(entry.path().filename().string());
  return names;
}

// A stage owns its folder: a shorter run into the folder of a longer one leaves none of the
// longer one's files (a simulate with 3 snapshots into the folder of one with 10 had left
// snapshots 3-10, and post read them as the new run's). A user's own file stays.
TEST(OutputFolder, APublicationRemovesWhatTheLastOneWroteAndThisOneDoesNot) {
  const fs::path folder = runout::test::temp_path("output_folder_stale");
  write(folder / "notes.txt", "mine");
  {
    OutputFolder output(folder);
    for (const char* name : {"snapshot_0000.vtu", "snapshot_0001.vtu", "snapshot_0002.vtu", "stage.json"})
      write(output.stage(name), "long run");
    output.commit();
  }
  {
    OutputFolder output(folder);
    for (const char* name : {"snapshot_0000.vtu", "stage.json"}) write(output.stage(name), "short run");
    output.commit();
  }
  EXPECT_EQ(names_in(folder), (std::set<std::string>{"notes.txt", "snapshot_0000.vtu", "stage.json", OutputFolder::kManifest}));
  std::ifstream in(folder / "snapshot_0000.vtu");
  std::string text;
  std::getline(in, text);
  EXPECT_EQ(text, "short run");
}

// A run killed while its files were moved into place left hidden staged files beside
// published ones, and no summary: the next run into the folder removes the dead process's
// staged files and publishes whole.
TEST(OutputFolder, TheNextRunPutsRightAPublicationThatWasKilled) {
  const fs::path folder = runout::test::temp_path("output_folder_killed");
  const pid_t child = fork();
  if (child == 0) _exit(0);
  ASSERT_GT(child, 0);
  waitpid(child, nullptr, 0);  // a process id that no longer runs
  write(folder / (".snapshot_0001.vtu.partial-" + std::to_string(child)), "never renamed");
  write(folder / "snapshot_0000.vtu", "published before the kill");
  write(folder / OutputFolder::kManifest, "snapshot_0000.vtu\nsnapshot_0001.vtu\nstage.json\n");
  {
    OutputFolder output(folder);
    EXPECT_FALSE(fs::exists(folder / (".snapshot_0001.vtu.partial-" + std::to_string(child))));
    for (const char* name : {"snapshot_0000.vtu", "snapshot_0001.vtu", "stage.json"}) write(output.stage(name), "rerun");
    output.commit();
  }
  EXPECT_EQ(names_in(folder), (std::set<std::string>{"snapshot_0000.vtu", "snapshot_0001.vtu", "stage.json", OutputFolder::kManifest}));
}

TEST(OutputFolder, AFailedRunLeavesNothing) {
  const fs::path folder = runout::test::temp_path("output_folder_fail") / "nested" / "out";
  {
    OutputFolder output(folder);
    write(output.stage("a.txt"), "half");
  }  // destroyed without commit: as when a stage throws
  EXPECT_FALSE(fs::exists(folder));
}

TEST(OutputFolder, AnExistingFolderKeepsItsOtherFiles) {
  const fs::path folder = runout::test::temp_path("output_folder_existing");
  write(folder / "keep.txt", "mine");
  {
    OutputFolder output(folder);
    write(output.stage("a.txt"), "half");
  }
  EXPECT_TRUE(fs::exists(folder / "keep.txt"));
  EXPECT_EQ(std::distance(fs::directory_iterator(folder), fs::directory_iterator()), 1);
}

TEST(OutputFolder, AFileInTheWayIsAnInputError) {
  const fs::path base = runout::test::temp_path("output_folder_file");
  write(base / "taken", "x");
  EXPECT_THROW({ OutputFolder blocked(base / "taken"); }, runout::InputDataError);
}

}  // namespace

namespace {

// The digest of a publication names every file with its content: it is the same while the
// folder is untouched, and gone when a file is edited or removed or a publication is left
// half done.
TEST(OutputFolder, ThePublishedDigestFollowsTheContent) {
  const fs::path folder = runout::test::temp_path("output_folder_digest") / "out";
  {
    OutputFolder output(folder);
    write(output.stage("data.bin"), std::string(100000, 'x') + "tail");
    write(output.stage("stage.json"), "{}");
    output.commit();
  }
  std::string why;
  const auto first = OutputFolder::published_digest(folder, &why);
  ASSERT_TRUE(first) << why;
  EXPECT_EQ(OutputFolder::published_digest(folder), first) << "reading changes nothing";
  // One byte changed in the middle, the length kept.
  {
    std::fstream file(folder / "data.bin", std::ios::in | std::ios::out | std::ios::binary);
    file.seekp(50000);
    file.put('y');
  }
  EXPECT_FALSE(OutputFolder::published_digest(folder, &why));
  EXPECT_EQ(why, "data.bin changed after it was written");
  {
    OutputFolder output(folder);  // a rerun writing the same bytes: the same digest again
    write(output.stage("data.bin"), std::string(100000, 'x') + "tail");
    write(output.stage("stage.json"), "{}");
    output.commit();
  }
  EXPECT_EQ(OutputFolder::published_digest(folder), first);
  fs::remove(folder / "stage.json");
  EXPECT_FALSE(OutputFolder::published_digest(folder, &why));
  EXPECT_EQ(why, "stage.json is missing");
  EXPECT_FALSE(OutputFolder::published_digest(folder / "nowhere", &why));
}

}  // namespace
