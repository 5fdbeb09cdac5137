#include "common/log.h"

#include <cstdio>
#include <iomanip>
#include <iostream>

namespace xparam {
namespace {
LogLevel g_level = LogLevel::kInfo;
std::string g_prefix = "xparam";

void emit(const std::string& tag, const std::string& message) {
  std::string line = g_prefix + ": " + tag + message + "\n";
  std::fputs(line.c_str(), stderr);
}
}  // namespace

void set_log_level(LogLevel level) { g_level = level; }
LogLevel log_level() { return g_level; }
void set_log_prefix(const std::string& prefix) { g_prefix = prefix; }
const std::string& log_prefix() { return g_prefix; }

void log_info(const std::string& message) {
  if (g_level >= LogLevel::kInfo) emit("", message);
}
void log_verbose(const std::string& message) {
  if (g_level >= LogLevel::kVerbose) emit("", message);
}
void log_warning(const std::string& message) {
  if (g_level >= LogLevel::kInfo) emit("warning: ", message);
}
void log_error(const std::string& message) { emit("error: ", message); }

Progress::Progress(std::string label, double interval_seconds)
    : label_(std::move(label)),
      interval_(interval_seconds),
      start_(std::chrono::steady_clock::now()),
      last_(start_) {}

double Progress::elapsed() const {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
}

void Progress::update(int iteration, const std::string& message, bool force) {
  auto now = std::chrono::steady_clock::now();
  double since = std::chrono::duration<double>(now - last_).count();
  if (!force && reported_ && since < interval_) return;
  if (!force && !reported_ && since < interval_ && g_level < LogLevel::kVerbose) return;
  last_ = now;
  reported_ = true;
  std::ostringstream os;
  os << label_ << ": iteration " << iteration << ", " << message << ", " << std::fixed
     << std::setprecision(2) << elapsed() << " s";
  log_info(os.str());
}

void log_phase_times(double after_read, double after_parse, double after_work, double end,
                     const std::string& work) {
  auto ms = [](double x) { return std::to_string(static_cast<int>(1000 * x + 0.5)) + " ms"; };
  log_verbose("wall time: reading " + ms(after_read) + ", parsing " + ms(after_parse - after_read) +
              ", " + work + " " + ms(after_work - after_parse) + ", writing " +
              ms(end - after_work));
}

}  // namespace xparam
