#include <gtest/gtest.h>

#include <fstream>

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
  EXPECT_EQ(std::distance(fs::directory_iterator(folder), fs::directory_iterator()), 2);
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
