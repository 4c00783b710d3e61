#include <gtest/gtest.h>

#include <sys/wait.h>
#include <unistd.h>

#include <csignal>
#include <fstream>
#include <iterator>
#include <vector>
#include <set>

#include "runout/core/error.hpp"
#include "runout/core/files.hpp"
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
// snapshots 3-10, and post read them as the new run's). A user's own file, in a folder the
// user said to share, stays.
TEST(OutputFolder, APublicationRemovesWhatTheLastOneWroteAndThisOneDoesNot) {
  const fs::path folder = runout::test::temp_path("output_folder_stale");
  write(folder / "notes.txt", "mine");
  {
    OutputFolder output(folder, {"", {}, true});
    for (const char* name : {"snapshot_0000.vtu", "snapshot_0001.vtu", "snapshot_0002.vtu", "stage.json"})
      write(output.stage(name), "long run");
    output.commit();
  }
  {
    OutputFolder output(folder, {"", {}, true});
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
    OutputFolder output(folder, {"", {}, true});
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
  const auto first = OutputFolder::published_digest(folder, "", &why);
  ASSERT_TRUE(first) << why;
  EXPECT_EQ(OutputFolder::published_digest(folder, ""), first) << "reading changes nothing";
  // One byte changed in the middle, the length kept.
  {
    std::fstream file(folder / "data.bin", std::ios::in | std::ios::out | std::ios::binary);
    file.seekp(50000);
    file.put('y');
  }
  EXPECT_FALSE(OutputFolder::published_digest(folder, "", &why));
  EXPECT_EQ(why, "data.bin changed after it was written");
  {
    OutputFolder output(folder);  // a rerun writing the same bytes: the same digest again
    write(output.stage("data.bin"), std::string(100000, 'x') + "tail");
    write(output.stage("stage.json"), "{}");
    output.commit();
  }
  EXPECT_EQ(OutputFolder::published_digest(folder, ""), first);
  fs::remove(folder / "stage.json");
  EXPECT_FALSE(OutputFolder::published_digest(folder, "", &why));
  EXPECT_EQ(why, "stage.json is missing");
  EXPECT_FALSE(OutputFolder::published_digest(folder / "nowhere", "", &why));
}

}  // namespace

