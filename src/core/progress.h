// Progress of long work on stderr: units done, the rate and the time left.
//
// On a terminal one line, rewritten in place (at most 5 times a second) once the work has run for a
// second, and cleared when it ends; elsewhere (a log, a render farm's job output) plain lines: one a unit
// for coarse work (frames of an animation, settings of a bench sweep), one a tenth of the total for fine
// work (rows of a reference image, voxel layers of a generated cloud), the latter only once the work has
// run for a second, so that quick work writes nothing. Disabled (--quiet) it writes nothing at all.
// NEBEL_PROGRESS_DELAY (seconds, default 1) sets that second: 0 shows every line at once (tests, logs).
//
// advance() may be called from any thread (TBB workers finishing rows); one of them prints.
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <mutex>
#include <string>

namespace nebel {

class Progress {
 public:
  enum class Lines {
    EachUnit,   // off a terminal a line per unit (frames, settings)
    EachTenth,  // off a terminal a line per tenth of the total (rows, layers)
  };
  // `prefix` starts every line ("nebel", "nebel reference"); `unit` names what is counted ("frame").
  Progress(std::string prefix, std::string unit, int64_t total, bool enabled, Lines lines = Lines::EachUnit);
  ~Progress();
  Progress(const Progress&) = delete;
  Progress& operator=(const Progress&) = delete;

  void advance(int64_t n = 1);
  // "3/24, 0.52 a second, 40 s left" ("3/24, 40 s left" without the rate): for callers that print a
  // line of their own per unit (bench).
  std::string status(int64_t done, bool withRate = true) const;
  bool enabled() const { return enabled_; }

  static std::string duration(double seconds);  // "12 s", "7 min", "2.5 h"

 private:
  double seconds() const;
  void print(int64_t done);

  std::string prefix_, unit_;
  int64_t total_;
  bool enabled_, tty_;
  Lines lines_;
  double delay_;
  std::chrono::steady_clock::time_point start_;
  std::atomic<int64_t> done_{0};
  std::mutex printing_;
  int64_t lastTenth_ = 0;  // off a terminal, EachTenth: the last tenth printed
  double lastShown_ = -1.0;
  bool shown_ = false;  // a terminal line to clear
};

}  // namespace nebel
