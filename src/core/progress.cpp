// Progress lines on stderr (see progress.h).
#include "core/progress.h"

#include <fmt/format.h>

#include <unistd.h>

#include <cstdio>
#include <cstdlib>

namespace nebel {

namespace {

double delayFromEnvironment() {
  const char* v = std::getenv("NEBEL_PROGRESS_DELAY");
  if (!v || !*v) return 1.0;
  char* end = nullptr;
  const double d = std::strtod(v, &end);
  return end && *end == '\0' && d >= 0.0 ? d : 1.0;
}

}  // namespace

Progress::Progress(std::string prefix, std::string unit, int64_t total, bool enabled, Lines lines)
    : prefix_(std::move(prefix)),
      unit_(std::move(unit)),
      total_(total),
      enabled_(enabled && total > 1),
      tty_(::isatty(2)),
      lines_(lines),
      delay_(delayFromEnvironment()),
      start_(std::chrono::steady_clock::now()) {}

Progress::~Progress() {
  if (shown_) std::fprintf(stderr, "\r\033[K");
}

double Progress::seconds() const {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
}

std::string Progress::duration(double s) {
  if (s < 90.0) return fmt::format("{:.0f} s", s);
  if (s < 5400.0) return fmt::format("{:.0f} min", s / 60.0);
  return fmt::format("{:.1f} h", s / 3600.0);
}

std::string Progress::status(int64_t done, bool withRate) const {
  const double s = seconds();
  const double rate = s > 0.0 ? double(done) / s : 0.0;
  const double left = rate > 0.0 ? double(total_ - done) / rate : 0.0;
  if (!withRate) return fmt::format("{}/{}, {} left", done, total_, duration(left));
  return fmt::format("{}/{}, {:.{}f} a second, {} left", done, total_, rate, rate >= 100.0 ? 0 : 2, duration(left));
}

void Progress::advance(int64_t n) {
  if (!enabled_) return;
  done_.fetch_add(n);
  std::lock_guard<std::mutex> lock(printing_);
  print(done_.load());  // read under the lock: the lines count up
}

void Progress::print(int64_t done) {
  const double s = seconds();
  const std::string line = fmt::format("{}: {} {}", prefix_, unit_, status(done));
  if (!tty_) {
    if (lines_ == Lines::EachUnit) {
      std::fprintf(stderr, "%s\n", line.c_str());
    } else if (s >= delay_) {
      const int64_t tenth = done * 10 / total_;
      if (tenth > lastTenth_) {
        lastTenth_ = tenth;
        std::fprintf(stderr, "%s\n", line.c_str());
      }
    }
  } else if (s >= delay_ && (s - lastShown_ >= 0.2 || done == total_)) {
    lastShown_ = s;
    std::fprintf(stderr, "\r%s\033[K", line.c_str());
    shown_ = true;
  }
}

}  // namespace nebel
