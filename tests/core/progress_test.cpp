#include <gtest/gtest.h>

#include "runout/core/error.hpp"
#include "runout/core/log.hpp"
#include "runout/core/progress.hpp"

namespace {

TEST(Progress, FormatsDurationsForPeople) {
  EXPECT_EQ(runout::core::format_duration(42.4), "42 s");
  EXPECT_EQ(runout::core::format_duration(185.0), "3 min 05 s");
  EXPECT_EQ(runout::core::format_duration(7800.0), "2 h 10 min");
  EXPECT_EQ(runout::core::format_duration(-1.0), "?");
  EXPECT_EQ(runout::core::format_duration(86400.0 * 999.0), "23976 h 00 min");
  EXPECT_EQ(runout::core::format_duration(1e308), "1.16e+303 days") << "not a wrapped-around negative count";
}

TEST(Log, ParsesLevelsAndRejectsOthers) {
  EXPECT_EQ(runout::core::parse_log_level("debug"), runout::core::LogLevel::debug);
  EXPECT_EQ(runout::core::parse_log_level("quiet"), runout::core::LogLevel::quiet);
  EXPECT_THROW(runout::core::parse_log_level("loud"), runout::ConfigError);
}

}  // namespace
