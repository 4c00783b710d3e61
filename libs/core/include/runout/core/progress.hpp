#pragma once
/// \file
/// Progress of long work: fraction done, rate, ETA and a stage-specific detail, printed at
/// most once per interval so that progress never costs measurable time.

#include <chrono>
#include <string>
#include <string_view>

#include "runout/core/log.hpp"

namespace runout::core {

/// Reports progress of one piece of work measured in `unit`s (steps, vertices, cells).
class ProgressReporter {
 public:
  /// \param[in] total expected amount of work; 0 when unknown (then no ETA is shown).
  /// \param[in] interval_s least time between two printed lines [s].
  ProgressReporter(Log& log, std::string label, std::string unit, double total, double interval_s = 1.0);

  /// Records that `done` units are complete; prints if the interval has passed.
  void update(double done, std::string_view detail = {});
  /// Prints the final line through the log (kept in the log file).
  void finish(double done, std::string_view detail = {});
  /// Seconds since construction.
  double elapsed_s() const;

 private:
  std::string line(double done, std::string_view detail) const;

  Log& log_;
  std::string label_;
  std::string unit_;
  double total_;
  double interval_s_;
  std::chrono::steady_clock::time_point start_;
  std::chrono::steady_clock::time_point last_print_;
};

/// Formats a duration in seconds as "42 s", "3 min 05 s" or "2 h 10 min".
std::string format_duration(double seconds);

/// A figure for people (a report, a map's title): 4 significant digits, or 3 in scientific
/// notation from 1e5 up and below 1e-2; "—" for a value that is not finite.
std::string format_figure(double value);

}  // namespace runout::core
