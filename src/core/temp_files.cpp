// The signal-safe registry of temporary files (temp_files.h).
#include "core/temp_files.h"

#include <atomic>
#include <csignal>
#include <cstdlib>
#include <cstring>
#include <unistd.h>

namespace nebel {
namespace {

// Append-only chunks of slots, each slot null or a NUL-terminated path owned by its TrackedTemp. The
// handler only loads atomics and reads strings that stay alive while registered; nothing it touches
// is ever freed under it (a slot is emptied before its string is freed, and chunks are never freed).
constexpr size_t kChunkSlots = 1024;
struct Chunk {
  std::atomic<char*> slots[kChunkSlots] = {};
  std::atomic<Chunk*> next{nullptr};
};
Chunk gFirst;
std::atomic<size_t> gHint{0};  // a slot index to start looking from: registrations mostly append
static_assert(std::atomic<char*>::is_always_lock_free, "the handler loads slot pointers");

extern "C" void removeTempsAndReraise(int sig) {
  for (Chunk* c = &gFirst; c; c = c->next.load())
    for (std::atomic<char*>& slot : c->slots)
      if (char* path = slot.load()) ::unlink(path);
  std::signal(sig, SIG_DFL);
  std::raise(sig);
}

std::atomic<char*>* claimSlot(char* path) {
  for (int pass = 0; pass < 2; ++pass) {
    size_t index = 0;
    const size_t start = pass == 0 ? gHint.load() : 0;
    for (Chunk* c = &gFirst;; c = c->next.load()) {
      for (size_t i = 0; i < kChunkSlots; ++i, ++index) {
        if (index < start) continue;
        char* expected = nullptr;
        if (c->slots[i].compare_exchange_strong(expected, path)) {
          gHint.store(index + 1);
          return &c->slots[i];
        }
      }
      if (!c->next.load()) {
        if (pass == 0 && start > 0) break;  // look again from the start before growing
        Chunk* grown = new Chunk;
        Chunk* none = nullptr;
        if (!c->next.compare_exchange_strong(none, grown)) delete grown;
      }
    }
  }
  return nullptr;  // not reached: the second pass grows until a slot is free
}

}  // namespace

TrackedTemp::TrackedTemp(const std::filesystem::path& path) : path_(path) {
  const std::string& text = path_.native();
  copy_ = new char[text.size() + 1];
  std::memcpy(copy_, text.c_str(), text.size() + 1);
  slot_ = claimSlot(copy_);
}

TrackedTemp::~TrackedTemp() {
  if (slot_) slot_->store(nullptr);
  delete[] copy_;
}

void installTempFileCleanup() {
  struct sigaction sa {};
  sa.sa_handler = removeTempsAndReraise;
  sigemptyset(&sa.sa_mask);
  for (int sig : {SIGINT, SIGTERM, SIGHUP}) sigaction(sig, &sa, nullptr);
}

void injectSignalInWrite() {
  const char* v = std::getenv("NEBEL_INJECT_SIGNAL_IN_WRITE");
  if (!v) return;
  if (std::strcmp(v, "TERM") == 0) std::raise(SIGTERM);
  if (std::strcmp(v, "INT") == 0) std::raise(SIGINT);
}

}  // namespace nebel