namespace {

using runout::core::OutputRules;

std::string read(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

void publish(const fs::path& folder, const std::string& owner, const std::vector<std::string>& names, const std::string& text,
             std::vector<fs::path> inputs = {}) {
  OutputFolder output(folder, OutputRules{owner, std::move(inputs)});
  for (const auto& name : names) write(output.stage(name), text);
  output.commit();
}

// `runout site -o F; runout terrain --dem F/bedrock.tif -o F` had deleted the site's rasters:
// each stage owns what it wrote, not the folder.
TEST(OutputFolder, AStageLeavesTheFilesOfAnotherStageInItsFolder) {
  const fs::path folder = runout::test::temp_path("output_folder_two_stages");
  publish(folder, "site", {"bedrock.tif", "fill_thickness.tif", "site.json"}, "site");
  publish(folder, "terrain", {"terrain.h5", "terrain_tin.tif", "terrain.json"}, "terrain", {folder / "bedrock.tif"});
  publish(folder, "terrain", {"terrain.h5", "terrain.json"}, "terrain again", {folder / "bedrock.tif"});
  EXPECT_EQ(read(folder / "bedrock.tif"), "site");
  EXPECT_EQ(read(folder / "fill_thickness.tif"), "site");
  EXPECT_EQ(read(folder / "terrain.h5"), "terrain again");
  EXPECT_FALSE(fs::exists(folder / "terrain_tin.tif")) << "terrain's own stale file goes";
  EXPECT_TRUE(OutputFolder::published_digest(folder, "site"));
  EXPECT_TRUE(OutputFolder::published_digest(folder, "terrain"));
}

// A folder holding a user's files (a DEM, notes) is refused; told to share it, runout writes
// beside them and never replaces one, even of a name it would write.
TEST(OutputFolder, AFolderWithAFileRunoutDidNotWriteIsRefusedUnlessShared) {
  const fs::path folder = runout::test::temp_path("output_folder_foreign");
  write(folder / "my_dem.tif", "user's DEM");
  write(folder / "terrain.h5", "user's own terrain.h5");
  try {
    OutputFolder output(folder, OutputRules{"terrain"});
    ADD_FAILURE() << "a folder with a user's files was taken";
  } catch (const runout::InputDataError& e) {
    EXPECT_NE(std::string(e.what()).find("holds 'my_dem.tif' and 1 other files, which runout did not write"), std::string::npos) << e.what();
  }
  EXPECT_FALSE(fs::exists(folder / runout::core::FolderLock::kName)) << "a refused folder keeps no lock";
  {
    OutputFolder output(folder, OutputRules{"terrain", {}, true});
    write(output.stage("terrain.json"), "{}");
    write(output.stage("terrain.h5"), "runout's");
    EXPECT_THROW(output.commit(), runout::Error);
  }
  EXPECT_EQ(read(folder / "terrain.h5"), "user's own terrain.h5");
  EXPECT_EQ(read(folder / "my_dem.tif"), "user's DEM");
  EXPECT_EQ(runout::core::foreign_files(folder), (std::vector<std::string>{"my_dem.tif", "terrain.h5"}));
}

// `runout fill --terrain terrain.h5 -o .` in the terrain's folder, or a stage whose output is
// its own input: the input is never replaced or removed.
TEST(OutputFolder, AnInputOfTheRunIsNeverReplaced) {
  const fs::path folder = runout::test::temp_path("output_folder_input");
  publish(folder, "terrain", {"terrain.h5", "terrain.json"}, "terrain");
  EXPECT_THROW(publish(folder, "terrain", {"terrain.json"}, "again", {folder / "terrain.h5"}), runout::InputDataError);
  EXPECT_EQ(read(folder / "terrain.h5"), "terrain");
  OutputFolder output(folder, OutputRules{"fill", {folder / "terrain.h5"}});
  EXPECT_THROW(output.stage("terrain.h5"), runout::InputDataError);
}

// A file the last publication wrote and a user edited since is no longer runout's alone: a
// publication that does not write it again leaves it.
TEST(OutputFolder, AnEditedFileOfTheLastPublicationStays) {
  const fs::path folder = runout::test::temp_path("output_folder_edited");
  publish(folder, "post", {"deposit_map.png", "notes.md", "post.json"}, "runout");
  write(folder / "notes.md", "the user's edits");
  publish(folder, "post", {"deposit_map.png", "post.json"}, "runout again");
  EXPECT_EQ(read(folder / "notes.md"), "the user's edits");
}

// One run at a time per folder: another process's lock is refused with its holder named; a
// lock of a process that no longer runs is stale and taken over, with a line saying so.
TEST(FolderLock, AFolderInUseIsRefusedAndAStaleLockIsTakenOver) {
  const fs::path folder = runout::test::temp_path("folder_lock");
  int ready[2];
  ASSERT_EQ(pipe(ready), 0);
  const pid_t holder = fork();
  if (holder == 0) {
    runout::core::FolderLock lock(folder, "test holder");
    const char byte = 1;
    if (::write(ready[1], &byte, 1) != 1) _exit(1);
    pause();
    _exit(0);
  }
  char byte = 0;
  ASSERT_EQ(::read(ready[0], &byte, 1), 1);
  try {
    OutputFolder output(folder, OutputRules{"simulate"});
    ADD_FAILURE() << "a locked folder was taken";
  } catch (const runout::InputDataError& e) {
    EXPECT_NE(std::string(e.what()).find("in use by process " + std::to_string(holder)), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("(test holder)"), std::string::npos) << e.what();
  }
  kill(holder, SIGKILL);  // as a run killed with SIGKILL: its lock stays behind
  waitpid(holder, nullptr, 0);
  ASSERT_TRUE(fs::exists(folder / runout::core::FolderLock::kName));
  std::string note;
  {
    runout::core::FolderLock lock(folder, "the next run", &note);
    EXPECT_NE(note.find("took over the stale lock of process " + std::to_string(holder)), std::string::npos) << note;
  }
  EXPECT_FALSE(fs::exists(folder / runout::core::FolderLock::kName)) << "released when its holder ends";
  close(ready[0]);
  close(ready[1]);
}

// Labels become folder names only through one function: nothing that leaves the sweep's
// folder, shares a folder with another label or with a file written beside the cases.
TEST(FolderNameForLabel, RefusesNamesThatLeaveOrCollideAndKeepsSafeOnes) {
  using runout::core::folder_name_for_label;
  const std::vector<std::string> reserved{"sweep.csv", "sweep.json"};
  for (const std::string& label :
       std::vector<std::string>{"", ".", "..", ".hidden", "../up", "line\nbreak", std::string("nul\0x", 5), "sweep.csv"})
    EXPECT_THROW(folder_name_for_label(label, "sweep", reserved), runout::ConfigError) << "'" << label << "'";
  EXPECT_EQ(folder_name_for_label("m0=0.57", "sweep", reserved), "m0=0.57");
  EXPECT_EQ(folder_name_for_label("dry, 20 deg", "sweep", reserved), "dry__20_deg");
  EXPECT_EQ(folder_name_for_label("K_s / 100", "sweep", reserved), "K_s___100") << "a separator stays inside the sweep's folder";
  try {
    folder_name_for_label("a\nb", "sweep", reserved);
  } catch (const runout::ConfigError& e) {
    EXPECT_EQ(std::string(e.what()), "sweep: the label 'a\\x0ab' holds a control character") << "one line";
  }
}

TEST(CsvField, QuotesFieldsWithCommasQuotesAndLineBreaks) {
  using runout::core::csv_field;
  EXPECT_EQ(csv_field("m0=0.57"), "m0=0.57");
  EXPECT_EQ(csv_field("dry, 20 deg"), "\"dry, 20 deg\"");
  EXPECT_EQ(csv_field("say \"hi\""), "\"say \"\"hi\"\"\"");
}

// The pipeline's own files (report.md, pipeline.json) never replace a user's file of that name.
TEST(ClaimFile, AUsersFileOfThatNameIsRefused) {
  const fs::path folder = runout::test::temp_path("claim_file");
  write(folder / "report.md", "the user's report");
  EXPECT_THROW(runout::core::write_owned_file(folder / "report.md", "pipeline", "runout's", "report"), runout::InputDataError);
  EXPECT_EQ(read(folder / "report.md"), "the user's report");
  runout::core::write_owned_file(folder / "pipeline.json", "pipeline", "{}", "pipeline");
  runout::core::write_owned_file(folder / "pipeline.json", "pipeline", "{\"again\": 1}", "pipeline");
  EXPECT_EQ(read(folder / "pipeline.json"), "{\"again\": 1}");
  EXPECT_EQ(runout::core::foreign_files(folder), (std::vector<std::string>{"report.md"}));
}

}  // namespace

namespace {

// Ranks and member processes claim files in one run folder at once: every claim must stay (a
// lost one had made the pipeline's own pipeline.log read as a user's file on the rerun).
TEST(ClaimFile, ClaimsFromConcurrentProcessesAreAllKept) {
  const fs::path folder = runout::test::temp_path("claim_file_concurrent");
  constexpr int kProcesses = 4, kClaims = 50;
  std::vector<pid_t> children;
  for (int p = 0; p < kProcesses; ++p) {
    const pid_t child = fork();
    if (child == 0) {
      for (int k = 0; k < kClaims; ++k)
        runout::core::write_owned_file(folder / ("rank-" + std::to_string(p) + "-" + std::to_string(k) + ".log"), "pipeline", "x", "log");
      _exit(0);
    }
    children.push_back(child);
  }
  for (const pid_t child : children) {
    int status = 0;
    waitpid(child, &status, 0);
    EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0);
  }
  EXPECT_EQ(std::distance(fs::directory_iterator(folder), fs::directory_iterator()), kProcesses * kClaims + 2)
      << "the files, the manifest and its lock";
  EXPECT_TRUE(runout::core::foreign_files(folder).empty()) << runout::core::foreign_files(folder).front();
}

}  // namespace
