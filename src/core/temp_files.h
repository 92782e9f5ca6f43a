// Temporary files that an interrupted run must not leave behind. Writers register each temporary while
// it exists; on SIGINT, SIGTERM or SIGHUP the handler (installed once by main) unlinks every registered
// path and re-raises the signal with its default action, so the exit status still says which signal.
// The registry is a list of slots written with atomics only: safe to read from the handler.
#pragma once

#include <atomic>
#include <filesystem>

namespace nebel {

// Registers `path` for the lifetime of this object (the file itself is neither created nor removed
// here); any number may be live at once (a long series stages two outputs a step).
class TrackedTemp {
 public:
  explicit TrackedTemp(const std::filesystem::path& path);
  ~TrackedTemp();
  TrackedTemp(const TrackedTemp&) = delete;
  TrackedTemp& operator=(const TrackedTemp&) = delete;
  const std::filesystem::path& path() const { return path_; }

 private:
  std::filesystem::path path_;
  char* copy_ = nullptr;                 // what the handler unlinks
  std::atomic<char*>* slot_ = nullptr;
};

// Installs the handler for SIGINT, SIGTERM and SIGHUP (idempotent).
void installTempFileCleanup();

// Test hook: NEBEL_INJECT_SIGNAL_IN_WRITE=TERM|INT raises that signal here. Writers call it once their
// temporary is complete and before it is renamed into place: the moment an interruption hurts most.
void injectSignalInWrite();

}  // namespace nebel
