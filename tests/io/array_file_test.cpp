// The array file (checkpoints' container): a text attribute larger than HDF5's 64 KB limit on
// attributes kept in an object's header. A checkpoint's run state carries the energy history,
// about 60 bytes a sample and up to a thousand samples and more, so a long run's state passes
// that limit.
#include <gtest/gtest.h>

#include <string>

#include "runout/io/array_file.hpp"
#include "support.hpp"

namespace {

TEST(ArrayFile, TextAttributeLargerThanAnObjectHeaderReadsBack) {
  const auto folder = runout::test::temp_path("array_file_large_attribute");
  const auto path = folder / "large.h5";
  std::string text;
  for (int n = 0; text.size() < 300000; ++n) text.append("[").append(std::to_string(n)).append(".0123456789,1.23456789012e12,38.91234567],");
  {
    runout::io::ArrayFileWriter writer(path, "runout-test", 1, "array_file_test", "test file");
    writer.text_attribute("metadata", text);
    writer.text_attribute("short", "a few bytes");
    writer.finish();
  }
  const runout::io::ArrayFileReader reader(path, "runout-test", 1, "test file");
  EXPECT_EQ(reader.text_attribute("metadata"), text);
  EXPECT_EQ(reader.text_attribute("short"), "a few bytes");
}

}  // namespace
