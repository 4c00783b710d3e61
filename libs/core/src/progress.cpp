#include "runout/core/progress.hpp"

#include "runout/core/interrupt.hpp"

#include <cmath>
#include <cstdio>

namespace runout::core {

ProgressReporter::ProgressReporter(Log& log, std::string label, std::string unit, double total, double interval_s)
    : log_(log),
      label_(std::move(label)),
      unit_(std::move(unit)),
      total_(total),
      interval_s_(interval_s),
      start_(std::chrono::steady_clock::now()),
      last_print_(start_) {}

double ProgressReporter::elapsed_s() const {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
}

std::string format_figure(double value) {
  if (!std::isfinite(value)) return "—";
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, std::abs(value) >= 1e5 || (std::abs(value) < 1e-2 && value != 0) ? "%.3g" : "%.4g", value);
  return buffer;
}

std::string format_duration(double seconds) {
  if (!std::isfinite(seconds) || seconds < 0) return "?";
  char text[32];
  // Beyond a thousand days the figure says only that the work cannot finish (a long cannot hold
  // every double, and 1e308 s printed as a negative count misled a user).
  constexpr double kThousandDays = 1000.0 * 86400.0;
  if (seconds >= kThousandDays) {
    std::snprintf(text, sizeof text, "%.3g days", seconds / 86400.0);
    return text;
  }
  const long whole = std::lround(seconds);
  if (whole < 60) std::snprintf(text, sizeof text, "%ld s", whole);
  else if (whole < 3600) std::snprintf(text, sizeof text, "%ld min %02ld s", whole / 60, whole % 60);
  else std::snprintf(text, sizeof text, "%ld h %02ld min", whole / 3600, (whole % 3600) / 60);
  return text;
}

namespace {
/// Whole amounts (steps, vertices) without decimals; fractional ones (simulated seconds) to
/// four significant digits.
std::string amount_text(double value) {
  char text[32];
  if (value == std::floor(value) && std::abs(value) < 1e15) std::snprintf(text, sizeof text, "%.0f", value);
  else std::snprintf(text, sizeof text, "%.4g", value);
  return text;
}
}  // namespace

std::string ProgressReporter::line(double done, std::string_view detail) const {
  const double elapsed = elapsed_s();
  const double rate = elapsed > 0 ? done / elapsed : 0.0;
  char text[160];
  if (total_ > 0) {
    const double eta = rate > 0 ? (total_ - done) / rate : NAN;
    std::snprintf(text, sizeof text, "%s: %5.1f%% | %s/%s %s | %.3g %s/s | elapsed %s | ETA %s",
                  label_.c_str(), 100.0 * done / total_, amount_text(done).c_str(), amount_text(total_).c_str(), unit_.c_str(), rate, unit_.c_str(),
                  format_duration(elapsed).c_str(), format_duration(eta).c_str());
  } else {
    std::snprintf(text, sizeof text, "%s: %s %s | %.3g %s/s | elapsed %s", label_.c_str(), amount_text(done).c_str(),
                  unit_.c_str(), rate, unit_.c_str(), format_duration(elapsed).c_str());
  }
  std::string result = text;
  if (!detail.empty()) result += " | " + std::string(detail);
  return result;
}

void ProgressReporter::update(double done, std::string_view detail) {
  // Long work reports progress from its main loop: the place where a stop asked for is heard.
  throw_if_interrupted(label_);
  const auto now = std::chrono::steady_clock::now();
  if (std::chrono::duration<double>(now - last_print_).count() < interval_s_) return;
  last_print_ = now;
  log_.status(line(done, detail));
}

void ProgressReporter::finish(double done, std::string_view detail) { log_.info(line(done, detail)); }

}  // namespace runout::core
