// The viewer's loader: the scene file and its volume meshes on a worker thread (CPU), then the Renderer
// once the main thread grants the device (the GPU phase, during which the main thread makes no Vulkan
// calls, so the queue and the context's command pool are never used by two threads at once).
#pragma once

#include "render/renderer.h"
#include "viewer/view_settings.h"

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <filesystem>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

namespace nebel {

// A file's modification time and size: the viewer reloads the scene when they change.
struct FileStamp {
  std::filesystem::file_time_type time{};
  uintmax_t size = 0;
  bool exists = false;
  bool operator==(const FileStamp&) const = default;
};
FileStamp stampOf(const std::filesystem::path& p);

struct SceneData {
  SceneDesc desc;
  std::vector<LatticeMesh> meshes;  // kept for rebuilds
  bool hasBounds = false;
  glm::dvec3 lo{0.0}, hi{0.0};  // volumes and terrain (F frames them)
};

struct BuildJob {
  bool parse = false;  // read the file (first load, reload); else rebuild from `data`
  std::string file;
  std::vector<std::string> overrides;
  std::shared_ptr<const SceneData> data;
  ViewSettings settings;
  int width = 0, height = 0;
};

struct BuildResult {
  bool parsed = false;
  std::shared_ptr<const SceneData> data;  // parsed: the new scene; else the job's
  std::unique_ptr<Renderer> renderer;
  SceneDesc effective;
  ViewSettings settings;
  int width = 0, height = 0;
  std::string error;  // set: no renderer (the message names the file or key)
  double ms = 0.0;
};

class Loader {
 public:
  enum class Phase { Idle, Cpu, WaitGpu, Gpu, Done };
  explicit Loader(vk::Context& ctx) : ctx_(ctx) {}
  ~Loader();  // a job still running is stopped before its GPU phase, or waited for inside it
  Loader(const Loader&) = delete;
  Loader& operator=(const Loader&) = delete;

  Phase phase() const { return phase_.load(); }
  bool busy() const { return phase_.load() != Phase::Idle; }
  std::string status() const;  // what the worker does now, for the title and the panel
  double elapsedMs() const;

  void start(BuildJob job);
  // Main thread, between frames: lets a waiting worker build on the device.
  void grantGpu();
  // The finished job's result (then Idle), or nothing while it runs.
  std::optional<BuildResult> take();

 private:
  using Clock = std::chrono::steady_clock;
  void setStatus(const std::string& s);
  void work(BuildJob job);

  vk::Context& ctx_;
  std::thread thread_;
  mutable std::mutex mutex_;
  std::condition_variable cv_;
  std::atomic<Phase> phase_{Phase::Idle};
  bool cancel_ = false;
  std::string status_;
  Clock::time_point started_ = Clock::now();
  BuildResult result_;
};

}  // namespace nebel
