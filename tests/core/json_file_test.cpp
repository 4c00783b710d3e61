#include <gtest/gtest.h>
#include <signal.h>
#include <sys/resource.h>

#include <fstream>
#include <iterator>
#include <string>

#include "runout/core/error.hpp"
#include "runout/core/files.hpp"
#include "runout/core/json_file.hpp"
#include "support.hpp"

namespace {

namespace fs = std::filesystem;

/// The InputDataError message read_json_file gives for `text`, or "" if it parses.
std::string error_for(const std::string& name, const std::string& text) {
  // A folder per file: CTest runs these tests in parallel, and temp_path empties its folder.
  const fs::path file = runout::test::temp_path("json_file_" + fs::path(name).stem().string()) / name;
  std::ofstream(file) << text;
  try {
    runout::core::read_json_file(file);
  } catch (const runout::InputDataError& error) {
    const std::string message = error.what();
    EXPECT_NE(message.find(file.string()), std::string::npos) << "names the file: " << message;
    EXPECT_EQ(message.find('\n'), std::string::npos) << "one line: " << message;
    return message;
  }
  return "";
}

TEST(JsonFile, DeepNestingIsAnInputErrorNotAStackOverflow) {
  const int depth = 100000;
  EXPECT_NE(error_for("deep.json", std::string(depth, '[') + std::string(depth, ']')).find("nested deeper than 64 levels"),
            std::string::npos);
  // A realistic depth passes.
  EXPECT_EQ(error_for("ok.json", std::string(20, '[') + std::string(20, ']')), "");
}

TEST(JsonFile, ANumberBeyondDoubleAndBrokenTextNameTheFile) {
  EXPECT_NE(error_for("huge.json", R"({"end_time_s": 1e999})").find("not usable JSON"), std::string::npos);
  EXPECT_NE(error_for("broken.json", R"({"end_time_s": )").find("not valid JSON at byte"), std::string::npos);
}

}  // namespace

namespace {

// Command-line JSON (`--set key=[[...]]`) has the same depth bound as a file, and an error that
// quotes a user's value stays one short line however long the value.
TEST(JsonFile, CommandLineTextIsBoundedAndQuotedShort) {
  const int depth = 100000;
  try {
    runout::core::parse_json_text(std::string(depth, '[') + std::string(depth, ']'), "--set 'simulate.walls'");
    ADD_FAILURE() << "a 100,000-deep array must be refused";
  } catch (const runout::InputDataError& error) {
    EXPECT_NE(std::string(error.what()).find("--set 'simulate.walls': nested deeper than 64 levels"), std::string::npos) << error.what();
  }
  EXPECT_FALSE(runout::core::parse_json_text("fifty", "--set 'fill.dx_m'").has_value()) << "not JSON: taken as text by the caller";
  EXPECT_EQ(*runout::core::parse_json_text("[1, 2]", "--set 'x.y'"), nlohmann::json({1, 2}));
  const std::string long_text(20'000'000, 'x');
  const std::string quoted = runout::core::abbreviated(long_text);
  EXPECT_LT(quoted.size(), 200u);
  EXPECT_NE(quoted.find("(20000000 characters)"), std::string::npos);
  EXPECT_EQ(runout::core::abbreviated("short"), "short");
}

}  // namespace

namespace {

/// A file-size limit of `bytes` for this process while in scope (SIGXFSZ ignored, so that a
/// write past it fails with EFBIG, as one on a full disk fails with ENOSPC).
class FileSizeLimit {
 public:
  explicit FileSizeLimit(rlim_t bytes) : previous_handler_(signal(SIGXFSZ, SIG_IGN)) {
    EXPECT_EQ(getrlimit(RLIMIT_FSIZE, &saved_), 0);
    rlimit small = saved_;
    small.rlim_cur = bytes;
    EXPECT_EQ(setrlimit(RLIMIT_FSIZE, &small), 0);
  }
  ~FileSizeLimit() {
    setrlimit(RLIMIT_FSIZE, &saved_);
    signal(SIGXFSZ, previous_handler_);
  }
  FileSizeLimit(const FileSizeLimit&) = delete;
  FileSizeLimit& operator=(const FileSizeLimit&) = delete;

 private:
  sighandler_t previous_handler_;
  rlimit saved_{};
};

// A write that meets a full disk -- here a file-size limit of 4 kB, which fails the write
// with EFBIG as ENOSPC would -- is an error naming the file and the reason, and leaves nothing.
TEST(WriteFile, AFailedWriteNamesTheFileAndTheReasonAndLeavesNothing) {
  const auto folder = runout::test::temp_path("write_file_limit");
  const std::filesystem::path path = folder / "big.bin";
  std::string message;
  {
    const FileSizeLimit limit(4096);
    try {
      runout::core::write_file(path, std::string(10000, 'x'), "test table");
    } catch (const runout::Error& error) {
      message = error.what();
    }
  }
  EXPECT_EQ(message, "test table '" + path.string() + "': cannot write it (File too large)");
  EXPECT_FALSE(std::filesystem::exists(path));
  runout::core::write_file(path, std::string(10000, 'x'));
  EXPECT_EQ(std::filesystem::file_size(path), 10000u);
}

// A whole-file write that fails leaves the earlier file as it was and no partial file.
TEST(WriteFile, AWholeWriteThatFailsKeepsTheEarlierFile) {
  const auto folder = runout::test::temp_path("write_file_whole");
  const std::filesystem::path path = folder / "table.csv";
  runout::core::write_file_whole(path, "first\n", "test table");
  {
    const FileSizeLimit limit(4096);
    EXPECT_THROW(runout::core::write_file_whole(path, std::string(10000, 'x'), "test table"), runout::Error);
  }
  std::ifstream in(path);
  EXPECT_EQ(std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>()), "first\n");
  EXPECT_FALSE(std::filesystem::exists(path.string() + ".partial"));
  runout::core::write_file_whole(path, "second\n", "test table");
  EXPECT_EQ(std::filesystem::file_size(path), 7u);
}

}  // namespace
