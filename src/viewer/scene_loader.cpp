// The loader's worker (see scene_loader.h): parse, mesh, wait for the device, build the Renderer.
#include "viewer/scene_loader.h"

#include "terrain/geotiff.h"
#include "terrain/terrain_data.h"

#include "core/camera.h"
#include "core/error.h"
#include "vk/vk.h"
#include "volume/procedural_volume.h"

#include <algorithm>

namespace nebel {
namespace {

// The whole scene's bounds: every volume's lattice and the terrain's footprint up to its height scale.
void addBounds(SceneData& d, const glm::dvec3& lo, const glm::dvec3& hi) {
  d.lo = d.hasBounds ? glm::min(d.lo, lo) : lo;
  d.hi = d.hasBounds ? glm::max(d.hi, hi) : hi;
  d.hasBounds = true;
}

}  // namespace

FileStamp stampOf(const std::filesystem::path& p) {
  FileStamp s;
  std::error_code ec;
  s.time = std::filesystem::last_write_time(p, ec);
  if (ec) return s;
  s.size = std::filesystem::file_size(p, ec);
  s.exists = !ec;
  return s;
}

Loader::~Loader() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    cancel_ = true;
  }
  cv_.notify_all();
  if (thread_.joinable()) thread_.join();
}

std::string Loader::status() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return status_;
}

double Loader::elapsedMs() const { return std::chrono::duration<double, std::milli>(Clock::now() - started_).count(); }

void Loader::start(BuildJob job) {
  NEBEL_CHECK(phase_.load() == Phase::Idle, "loader busy");
  if (thread_.joinable()) thread_.join();
  started_ = Clock::now();
  phase_ = Phase::Cpu;
  setStatus(job.parse ? "reading the scene" : "rebuilding");
  thread_ = std::thread([this, job = std::move(job)]() mutable { work(std::move(job)); });
}

void Loader::grantGpu() {
  std::lock_guard<std::mutex> lock(mutex_);
  if (phase_.load() == Phase::WaitGpu) phase_ = Phase::Gpu;
  cv_.notify_all();
}

std::optional<BuildResult> Loader::take() {
  if (phase_.load() != Phase::Done) return std::nullopt;
  thread_.join();
  phase_ = Phase::Idle;
  return std::move(result_);
}

void Loader::setStatus(const std::string& s) {
  std::lock_guard<std::mutex> lock(mutex_);
  status_ = s;
}

void Loader::work(BuildJob job) {
  BuildResult r;
  r.settings = job.settings;
  r.width = job.width;
  r.height = job.height;
  try {
    std::shared_ptr<const SceneData> data = job.data;
    if (job.parse) {
      auto d = std::make_shared<SceneData>();
      d->desc = loadScene(job.file, job.overrides);
      resolveTerrainGeoreference(d->desc);
      // fov_x_deg / focal_length_mm for the window's aspect when it loads (a resize keeps the vertical angle).
      resolveFov(d->desc.camera, std::max(job.width, 1), std::max(job.height, 1));
      Camera::fromDesc(d->desc.camera, std::max(job.width, 1), std::max(job.height, 1));  // validates
      for (size_t i = 0; i < d->desc.volumes.size(); ++i) {
        setStatus(fmt::format("meshing volume {}/{}", i + 1, d->desc.volumes.size()));
        d->meshes.push_back(loadSceneVolume(d->desc.volumes[i], i));
        glm::dvec3 lo, hi;
        d->meshes.back().worldBounds(lo, hi);
        addBounds(*d, lo, hi);
      }
      if (d->desc.terrain.enabled) {
        const TerrainDesc& t = d->desc.terrain;
        addBounds(*d, glm::dvec3(-0.5 * t.sizeMetres.x, 0.0, -0.5 * t.sizeMetres.y),
                  glm::dvec3(0.5 * t.sizeMetres.x, t.heightScale, 0.5 * t.sizeMetres.y));
      }
      data = d;
      r.parsed = true;
    }
    r.data = data;
    r.effective = effectiveScene(data->desc, job.settings, job.width, job.height);
    // The terrain's maps and LODs before the device is ours: from the effective scene (the fog toggle
    // merges the ground fog into the terrain's LOD).
    std::shared_ptr<const TerrainData> terrain;
    if (r.effective.terrain.enabled) {
      setStatus("loading the terrain");
      terrain = std::make_shared<const TerrainData>(loadTerrain(r.effective));
    }
    {
      std::unique_lock<std::mutex> lock(mutex_);
      status_ = "waiting for the device";
      phase_ = Phase::WaitGpu;
      cv_.wait(lock, [&] { return phase_.load() == Phase::Gpu || cancel_; });
      if (cancel_) {
        phase_ = Phase::Done;
        return;
      }
      status_ = "building the GPU side";
    }
    static const std::vector<LatticeMesh> kNoMeshes;
    r.renderer = std::make_unique<Renderer>(ctx_, r.effective, job.width, job.height,
                                            r.effective.volumes.empty() ? kNoMeshes : data->meshes, std::move(terrain));
  } catch (const UserError& e) {
    r.error = e.what();
  } catch (const vk::VulkanError& e) {
    r.error = e.what();
  } catch (const std::bad_alloc&) {
    r.error = "out of memory";
  } catch (const std::exception& e) {
    r.error = e.what();
  }
  r.ms = elapsedMs();
  std::lock_guard<std::mutex> lock(mutex_);
  result_ = std::move(r);
  phase_ = Phase::Done;
}

}  // namespace nebel
