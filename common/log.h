// Logging to stderr with levels, and a rate-limited progress reporter.
#pragma once

#include <chrono>
#include <sstream>
#include <string>

namespace xparam {

enum class LogLevel { kQuiet = 0, kInfo = 1, kVerbose = 2 };

void set_log_level(LogLevel level);
LogLevel log_level();
/// Prefix printed before every line, usually the executable name ("xparam-skeletonize").
void set_log_prefix(const std::string& prefix);
const std::string& log_prefix();

void log_info(const std::string& message);
void log_verbose(const std::string& message);
void log_warning(const std::string& message);
/// Always printed: "<prefix>: error: <message>".
void log_error(const std::string& message);

/// Logs (verbose) where a stage's wall time went: "wall time: reading R ms, parsing P ms,
/// <work> W ms, writing X ms", from the stopwatch readings after each phase (seconds since
/// the start; `end` when the output was written).
void log_phase_times(double after_read, double after_parse, double after_work, double end,
                     const std::string& work);

/// Prints "label: iteration k, <message>, elapsed s" at most every `interval_seconds`.
class Progress {
 public:
  explicit Progress(std::string label, double interval_seconds = 1.0);
  /// Reports if enough time has passed since the last report (or `force`).
  void update(int iteration, const std::string& message, bool force = false);
  double elapsed() const;

 private:
  std::string label_;
  double interval_;
  std::chrono::steady_clock::time_point start_;
  std::chrono::steady_clock::time_point last_;
  bool reported_ = false;
};

/// Wall-clock stopwatch.
class Stopwatch {
 public:
  Stopwatch() : start_(std::chrono::steady_clock::now()) {}
  double seconds() const {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  }

 private:
  std::chrono::steady_clock::time_point start_;
};

}  // namespace xparam
