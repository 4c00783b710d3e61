#pragma once
/// \file
/// A small logger passed explicitly to every stage (no global instance): lines go to stderr
/// and, once a stage has an output folder, to a log file there.

#include <fstream>
#include <mutex>
#include <string>
#include <string_view>
#include <vector>

namespace runout::core {

/// Severity of a log line, most verbose first.
enum class LogLevel { debug = 0, info = 1, warning = 2, error = 3, quiet = 4 };

/// Parses "debug", "info", "warning", "error" or "quiet".
/// \throws ConfigError for any other text, listing the valid names.
LogLevel parse_log_level(std::string_view name);

/// Current UTC time as ISO 8601, e.g. "2026-12-14T18:22:06Z".
std::string utc_timestamp();

/// Thread-safe line logger with a level threshold for the terminal; the log file gets every
/// line at info and above so a run can be diagnosed afterwards.
class Log {
 public:
  explicit Log(LogLevel terminal_level = LogLevel::info) : terminal_level_(terminal_level) {}

  /// Starts copying lines to `path` (appending), beginning with every line logged so far, so
  /// that a stage can open its log file only once its output folder exists.
  void attach_file(const std::string& path);
  /// Stops copying lines to the file (called before the output folder is renamed or removed).
  void detach_file();

  void debug(std::string_view message) { write(LogLevel::debug, message); }
  void info(std::string_view message) { write(LogLevel::info, message); }
  void warning(std::string_view message) { write(LogLevel::warning, message); }
  void error(std::string_view message) { write(LogLevel::error, message); }

  /// Writes a transient status line (progress) to the terminal only, overwriting the previous
  /// one when stderr is a terminal.
  void status(std::string_view message);

  LogLevel terminal_level() const { return terminal_level_; }

 private:
  void write(LogLevel level, std::string_view message);

  LogLevel terminal_level_;
  std::ofstream file_;
  std::vector<std::string> pending_file_lines_;  ///< logged before a file was attached
  std::mutex mutex_;
  bool status_line_open_ = false;
};

}  // namespace runout::core
