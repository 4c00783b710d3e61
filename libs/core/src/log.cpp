#include "runout/core/log.hpp"

#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <ctime>
#include <iostream>

#include "runout/core/error.hpp"
#include "runout/core/version.hpp"

namespace runout::core {

LogLevel parse_log_level(std::string_view name) {
  if (name == "debug") return LogLevel::debug;
  if (name == "info") return LogLevel::info;
  if (name == "warning") return LogLevel::warning;
  if (name == "error") return LogLevel::error;
  if (name == "quiet") return LogLevel::quiet;
  throw ConfigError("log-level: '" + std::string(name) +
                    "' is not a level (debug, info, warning, error, quiet)");
}

namespace {
const char* level_tag(LogLevel level) {
  switch (level) {
    case LogLevel::debug: return "debug";
    case LogLevel::info: return "info";
    case LogLevel::warning: return "warning";
    case LogLevel::error: return "error";
    case LogLevel::quiet: return "";
  }
  return "";
}

}  // namespace

std::string utc_timestamp() {
  const std::time_t now = std::chrono::system_clock::to_time_t(std::chrono::system_clock::now());
  std::tm utc{};
  gmtime_r(&now, &utc);
  char text[32];
  std::strftime(text, sizeof text, "%Y-%m-%dT%H:%M:%SZ", &utc);
  return text;
}
void Log::attach_file(const std::string& path) {
  std::lock_guard lock(mutex_);
  file_.close();
  file_.open(path, std::ios::app);
  file_ << "# " << version_line() << '\n';
  for (const auto& line : pending_file_lines_) file_ << line << '\n';
  pending_file_lines_.clear();
  file_.flush();
}

void Log::detach_file() {
  std::lock_guard lock(mutex_);
  file_.close();
}

void Log::write(LogLevel level, std::string_view message) {
  std::lock_guard lock(mutex_);
  if (level >= terminal_level_ && terminal_level_ != LogLevel::quiet) {
    if (status_line_open_) {
      std::cerr << '\n';
      status_line_open_ = false;
    }
    if (level >= LogLevel::warning) std::cerr << level_tag(level) << ": ";
    std::cerr << message << '\n';
  }
  if (level >= LogLevel::info) {
    std::string line = utc_timestamp() + ' ' + level_tag(level) + ' ' + std::string(message);
    if (file_.is_open()) {
      file_ << line << '\n';
      file_.flush();
    } else {
      pending_file_lines_.push_back(std::move(line));
    }
  }
}

void Log::status(std::string_view message) {
  std::lock_guard lock(mutex_);
  if (terminal_level_ > LogLevel::info) return;
  static const bool is_terminal = isatty(STDERR_FILENO) != 0;
  if (is_terminal) {
    std::cerr << '\r' << message << "\033[K" << std::flush;
    status_line_open_ = true;
  } else {
    std::cerr << message << '\n';
  }
}

}  // namespace runout::core
