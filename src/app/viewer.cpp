// `nebel view`: window, swapchain, present pass, input, overlay, live reload, scripted runs.
//
// One code path with `nebel render`: a nebel::Renderer renders each frame into its RGBA32F linear target
// (renderFrame, exactly as render does), then the present pass maps that target into the sRGB swapchain
// image with PNG output's display mapping. Screenshots are the target's readback written by writeImage,
// so they are byte for byte what `nebel render -o` writes for the same camera, size and settings.
//
// Threads: scene files are read and volumes meshed on a worker thread (the window keeps presenting a
// loading screen, or the last good scene); the worker then builds the Renderer while the main thread
// leaves Vulkan alone (it only pumps window events), so the queue and the context's command pool are
// never used by two threads at once. Toggles, method and quality changes and window resizes rebuild the
// Renderer from the kept SceneDesc and meshes the same way.
//
// Scripted input (hidden --events "..." or --script FILE; entries separated by ';' or new lines):
//   FRAME:drag left|middle|right|shift-left X0 Y0 X1 Y1   press, move in 4 steps, release (window pixels)
//   FRAME:wheel DY                                       one scroll of DY steps
//   FRAME:key NAME                                       press and release (A-Z, 0-9, esc, shift)
//   FRAME:hold NAME N                                    press now, release N frames later (fly keys)
//   FRAME:resize W H                                     glfwSetWindowSize, waits for the new framebuffer
//   FRAME:minimise N [close]                             iconify, a zero-size framebuffer for N idle loop
//                                                        iterations, then restore (or close while minimised)
//   FRAME:copy SRC DST                                   copy a file (a scene edit on disk, for reload tests)
//   FRAME:close                                          ask the window to close
// Events for frame k are delivered, through the same handlers as GLFW's callbacks, before frame k renders
// (frames count from 0, only frames rendered by a Renderer count). In scripted and --frames runs the
// viewer waits for every load and rebuild before the next frame, so the result does not depend on timing.
#include "app/viewer.h"
#include "app/outputs.h"

#include "app/commands.h"

#include "core/camera.h"
#include "core/error.h"
#include "core/image_io.h"
#include "core/scene.h"
#include "core/tonemap.h"
#include "render/renderer.h"
#include "vk/context.h"
#include "vk/pipeline.h"
#include "vk/resources.h"
#include "vk/swapchain.h"
#include "volume/procedural_volume.h"

#define GLFW_INCLUDE_VULKAN
#include <GLFW/glfw3.h>

#ifdef NEBEL_HAVE_IMGUI
#include <imgui.h>
#include <backends/imgui_impl_glfw.h>
#include <backends/imgui_impl_vulkan.h>
#endif

#include <nlohmann/json.hpp>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <mutex>
#include <numbers>
#include <optional>
#include <set>
#include <sstream>
#include <thread>
#include <unistd.h>

namespace nebel {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

double msSince(Clock::time_point t0) { return std::chrono::duration<double, std::milli>(Clock::now() - t0).count(); }

// ---------------------------------------------------------------------------------------------------
// Settings the keys change, and the scene they give.

enum class Quality { Scene, Draft, Fine };
const char* qualityName(Quality q) { return q == Quality::Draft ? "draft" : q == Quality::Fine ? "fine" : "scene"; }
const char* methodName(VolumeMethod m) {
  return m == VolumeMethod::Pcp ? "pcp" : m == VolumeMethod::Exact ? "exact" : "preintegrated";
}

struct ViewSettings {
  bool fog = true, clouds = true, terrain = true;
  int method = -1;  // -1: each volume as the scene says; else a VolumeMethod for all
  Quality quality = Quality::Scene;
  bool operator==(const ViewSettings&) const = default;
};

// What a Renderer is (to be) built for: settings and size.
struct BuildTarget {
  ViewSettings settings;
  int width = 0, height = 0;
  bool operator==(const BuildTarget&) const = default;
};

// The presets (L): draft = coarser terrain LOD and table, fine = finer; "scene" = the file's values.
struct QualityPreset {
  double lodFactor;
  glm::ivec3 table;
};
QualityPreset preset(Quality q) {
  if (q == Quality::Draft) return {0.25, {32, 32, 16}};
  return {4.0, {192, 192, 96}};  // 57 MB of RGBA32F table (the default 128 x 128 x 64 is 16 MB)
}

SceneDesc effectiveScene(const SceneDesc& base, const ViewSettings& s, int width, int height) {
  SceneDesc e = base;
  e.image.width = width;
  e.image.height = height;
  if (!s.terrain) e.terrain.enabled = false;
  if (!s.fog || !e.terrain.enabled) e.fog.enabled = false;
  if (!s.clouds) e.volumes.clear();
  if (s.method >= 0)
    for (VolumeDesc& v : e.volumes) v.method = VolumeMethod(s.method);
  if (s.quality != Quality::Scene) {
    QualityPreset p = preset(s.quality);
    e.terrain.lodRes = base.terrain.lodRes * p.lodFactor;
    e.quality.preintTable = p.table;
  }
  return e;
}

std::string jsonText(const nlohmann::json& j) { return j.dump(); }  // shortest round-trip doubles

// `nebel render --set` assignments that reproduce the settings (where a key can express them).
std::vector<std::string> settingAssignments(const SceneDesc& base, const ViewSettings& s, bool& complete) {
  std::vector<std::string> out;
  complete = true;
  if (!s.clouds && !base.volumes.empty()) out.push_back("volumes=[]");
  if (s.clouds && s.method >= 0)
    for (size_t i = 0; i < base.volumes.size(); ++i)
      out.push_back("volumes." + std::to_string(i) + ".method=" + methodName(VolumeMethod(s.method)));
  if (s.quality != Quality::Scene) {
    QualityPreset p = preset(s.quality);
    if (base.terrain.enabled) out.push_back("terrain.lod.res=" + jsonText(base.terrain.lodRes * p.lodFactor));
    out.push_back("quality.preint_table=" + jsonText({p.table.x, p.table.y, p.table.z}));
  }
  if ((!s.terrain && base.terrain.enabled) || (!s.fog && base.fog.enabled)) complete = false;  // no key removes them
  return out;
}

nlohmann::json vec3Json(const glm::dvec3& v) { return {v.x, v.y, v.z}; }

std::vector<std::string> cameraAssignments(const CameraDesc& c) {
  return {"camera.position=" + jsonText(vec3Json(c.position)), "camera.look_at=" + jsonText(vec3Json(c.lookAt)),
          "camera.up=" + jsonText(vec3Json(c.up)), "camera.fov_y_deg=" + jsonText(c.fovYDeg),
          "camera.near=" + jsonText(c.nearMetres), "camera.far=" + jsonText(c.farMetres)};
}

bool sameCamera(const CameraDesc& a, const CameraDesc& b) {
  return a.position == b.position && a.lookAt == b.lookAt && a.up == b.up && a.fovYDeg == b.fovYDeg &&
         a.nearMetres == b.nearMetres && a.farMetres == b.farMetres;
}

// ---------------------------------------------------------------------------------------------------
// The camera controller: orbit about look_at, pan, zoom, fly; all on the scene's CameraDesc in double.

struct CameraControl {
  CameraDesc cam;

  glm::dvec3 upAxis() const { return glm::normalize(cam.up); }
  double distance() const { return glm::length(cam.position - cam.lookAt); }
  glm::dvec3 forward() const { return glm::normalize(cam.lookAt - cam.position); }
  glm::dvec3 right() const { return glm::normalize(glm::cross(forward(), upAxis())); }

  // dx, dy in pixels; 0.3 degrees a pixel. Pitch stays 2 degrees away from the up axis.
  void orbit(double dx, double dy) {
    const double k = glm::radians(0.3);
    glm::dvec3 up = upAxis();
    glm::dvec3 offset = cam.position - cam.lookAt;
    double r = glm::length(offset);
    glm::dvec3 dir = offset / r;
    double theta = std::acos(std::clamp(glm::dot(dir, up), -1.0, 1.0));  // from the up axis
    glm::dvec3 horiz = dir - up * glm::dot(dir, up);
    if (glm::length(horiz) < 1e-12) horiz = glm::cross(up, glm::dvec3(1.0, 0.0, 0.0));
    horiz = glm::normalize(horiz);
    double yaw = -dx * k;
    glm::dvec3 side = glm::cross(up, horiz);
    horiz = glm::normalize(horiz * std::cos(yaw) + side * std::sin(yaw));
    const double minAngle = glm::radians(2.0);
    theta = std::clamp(theta - dy * k, minAngle, std::numbers::pi - minAngle);
    cam.position = cam.lookAt + r * (up * std::cos(theta) + horiz * std::sin(theta));
  }

  // Moves eye and look_at in the image plane so the point at look_at's depth follows the cursor.
  void pan(double dx, double dy, int viewportHeight) {
    double metresPerPixel = 2.0 * distance() * std::tan(glm::radians(cam.fovYDeg) * 0.5) / std::max(1, viewportHeight);
    glm::dvec3 r = right();
    glm::dvec3 u = glm::cross(r, forward());
    glm::dvec3 move = (-dx * r + dy * u) * metresPerPixel;
    cam.position += move;
    cam.lookAt += move;
  }

  // steps > 0: closer (15% a step), never nearer to look_at than twice the near plane.
  void zoom(double steps) {
    glm::dvec3 offset = cam.position - cam.lookAt;
    double r = glm::length(offset);
    double target = std::max(r * std::pow(0.85, steps), 2.0 * cam.nearMetres);
    cam.position = cam.lookAt + offset * (target / r);
  }

  // Fly: move by `dir` (camera-forward, right, world-up components) at half the orbit distance a second.
  void fly(glm::dvec3 dir, double seconds, bool fast) {
    if (dir == glm::dvec3(0.0)) return;
    double speed = std::max(distance(), 10.0 * cam.nearMetres) * 0.5 * (fast ? 4.0 : 1.0);
    glm::dvec3 move = (dir.x * forward() + dir.y * right() + dir.z * upAxis()) * speed * seconds;
    cam.position += move;
    cam.lookAt += move;
  }

  // Looks at the box from the current direction, near enough that it fills the view.
  void frame(const glm::dvec3& lo, const glm::dvec3& hi, double aspect) {
    glm::dvec3 centre = 0.5 * (lo + hi);
    double radius = std::max(0.5 * glm::length(hi - lo), 1e-3);
    double halfY = glm::radians(cam.fovYDeg) * 0.5;
    double halfX = std::atan(std::tan(halfY) * aspect);
    double dist = radius / std::sin(std::min(halfX, halfY));
    glm::dvec3 f = forward();
    cam.lookAt = centre;
    cam.position = centre - f * dist;
    if (cam.farMetres < dist + 2.0 * radius) cam.farMetres = (dist + 2.0 * radius) * 1.5;
  }
};

// ---------------------------------------------------------------------------------------------------
// Scripted input.

struct ScriptAction {
  std::string text;  // as written, for messages
  std::string verb;
  std::vector<std::string> args;
};

std::map<int, std::vector<ScriptAction>> parseScript(const std::string& source, const std::string& where) {
  std::map<int, std::vector<ScriptAction>> out;
  std::string entry;
  std::stringstream ss(source);
  std::vector<std::string> entries;
  for (std::string line; std::getline(ss, line);) {
    std::stringstream ls(line);
    for (std::string part; std::getline(ls, part, ';');) entries.push_back(part);
  }
  for (const std::string& raw : entries) {
    std::string e = raw;
    e.erase(0, e.find_first_not_of(" \t\r"));
    e.erase(e.find_last_not_of(" \t\r") + 1);
    if (e.empty() || e[0] == '#') continue;
    size_t colon = e.find(':');
    if (colon == std::string::npos) fail("{}: '{}': expected FRAME:ACTION", where, e);
    char* end = nullptr;
    long frame = std::strtol(e.c_str(), &end, 10);
    if (end != e.c_str() + colon || frame < 0) fail("{}: '{}': FRAME must be a number >= 0", where, e);
    ScriptAction a;
    a.text = e;
    std::stringstream as(e.substr(colon + 1));
    as >> a.verb;
    for (std::string w; as >> w;) a.args.push_back(w);
    static const std::map<std::string, std::pair<size_t, size_t>> arity = {
        {"drag", {5, 5}}, {"wheel", {1, 1}}, {"key", {1, 1}}, {"hold", {2, 2}}, {"resize", {2, 2}},
        {"minimise", {1, 2}}, {"copy", {2, 2}}, {"close", {0, 0}}};
    auto it = arity.find(a.verb);
    if (it == arity.end()) fail("{}: '{}': unknown action '{}'", where, e, a.verb);
    if (a.args.size() < it->second.first || a.args.size() > it->second.second)
      fail("{}: '{}': '{}' takes {} argument(s)", where, e, a.verb, it->second.first);
    out[int(frame)].push_back(std::move(a));
  }
  for (auto& [frame, actions] : out)
    for (size_t i = 0; i + 1 < actions.size(); ++i)
      if (actions[i].verb == "minimise") fail("{}: '{}': minimise must be the last action of its frame", where, actions[i].text);
  return out;
}

int keyFromName(const std::string& name, const std::string& where) {
  std::string n = name;
  for (char& c : n) c = char(std::toupper((unsigned char)c));
  if (n.size() == 1 && n[0] >= 'A' && n[0] <= 'Z') return GLFW_KEY_A + (n[0] - 'A');
  if (n.size() == 1 && n[0] >= '0' && n[0] <= '9') return GLFW_KEY_0 + (n[0] - '0');
  if (n == "ESC" || n == "ESCAPE") return GLFW_KEY_ESCAPE;
  if (n == "SHIFT") return GLFW_KEY_LEFT_SHIFT;
  if (n == "SPACE") return GLFW_KEY_SPACE;
  fail("{}: unknown key '{}' (A-Z, 0-9, esc, shift, space)", where, name);
}

double numberArg(const ScriptAction& a, size_t i) {
  char* end = nullptr;
  double v = std::strtod(a.args[i].c_str(), &end);
  if (end == a.args[i].c_str() || *end) fail("script '{}': '{}' is not a number", a.text, a.args[i]);
  return v;
}

// ---------------------------------------------------------------------------------------------------
// The loader: scene file and meshes on a worker thread (CPU), then the Renderer when the main thread
// grants the device (GPU phase, during which the main thread makes no Vulkan calls).

struct FileStamp {
  fs::file_time_type time{};
  uintmax_t size = 0;
  bool exists = false;
  bool operator==(const FileStamp&) const = default;
};

FileStamp stampOf(const fs::path& p) {
  FileStamp s;
  std::error_code ec;
  s.time = fs::last_write_time(p, ec);
  if (ec) return s;
  s.size = fs::file_size(p, ec);
  s.exists = !ec;
  return s;
}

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
  std::string error;
  double ms = 0.0;
};

class Loader {
 public:
  enum class Phase { Idle, Cpu, WaitGpu, Gpu, Done };
  explicit Loader(vk::Context& ctx) : ctx_(ctx) {}
  ~Loader() {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      cancel_ = true;
    }
    cv_.notify_all();
    if (thread_.joinable()) thread_.join();
  }

  Phase phase() const { return phase_.load(); }
  bool busy() const { return phase_.load() != Phase::Idle; }
  std::string status() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return status_;
  }
  double elapsedMs() const { return msSince(started_); }

  void start(BuildJob job) {
    NEBEL_CHECK(phase_.load() == Phase::Idle, "loader busy");
    if (thread_.joinable()) thread_.join();
    started_ = Clock::now();
    phase_ = Phase::Cpu;
    setStatus(job.parse ? "reading the scene" : "rebuilding");
    thread_ = std::thread([this, job = std::move(job)]() mutable { work(std::move(job)); });
  }

  // Main thread, between frames: lets a waiting worker build on the device.
  void grantGpu() {
    std::lock_guard<std::mutex> lock(mutex_);
    if (phase_.load() == Phase::WaitGpu) phase_ = Phase::Gpu;
    cv_.notify_all();
  }

  std::optional<BuildResult> take() {
    if (phase_.load() != Phase::Done) return std::nullopt;
    thread_.join();
    phase_ = Phase::Idle;
    return std::move(result_);
  }

 private:
  void setStatus(const std::string& s) {
    std::lock_guard<std::mutex> lock(mutex_);
    status_ = s;
  }

  void work(BuildJob job) {
    BuildResult r;
    r.settings = job.settings;
    r.width = job.width;
    r.height = job.height;
    try {
      std::shared_ptr<const SceneData> data = job.data;
      if (job.parse) {
        auto d = std::make_shared<SceneData>();
        d->desc = loadScene(job.file, job.overrides);
        Camera::fromDesc(d->desc.camera, std::max(job.width, 1), std::max(job.height, 1));  // validates
        for (size_t i = 0; i < d->desc.volumes.size(); ++i) {
          setStatus(fmt::format("meshing volume {}/{}", i + 1, d->desc.volumes.size()));
          d->meshes.push_back(loadSceneVolume(d->desc.volumes[i]));
          glm::dvec3 lo, hi;
          d->meshes.back().worldBounds(lo, hi);
          d->lo = d->hasBounds ? glm::min(d->lo, lo) : lo;
          d->hi = d->hasBounds ? glm::max(d->hi, hi) : hi;
          d->hasBounds = true;
        }
        if (d->desc.terrain.enabled) {
          glm::dvec3 lo(-0.5 * d->desc.terrain.sizeMetres.x, 0.0, -0.5 * d->desc.terrain.sizeMetres.y);
          glm::dvec3 hi(0.5 * d->desc.terrain.sizeMetres.x, d->desc.terrain.heightScale, 0.5 * d->desc.terrain.sizeMetres.y);
          d->lo = d->hasBounds ? glm::min(d->lo, lo) : lo;
          d->hi = d->hasBounds ? glm::max(d->hi, hi) : hi;
          d->hasBounds = true;
        }
        data = d;
        r.parsed = true;
      }
      r.data = data;
      r.effective = effectiveScene(data->desc, job.settings, job.width, job.height);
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
                                              r.effective.volumes.empty() ? kNoMeshes : data->meshes);
    } catch (const UserError& e) {
      r.error = e.what();
    } catch (const vk::VulkanError& e) {
      r.error = e.what();
    } catch (const std::bad_alloc&) {
      r.error = "out of memory";
    } catch (const std::exception& e) {
      r.error = e.what();
    }
    r.ms = msSince(started_);
    std::lock_guard<std::mutex> lock(mutex_);
    result_ = std::move(r);
    phase_ = Phase::Done;
  }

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

// ---------------------------------------------------------------------------------------------------
// GLFW session and window.

std::string g_glfwError;
void glfwErrorCallback(int code, const char* message) { g_glfwError = fmt::format("{} (GLFW error {:#x})", message ? message : "", code); }

struct GlfwSession {
  GlfwSession() {
    glfwSetErrorCallback(glfwErrorCallback);
    if (!glfwInit()) fail("cannot open a window: {}", g_glfwError.empty() ? "glfwInit failed" : g_glfwError);
  }
  ~GlfwSession() { glfwTerminate(); }
};

struct Window {
  GLFWwindow* handle = nullptr;
  Window(int w, int h, const char* title) {
    glfwWindowHint(GLFW_CLIENT_API, GLFW_NO_API);
    glfwWindowHint(GLFW_RESIZABLE, GLFW_TRUE);
    handle = glfwCreateWindow(w, h, title, nullptr, nullptr);
    if (!handle) fail("cannot open a {}x{} window: {}", w, h, g_glfwError);
  }
  ~Window() { glfwDestroyWindow(handle); }
};

// ---------------------------------------------------------------------------------------------------
// The overlay: Dear ImGui (GLFW + Vulkan backends of Debian's libimgui-dev 1.86, whose Vulkan backend
// needs a render pass: one that loads the presented image and leaves it ready to present).

#ifdef NEBEL_HAVE_IMGUI
void imguiCheck(VkResult r) {
  if (r < 0) throw vk::VulkanError(fmt::format("Dear ImGui's Vulkan backend: {}", vk::resultName(r)), r);
}

class Overlay {
 public:
  Overlay(vk::Context& ctx, GLFWwindow* window, const vk::Swapchain& swapchain) : ctx_(ctx) {
    VkAttachmentDescription att{};
    att.format = swapchain.format();
    att.samples = VK_SAMPLE_COUNT_1_BIT;
    att.loadOp = VK_ATTACHMENT_LOAD_OP_LOAD;
    att.storeOp = VK_ATTACHMENT_STORE_OP_STORE;
    att.stencilLoadOp = VK_ATTACHMENT_LOAD_OP_DONT_CARE;
    att.stencilStoreOp = VK_ATTACHMENT_STORE_OP_DONT_CARE;
    att.initialLayout = VK_IMAGE_LAYOUT_COLOR_ATTACHMENT_OPTIMAL;
    att.finalLayout = VK_IMAGE_LAYOUT_PRESENT_SRC_KHR;
    VkAttachmentReference ref{0, VK_IMAGE_LAYOUT_COLOR_ATTACHMENT_OPTIMAL};
    VkSubpassDescription sub{};
    sub.pipelineBindPoint = VK_PIPELINE_BIND_POINT_GRAPHICS;
    sub.colorAttachmentCount = 1;
    sub.pColorAttachments = &ref;
    VkSubpassDependency deps[2] = {};
    deps[0].srcSubpass = VK_SUBPASS_EXTERNAL;
    deps[0].dstSubpass = 0;
    deps[0].srcStageMask = VK_PIPELINE_STAGE_COLOR_ATTACHMENT_OUTPUT_BIT | VK_PIPELINE_STAGE_TRANSFER_BIT;
    deps[0].srcAccessMask = VK_ACCESS_COLOR_ATTACHMENT_WRITE_BIT | VK_ACCESS_TRANSFER_READ_BIT;
    deps[0].dstStageMask = VK_PIPELINE_STAGE_COLOR_ATTACHMENT_OUTPUT_BIT;
    deps[0].dstAccessMask = VK_ACCESS_COLOR_ATTACHMENT_READ_BIT | VK_ACCESS_COLOR_ATTACHMENT_WRITE_BIT;
    deps[1].srcSubpass = 0;
    deps[1].dstSubpass = VK_SUBPASS_EXTERNAL;
    deps[1].srcStageMask = VK_PIPELINE_STAGE_COLOR_ATTACHMENT_OUTPUT_BIT;
    deps[1].srcAccessMask = VK_ACCESS_COLOR_ATTACHMENT_WRITE_BIT;
    deps[1].dstStageMask = VK_PIPELINE_STAGE_BOTTOM_OF_PIPE_BIT;
    deps[1].dstAccessMask = 0;
    VkRenderPassCreateInfo rp{VK_STRUCTURE_TYPE_RENDER_PASS_CREATE_INFO};
    rp.attachmentCount = 1;
    rp.pAttachments = &att;
    rp.subpassCount = 1;
    rp.pSubpasses = &sub;
    rp.dependencyCount = 2;
    rp.pDependencies = deps;
    VK_CHECK(vkCreateRenderPass(ctx.device, &rp, nullptr, &renderPass_));
    format_ = swapchain.format();

    VkDescriptorPoolSize size{VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER, 4};
    VkDescriptorPoolCreateInfo pi{VK_STRUCTURE_TYPE_DESCRIPTOR_POOL_CREATE_INFO};
    pi.flags = VK_DESCRIPTOR_POOL_CREATE_FREE_DESCRIPTOR_SET_BIT;
    pi.maxSets = 4;
    pi.poolSizeCount = 1;
    pi.pPoolSizes = &size;
    VK_CHECK(vkCreateDescriptorPool(ctx.device, &pi, nullptr, &pool_));

    IMGUI_CHECKVERSION();
    ImGui::CreateContext();
    ImGui::GetIO().IniFilename = nullptr;  // no imgui.ini in the working directory
    ImGui::StyleColorsDark();
    ImGui_ImplGlfw_InitForVulkan(window, true);  // chains to the viewer's callbacks, installed before
    glfwReady_ = true;
    ImGui_ImplVulkan_InitInfo info{};
    info.Instance = ctx.instance;
    info.PhysicalDevice = ctx.physicalDevice;
    info.Device = ctx.device;
    info.QueueFamily = ctx.queueFamily;
    info.Queue = ctx.queue;
    info.DescriptorPool = pool_;
    info.MinImageCount = 2;
    info.ImageCount = std::max(2u, swapchain.imageCount());
    info.MSAASamples = VK_SAMPLE_COUNT_1_BIT;
    info.CheckVkResultFn = imguiCheck;
    ImGui_ImplVulkan_Init(&info, renderPass_);
    vulkanReady_ = true;
    ctx.submitOnce([](VkCommandBuffer cmd) { ImGui_ImplVulkan_CreateFontsTexture(cmd); });
    ImGui_ImplVulkan_DestroyFontUploadObjects();
  }

  ~Overlay() {
    vkDeviceWaitIdle(ctx_.device);
    if (vulkanReady_) ImGui_ImplVulkan_Shutdown();
    if (glfwReady_) ImGui_ImplGlfw_Shutdown();
    ImGui::DestroyContext();
    destroyFramebuffers();
    if (pool_) vkDestroyDescriptorPool(ctx_.device, pool_, nullptr);
    if (renderPass_) vkDestroyRenderPass(ctx_.device, renderPass_, nullptr);
  }

  bool wantsMouse() const { return ImGui::GetIO().WantCaptureMouse; }
  bool wantsKeyboard() const { return ImGui::GetIO().WantCaptureKeyboard; }

  // The panel: `lines` top-left, `help` (if any) below it.
  void build(const std::vector<std::string>& lines, const std::vector<std::string>& help) {
    ImGui_ImplVulkan_NewFrame();
    ImGui_ImplGlfw_NewFrame();
    ImGui::NewFrame();
    ImGui::SetNextWindowPos(ImVec2(6, 6));
    ImGui::SetNextWindowBgAlpha(0.55f);
    ImGuiWindowFlags flags = ImGuiWindowFlags_NoDecoration | ImGuiWindowFlags_AlwaysAutoResize |
                             ImGuiWindowFlags_NoSavedSettings | ImGuiWindowFlags_NoFocusOnAppearing |
                             ImGuiWindowFlags_NoNav | ImGuiWindowFlags_NoInputs;
    if (ImGui::Begin("nebel", nullptr, flags)) {
      for (const std::string& l : lines) ImGui::TextUnformatted(l.c_str());
      if (!help.empty()) {
        ImGui::Separator();
        for (const std::string& l : help) ImGui::TextUnformatted(l.c_str());
      }
    }
    ImGui::End();
    ImGui::Render();
  }

  // Draws the panel over image `index` and leaves it in PRESENT_SRC_KHR (the render pass's final layout).
  void record(VkCommandBuffer cmd, const vk::Swapchain& swapchain, uint32_t index) {
    NEBEL_CHECK(swapchain.format() == format_, "the swapchain changed format");
    if (generation_ != swapchain.generation()) {
      destroyFramebuffers();
      for (uint32_t i = 0; i < swapchain.imageCount(); ++i) {
        VkImageView view = swapchain.view(i);
        VkFramebufferCreateInfo fi{VK_STRUCTURE_TYPE_FRAMEBUFFER_CREATE_INFO};
        fi.renderPass = renderPass_;
        fi.attachmentCount = 1;
        fi.pAttachments = &view;
        fi.width = swapchain.extent().width;
        fi.height = swapchain.extent().height;
        fi.layers = 1;
        VkFramebuffer fb;
        VK_CHECK(vkCreateFramebuffer(ctx_.device, &fi, nullptr, &fb));
        framebuffers_.push_back(fb);
      }
      generation_ = swapchain.generation();
    }
    VkRenderPassBeginInfo bi{VK_STRUCTURE_TYPE_RENDER_PASS_BEGIN_INFO};
    bi.renderPass = renderPass_;
    bi.framebuffer = framebuffers_[index];
    bi.renderArea = {{0, 0}, swapchain.extent()};
    vkCmdBeginRenderPass(cmd, &bi, VK_SUBPASS_CONTENTS_INLINE);
    ImGui_ImplVulkan_RenderDrawData(ImGui::GetDrawData(), cmd);
    vkCmdEndRenderPass(cmd);
  }

 private:
  void destroyFramebuffers() {
    for (VkFramebuffer fb : framebuffers_) vkDestroyFramebuffer(ctx_.device, fb, nullptr);
    framebuffers_.clear();
    generation_ = 0;
  }

  vk::Context& ctx_;
  VkRenderPass renderPass_ = VK_NULL_HANDLE;
  VkDescriptorPool pool_ = VK_NULL_HANDLE;
  VkFormat format_ = VK_FORMAT_UNDEFINED;
  std::vector<VkFramebuffer> framebuffers_;
  uint64_t generation_ = 0;
  bool glfwReady_ = false, vulkanReady_ = false;
};
#else
class Overlay {  // without Dear ImGui: the overlay goes to the window title (and stdout with -v)
 public:
  Overlay(vk::Context&, GLFWwindow*, const vk::Swapchain&) {}
  bool wantsMouse() const { return false; }
  bool wantsKeyboard() const { return false; }
  void build(const std::vector<std::string>&, const std::vector<std::string>&) {}
  void record(VkCommandBuffer, const vk::Swapchain&, uint32_t) {}
};
#endif

constexpr bool kHaveImgui =
#ifdef NEBEL_HAVE_IMGUI
    true;
#else
    false;
#endif

const std::vector<std::string> kHelp = {
    "left drag: orbit    middle or shift+left drag: pan",
    "wheel or right drag: zoom",
    "W A S D: fly    Q E: down, up    shift: faster",
    "F: frame the scene    R: reset to the scene's camera",
    "G: fog    C: clouds    T: terrain",
    "M: method (pcp, preintegrated, exact)",
    "L: quality (scene, draft, fine)",
    "P: screenshot (PNG + EXR, as nebel render writes)",
    "H: this help    Esc: quit",
};

// ---------------------------------------------------------------------------------------------------
// The viewer.

struct PresentPush {
  glm::vec2 targetSize;
  glm::vec2 outputSize;
  float scale;
  uint32_t tonemap;
  uint32_t encodeSrgb;
};

// The present pass's command buffer (its own pool: the context's belongs to the Renderer) and fence.
struct FrameResources {
  vk::Context& ctx;
  VkCommandPool pool = VK_NULL_HANDLE;
  VkCommandBuffer cmd = VK_NULL_HANDLE;
  VkFence fence = VK_NULL_HANDLE;
  explicit FrameResources(vk::Context& c) : ctx(c) {
    VkCommandPoolCreateInfo pci{VK_STRUCTURE_TYPE_COMMAND_POOL_CREATE_INFO};
    pci.flags = VK_COMMAND_POOL_CREATE_RESET_COMMAND_BUFFER_BIT;
    pci.queueFamilyIndex = ctx.queueFamily;
    VK_CHECK(vkCreateCommandPool(ctx.device, &pci, nullptr, &pool));
    VkCommandBufferAllocateInfo ai{VK_STRUCTURE_TYPE_COMMAND_BUFFER_ALLOCATE_INFO};
    ai.commandPool = pool;
    ai.level = VK_COMMAND_BUFFER_LEVEL_PRIMARY;
    ai.commandBufferCount = 1;
    VkResult r = vkAllocateCommandBuffers(ctx.device, &ai, &cmd);
    if (r == VK_SUCCESS) {
      VkFenceCreateInfo fci{VK_STRUCTURE_TYPE_FENCE_CREATE_INFO};
      r = vkCreateFence(ctx.device, &fci, nullptr, &fence);
    }
    if (r != VK_SUCCESS) {
      vkDestroyCommandPool(ctx.device, pool, nullptr);
      VK_CHECK(r);
    }
  }
  ~FrameResources() {
    vkDeviceWaitIdle(ctx.device);
    if (fence) vkDestroyFence(ctx.device, fence, nullptr);
    vkDestroyCommandPool(ctx.device, pool, nullptr);  // frees cmd
  }
  FrameResources(const FrameResources&) = delete;
  FrameResources& operator=(const FrameResources&) = delete;
};

class Viewer {
 public:
  explicit Viewer(const ViewOptions& o) : o_(o) {
    if (!o.screenshot.empty()) {
      std::string ext = lowerExtension(o.screenshot);
      if (ext != ".png" && ext != ".exr") fail("--screenshot {}: unknown image format '{}' (use .exr or .png)", o.screenshot, ext);
    }
    if (!o.presentOut.empty() && lowerExtension(o.presentOut) != ".png")
      fail("--present-out {}: must be a .png file", o.presentOut);
    std::string scriptText = o.events;
    if (!o.scriptFile.empty()) {
      std::ifstream in(o.scriptFile);
      if (!in) fail("{}: cannot open script", o.scriptFile);
      std::stringstream ss;
      ss << in.rdbuf();
      scriptText += "\n" + ss.str();
      script_ = parseScript(scriptText, o.scriptFile);
    } else {
      script_ = parseScript(scriptText, "--events");
    }
    automated_ = o.frames > 0 || !script_.empty();
    // The window's size: --width/--height, else the scene's image size (read here once, cheaply, so an
    // unreadable scene is an error before any window opens).
    SceneDesc first = loadScene(o.scene, o.overrides);
    checkViewOutputs(o.screenshot, o.cameraOut, o.presentOut, first);
    int w = o.width ? o.width : first.image.width;
    int h = o.height ? o.height : first.image.height;
    sceneName_ = fs::path(o.scene).filename().string();
    stamp_ = stampOf(o.scene);

    glfw_ = std::make_unique<GlfwSession>();
    if (!glfwVulkanSupported()) fail("cannot open a window: GLFW finds no Vulkan loader with surface support");
    window_ = std::make_unique<Window>(w, h, ("nebel view - " + sceneName_ + " - loading").c_str());
    GLFWwindow* win = window_->handle;
    glfwSetWindowUserPointer(win, this);
    glfwSetKeyCallback(win, [](GLFWwindow* wnd, int key, int, int action, int mods) {
      auto* v = static_cast<Viewer*>(glfwGetWindowUserPointer(wnd));
      if (!v->overlay_ || !v->overlay_->wantsKeyboard()) v->onKey(key, action, mods);
    });
    glfwSetMouseButtonCallback(win, [](GLFWwindow* wnd, int button, int action, int mods) {
      auto* v = static_cast<Viewer*>(glfwGetWindowUserPointer(wnd));
      if (action == GLFW_RELEASE || !v->overlay_ || !v->overlay_->wantsMouse()) v->onMouseButton(button, action, mods);
    });
    glfwSetCursorPosCallback(win, [](GLFWwindow* wnd, double x, double y) {
      static_cast<Viewer*>(glfwGetWindowUserPointer(wnd))->onCursor(x, y);
    });
    glfwSetScrollCallback(win, [](GLFWwindow* wnd, double dx, double dy) {
      auto* v = static_cast<Viewer*>(glfwGetWindowUserPointer(wnd));
      if (!v->overlay_ || !v->overlay_->wantsMouse()) v->onScroll(dx, dy);
    });
    glfwSetFramebufferSizeCallback(win, [](GLFWwindow* wnd, int fw, int fh) {
      static_cast<Viewer*>(glfwGetWindowUserPointer(wnd))->onFramebufferSize(fw, fh);
    });
    glfwSetWindowIconifyCallback(win, [](GLFWwindow* wnd, int iconified) {
      static_cast<Viewer*>(glfwGetWindowUserPointer(wnd))->onIconify(iconified == GLFW_TRUE);
    });
    glfwGetFramebufferSize(win, &fbW_, &fbH_);
    lastGoodW_ = std::max(fbW_, 1);
    lastGoodH_ = std::max(fbH_, 1);

    vk::ContextOptions co;
    co.device = o.common.device;
    co.verbose = o.common.verbose;
    uint32_t n = 0;
    const char** exts = glfwGetRequiredInstanceExtensions(&n);
    if (!exts) fail("cannot open a window: {}", g_glfwError.empty() ? "no Vulkan surface extensions" : g_glfwError);
    co.instanceExtensions.assign(exts, exts + n);
    co.needSwapchain = true;
    co.canPresent = [](VkInstance inst, VkPhysicalDevice pd, uint32_t family) {
      return glfwGetPhysicalDevicePresentationSupport(inst, pd, family) == GLFW_TRUE;
    };
    ctx_ = std::make_unique<vk::Context>(co);
    VkSurfaceKHR surface = VK_NULL_HANDLE;
    VkResult sr = glfwCreateWindowSurface(ctx_->instance, win, nullptr, &surface);
    if (sr != VK_SUCCESS) fail("cannot create the window's Vulkan surface: {} {}", vk::resultName(sr), g_glfwError);
    swapchain_ = std::make_unique<vk::Swapchain>(*ctx_, surface);
    if (!swapchain_->recreate(uint32_t(fbW_), uint32_t(fbH_))) needRecreate_ = true;

    vk::GraphicsPipelineDesc d;
    d.vertexShader = "present.vert";
    d.fragmentShader = "present.frag";
    d.bindings = {VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER};
    d.pushConstantBytes = sizeof(PresentPush);
    d.colorFormat = swapchain_->format();
    presentPipeline_ = vk::makeGraphicsPipeline(*ctx_, d);
    sampler_ = vk::Sampler(*ctx_, VK_FILTER_LINEAR);
    frameResources_ = std::make_unique<FrameResources>(*ctx_);
    cmd_ = frameResources_->cmd;
    fence_ = frameResources_->fence;
    if (kHaveImgui && !o.noOverlay) overlay_ = std::make_unique<Overlay>(*ctx_, win, *swapchain_);
    loader_ = std::make_unique<Loader>(*ctx_);
  }

  // Members go in reverse order: the worker is joined first, the context and window last.
  ~Viewer() = default;

  int run();

  // Input handlers: GLFW's callbacks and the script both end here.
  void onKey(int key, int action, int mods);
  void onMouseButton(int button, int action, int mods);
  void onCursor(double x, double y);
  void onScroll(double dx, double dy);
  void onFramebufferSize(int w, int h) {
    if (w != fbW_ || h != fbH_) needRecreate_ = true;
    fbW_ = w;
    fbH_ = h;
    if (w > 0 && h > 0) {
      lastGoodW_ = w;
      lastGoodH_ = h;
    }
    sizeChangedAt_ = glfwGetTime();
  }
  void onIconify(bool iconified) {
    iconified_ = iconified;
    if (!iconified) needRecreate_ = true;
  }

 private:
  void startLoad();
  void collectBuild();
  void pollSceneFile(double now);
  void maybeRebuild(double now);
  bool settled() const;
  bool applyScript();
  void runAction(const ScriptAction& a);
  void drawFrame(bool scene, bool capture);
  void renderScene(double dt);
  void writeShot();
  std::vector<std::string> overlayLines() const;
  void updateTitle(double now, bool force = false);
  nlohmann::ordered_json cameraJson() const;
  void finish();

  const ViewOptions& o_;
  std::unique_ptr<GlfwSession> glfw_;
  std::unique_ptr<Window> window_;
  std::unique_ptr<vk::Context> ctx_;
  std::unique_ptr<vk::Swapchain> swapchain_;
  vk::Pipeline presentPipeline_;
  vk::Sampler sampler_;
  std::unique_ptr<FrameResources> frameResources_;
  VkCommandBuffer cmd_ = VK_NULL_HANDLE;
  VkFence fence_ = VK_NULL_HANDLE;
  std::unique_ptr<Overlay> overlay_;
  std::unique_ptr<Renderer> renderer_;
  std::unique_ptr<Loader> loader_;  // after renderer_: destroyed (joined) before it and everything else

  // The scene: the last good one, its effective description and the settings it was built with.
  std::shared_ptr<const SceneData> data_;
  SceneDesc effective_;
  ViewSettings built_;     // what renderer_ was built with
  BuildTarget requested_;  // what the last load or rebuild asked for (a failure is not retried)
  ViewSettings settings_;  // what the keys say now
  bool rendererHasFrame_ = false;
  bool reloadQueued_ = false;
  std::string sceneName_;
  std::string error_;
  FileStamp stamp_;
  double lastPoll_ = 0.0;

  CameraControl camera_;
  CameraDesc home_;
  FrameStats stats_;
  double frameMs_ = 0.0;
  int frame_ = 0;
  bool help_ = false;
  bool shotRequested_ = false;
  int shotCounter_ = 0;

  // Window and input state.
  int fbW_ = 0, fbH_ = 0, lastGoodW_ = 1, lastGoodH_ = 1;
  double sizeChangedAt_ = 0.0;
  bool iconified_ = false;
  bool needRecreate_ = false;
  bool buttons_[3] = {false, false, false};
  bool shiftDrag_ = false;
  double cursorX_ = 0.0, cursorY_ = 0.0;
  std::set<int> keysDown_;
  double lastTitle_ = -1.0;
  double lastPrint_ = 0.0;

  // Scripted runs.
  bool automated_ = false;
  std::map<int, std::vector<ScriptAction>> script_;
  int scriptDoneFor_ = -1;
  std::multimap<int, int> releases_;  // frame -> key held by `hold`
  int minimisedFor_ = 0;              // scripted minimise: idle iterations left
  bool closeAfterMinimise_ = false;

  // The last frame's swapchain image (--present-out).
  std::vector<uint8_t> captured_;
  uint32_t capturedW_ = 0, capturedH_ = 0;
};

void Viewer::onKey(int key, int action, int mods) {
  if (action == GLFW_RELEASE) {
    keysDown_.erase(key);
    return;
  }
  if (action == GLFW_PRESS) keysDown_.insert(key);
  if (action != GLFW_PRESS) return;  // repeats only matter to held fly keys
  (void)mods;
  double aspect = double(std::max(lastGoodW_, 1)) / double(std::max(lastGoodH_, 1));
  switch (key) {
    case GLFW_KEY_ESCAPE: glfwSetWindowShouldClose(window_->handle, GLFW_TRUE); break;
    case GLFW_KEY_H: help_ = !help_; break;
    case GLFW_KEY_P: shotRequested_ = true; break;
    case GLFW_KEY_R: camera_.cam = home_; break;
    case GLFW_KEY_F:
      if (data_ && data_->hasBounds) camera_.frame(data_->lo, data_->hi, aspect);
      break;
    case GLFW_KEY_G: settings_.fog = !settings_.fog; break;
    case GLFW_KEY_C: settings_.clouds = !settings_.clouds; break;
    case GLFW_KEY_T: settings_.terrain = !settings_.terrain; break;
    case GLFW_KEY_M: {
      // pcp -> preintegrated -> exact -> pcp, starting from the first volume's current method.
      int current = settings_.method >= 0 ? settings_.method
                    : (data_ && !data_->desc.volumes.empty()) ? int(data_->desc.volumes[0].method)
                                                               : int(VolumeMethod::Preintegrated);
      VolumeMethod m = VolumeMethod(current);
      VolumeMethod next = m == VolumeMethod::Pcp ? VolumeMethod::Preintegrated
                          : m == VolumeMethod::Preintegrated ? VolumeMethod::Exact
                                                             : VolumeMethod::Pcp;
      settings_.method = int(next);
      break;
    }
    case GLFW_KEY_L:
      settings_.quality = settings_.quality == Quality::Scene ? Quality::Draft
                          : settings_.quality == Quality::Draft ? Quality::Fine
                                                                : Quality::Scene;
      break;
    default: break;
  }
}

void Viewer::onMouseButton(int button, int action, int mods) {
  if (button < 0 || button > 2) return;
  buttons_[button] = action == GLFW_PRESS;
  if (button == GLFW_MOUSE_BUTTON_LEFT && action == GLFW_PRESS) shiftDrag_ = (mods & GLFW_MOD_SHIFT) != 0;
}

void Viewer::onCursor(double x, double y) {
  double dx = x - cursorX_, dy = y - cursorY_;
  cursorX_ = x;
  cursorY_ = y;
  bool shift = shiftDrag_ || keysDown_.count(GLFW_KEY_LEFT_SHIFT) || keysDown_.count(GLFW_KEY_RIGHT_SHIFT);
  if (buttons_[GLFW_MOUSE_BUTTON_MIDDLE] || (buttons_[GLFW_MOUSE_BUTTON_LEFT] && shift)) {
    int ww = 0, wh = 0;  // cursor positions are in window coordinates (not framebuffer pixels on HiDPI)
    glfwGetWindowSize(window_->handle, &ww, &wh);
    camera_.pan(dx, dy, wh > 0 ? wh : lastGoodH_);
  }
  else if (buttons_[GLFW_MOUSE_BUTTON_LEFT])
    camera_.orbit(dx, dy);
  else if (buttons_[GLFW_MOUSE_BUTTON_RIGHT])
    camera_.zoom(-dy * 0.05);
}

void Viewer::onScroll(double, double dy) { camera_.zoom(dy); }

void Viewer::startLoad() {
  BuildJob job;
  job.parse = true;
  job.file = o_.scene;
  job.overrides = o_.overrides;
  job.settings = settings_;
  job.width = lastGoodW_;
  job.height = lastGoodH_;
  requested_ = {settings_, lastGoodW_, lastGoodH_};
  stamp_ = stampOf(o_.scene);
  loader_->start(std::move(job));
}

void Viewer::collectBuild() {
  std::optional<BuildResult> r = loader_->take();
  if (!r) return;
  if (!r->error.empty()) {
    error_ = r->error;
    std::fprintf(stderr, "nebel: %s%s\n", r->error.c_str(), renderer_ ? " (showing the last good scene)" : "");
    if (!renderer_ && !data_ && automated_) fail("{}", r->error);  // an automated run cannot wait for a fix
    return;
  }
  if (r->parsed) {
    bool first = !data_;
    if (first || !sameCamera(data_->desc.camera, r->data->desc.camera)) {
      camera_.cam = r->data->desc.camera;  // a new camera in the file wins; else the view stays
      home_ = r->data->desc.camera;
    }
    if (!first && !o_.common.quiet) std::fprintf(stderr, "nebel: reloaded %s (%.0f ms)\n", o_.scene.c_str(), r->ms);
    data_ = r->data;
  }
  error_.clear();
  renderer_.reset();  // waits for the device; frees the old scene's memory before the new one is used
  renderer_ = std::move(r->renderer);
  rendererHasFrame_ = false;
  effective_ = std::move(r->effective);
  built_ = r->settings;
  if (o_.common.verbose)
    std::fprintf(stderr, "nebel: renderer %dx%d built in %.0f ms\n", r->width, r->height, r->ms);
}

void Viewer::pollSceneFile(double now) {
  if (!automated_ && now - lastPoll_ < 0.25) return;
  lastPoll_ = now;
  FileStamp s = stampOf(o_.scene);
  if (!(s == stamp_)) reloadQueued_ = true;
  if (reloadQueued_ && !loader_->busy()) {
    reloadQueued_ = false;
    startLoad();
  }
}

void Viewer::maybeRebuild(double now) {
  if (loader_->busy() || !data_) return;
  BuildTarget want{settings_, lastGoodW_, lastGoodH_};
  if (want == requested_) return;
  bool onlySize = want.settings == requested_.settings;
  if (onlySize && !automated_ && now - sizeChangedAt_ < 0.25) return;  // still being resized: stretch meanwhile
  BuildJob job;
  job.data = data_;
  job.settings = settings_;
  job.width = lastGoodW_;
  job.height = lastGoodH_;
  requested_ = want;
  loader_->start(std::move(job));
}

bool Viewer::settled() const {
  if (loader_->busy() || reloadQueued_ || !renderer_) return false;
  return requested_ == BuildTarget{settings_, lastGoodW_, lastGoodH_};
}

bool Viewer::applyScript() {
  for (auto it = releases_.find(frame_); it != releases_.end() && it->first == frame_; it = releases_.erase(it))
    onKey(it->second, GLFW_RELEASE, 0);
  if (scriptDoneFor_ == frame_) return true;
  scriptDoneFor_ = frame_;
  auto it = script_.find(frame_);
  if (it == script_.end()) return true;
  for (const ScriptAction& a : it->second) runAction(a);
  return false;  // let the loop settle what the actions started before this frame renders
}

void Viewer::runAction(const ScriptAction& a) {
  GLFWwindow* win = window_->handle;
  if (a.verb == "drag") {
    int button = GLFW_MOUSE_BUTTON_LEFT, mods = 0;
    if (a.args[0] == "middle") button = GLFW_MOUSE_BUTTON_MIDDLE;
    else if (a.args[0] == "right") button = GLFW_MOUSE_BUTTON_RIGHT;
    else if (a.args[0] == "shift-left") mods = GLFW_MOD_SHIFT;
    else if (a.args[0] != "left") fail("script '{}': button must be left, middle, right or shift-left", a.text);
    double x0 = numberArg(a, 1), y0 = numberArg(a, 2), x1 = numberArg(a, 3), y1 = numberArg(a, 4);
    onCursor(x0, y0);
    onMouseButton(button, GLFW_PRESS, mods);
    for (int s = 1; s <= 4; ++s) onCursor(x0 + (x1 - x0) * s / 4.0, y0 + (y1 - y0) * s / 4.0);
    onMouseButton(button, GLFW_RELEASE, mods);
  } else if (a.verb == "wheel") {
    onScroll(0.0, numberArg(a, 0));
  } else if (a.verb == "key") {
    int key = keyFromName(a.args[0], "script '" + a.text + "'");
    onKey(key, GLFW_PRESS, 0);
    onKey(key, GLFW_RELEASE, 0);
  } else if (a.verb == "hold") {
    int key = keyFromName(a.args[0], "script '" + a.text + "'");
    onKey(key, GLFW_PRESS, 0);
    releases_.emplace(frame_ + std::max(1, int(numberArg(a, 1))), key);
  } else if (a.verb == "resize") {
    int w = int(numberArg(a, 0)), h = int(numberArg(a, 1));
    if (w < 1 || h < 1) fail("script '{}': the size must be at least 1x1", a.text);
    glfwSetWindowSize(win, w, h);
    double t0 = glfwGetTime();
    while ((fbW_ != w || fbH_ != h) && glfwGetTime() - t0 < 3.0) glfwWaitEventsTimeout(0.02);
    if (fbW_ != w || fbH_ != h)
      std::fprintf(stderr, "nebel: script '%s': the framebuffer is %dx%d, not %dx%d\n", a.text.c_str(), fbW_, fbH_, w, h);
  } else if (a.verb == "minimise") {
    glfwIconifyWindow(win);
    onIconify(true);        // what GLFW reports for a minimised window (on some systems also
    onFramebufferSize(0, 0);  // a zero-size framebuffer, which is what the viewer must survive)
    minimisedFor_ = std::max(1, int(numberArg(a, 0)));
    closeAfterMinimise_ = a.args.size() > 1 && a.args[1] == "close";
    if (a.args.size() > 1 && a.args[1] != "close") fail("script '{}': expected 'close' after the count", a.text);
  } else if (a.verb == "copy") {
    std::error_code ec;
    fs::copy_file(a.args[0], a.args[1], fs::copy_options::overwrite_existing, ec);
    if (ec) fail("script '{}': {}", a.text, ec.message());
    reloadQueued_ = reloadQueued_ || fs::equivalent(a.args[1], o_.scene, ec);
  } else if (a.verb == "close") {
    glfwSetWindowShouldClose(win, GLFW_TRUE);
  }
}

// Acquire, record (present pass or loading screen, capture, overlay), submit, present, wait.
void Viewer::drawFrame(bool scene, bool capture) {
  uint32_t index = 0;
  vk::Swapchain::Status st = swapchain_->acquire(index);
  if (st == vk::Swapchain::Status::OutOfDate) {
    needRecreate_ = true;
    return;
  }
  if (st == vk::Swapchain::Status::Suboptimal) needRecreate_ = true;  // this frame still goes out
  VkImage image = swapchain_->image(index);
  VkExtent2D extent = swapchain_->extent();

  VK_CHECK(vkResetCommandBuffer(cmd_, 0));
  VkCommandBufferBeginInfo bi{VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO};
  bi.flags = VK_COMMAND_BUFFER_USAGE_ONE_TIME_SUBMIT_BIT;
  VK_CHECK(vkBeginCommandBuffer(cmd_, &bi));
  const vk::Image* target = scene && renderer_ ? &renderer_->colorTarget() : nullptr;
  if (target)  // the renderer left its target a colour attachment (renderFrame waited for it)
    vk::imageBarrier(cmd_, *target, VK_IMAGE_LAYOUT_COLOR_ATTACHMENT_OPTIMAL, VK_IMAGE_LAYOUT_SHADER_READ_ONLY_OPTIMAL,
                     VK_PIPELINE_STAGE_2_COLOR_ATTACHMENT_OUTPUT_BIT, VK_ACCESS_2_COLOR_ATTACHMENT_WRITE_BIT,
                     VK_PIPELINE_STAGE_2_FRAGMENT_SHADER_BIT, VK_ACCESS_2_SHADER_SAMPLED_READ_BIT);
  // Stage COLOR_ATTACHMENT_OUTPUT: the submission waits for the acquire there, so the transition follows it.
  vk::imageBarrier(cmd_, image, VK_IMAGE_ASPECT_COLOR_BIT, VK_IMAGE_LAYOUT_UNDEFINED, VK_IMAGE_LAYOUT_COLOR_ATTACHMENT_OPTIMAL,
                   VK_PIPELINE_STAGE_2_COLOR_ATTACHMENT_OUTPUT_BIT, 0, VK_PIPELINE_STAGE_2_COLOR_ATTACHMENT_OUTPUT_BIT,
                   VK_ACCESS_2_COLOR_ATTACHMENT_WRITE_BIT);
  VkRenderingAttachmentInfo att{VK_STRUCTURE_TYPE_RENDERING_ATTACHMENT_INFO};
  att.imageView = swapchain_->view(index);
  att.imageLayout = VK_IMAGE_LAYOUT_COLOR_ATTACHMENT_OPTIMAL;
  att.storeOp = VK_ATTACHMENT_STORE_OP_STORE;
  if (target) {
    att.loadOp = VK_ATTACHMENT_LOAD_OP_DONT_CARE;  // every pixel is written
  } else {
    // Loading: a slowly pulsing dark blue, so a long load is visibly alive.
    float pulse = 0.5f + 0.5f * float(std::sin(glfwGetTime() * 3.0));
    att.loadOp = VK_ATTACHMENT_LOAD_OP_CLEAR;
    att.clearValue.color = {{0.02f + 0.03f * pulse, 0.03f + 0.04f * pulse, 0.06f + 0.08f * pulse, 1.0f}};
  }
  VkRenderingInfo ri{VK_STRUCTURE_TYPE_RENDERING_INFO};
  ri.renderArea = {{0, 0}, extent};
  ri.layerCount = 1;
  ri.colorAttachmentCount = 1;
  ri.pColorAttachments = &att;
  vkCmdBeginRendering(cmd_, &ri);
  if (target) {
    VkViewport vp{0.0f, 0.0f, float(extent.width), float(extent.height), 0.0f, 1.0f};
    VkRect2D sc{{0, 0}, extent};
    vkCmdSetViewport(cmd_, 0, 1, &vp);
    vkCmdSetScissor(cmd_, 0, 1, &sc);
    PresentPush push{};
    push.targetSize = glm::vec2(float(renderer_->width()), float(renderer_->height()));
    push.outputSize = glm::vec2(float(extent.width), float(extent.height));
    push.scale = std::exp2(effective_.image.exposureEv);  // as tonemap.cpp computes it
    push.tonemap = uint32_t(effective_.image.tonemap);
    push.encodeSrgb = swapchain_->srgb() ? 0u : 1u;
    vk::bindPipeline(*ctx_, cmd_, presentPipeline_, {vk::Descriptor::sampledImage(sampler_.handle(), target->view())}, &push,
                     sizeof(push));
    vkCmdDraw(cmd_, 3, 1, 0, 0);
  }
  vkCmdEndRendering(cmd_);
  if (target)  // back to what renderFrame and readback expect
    vk::imageBarrier(cmd_, *target, VK_IMAGE_LAYOUT_SHADER_READ_ONLY_OPTIMAL, VK_IMAGE_LAYOUT_COLOR_ATTACHMENT_OPTIMAL,
                     VK_PIPELINE_STAGE_2_FRAGMENT_SHADER_BIT, 0, VK_PIPELINE_STAGE_2_COLOR_ATTACHMENT_OUTPUT_BIT,
                     VK_ACCESS_2_COLOR_ATTACHMENT_WRITE_BIT);

  std::unique_ptr<vk::Buffer> staging;
  capture = capture && (swapchain_->usage() & VK_IMAGE_USAGE_TRANSFER_SRC_BIT);
  if (capture) {  // the presented pixels, before the overlay
    staging = std::make_unique<vk::Buffer>(*ctx_, VkDeviceSize(extent.width) * extent.height * 4, VK_BUFFER_USAGE_TRANSFER_DST_BIT,
                                           true, "present capture");
    vk::imageBarrier(cmd_, image, VK_IMAGE_ASPECT_COLOR_BIT, VK_IMAGE_LAYOUT_COLOR_ATTACHMENT_OPTIMAL, VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL,
                     VK_PIPELINE_STAGE_2_COLOR_ATTACHMENT_OUTPUT_BIT, VK_ACCESS_2_COLOR_ATTACHMENT_WRITE_BIT,
                     VK_PIPELINE_STAGE_2_COPY_BIT, VK_ACCESS_2_TRANSFER_READ_BIT);
    VkBufferImageCopy region{};
    region.imageSubresource = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 0, 1};
    region.imageExtent = {extent.width, extent.height, 1};
    vkCmdCopyImageToBuffer(cmd_, image, VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL, staging->handle(), 1, &region);
    vk::imageBarrier(cmd_, image, VK_IMAGE_ASPECT_COLOR_BIT, VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL, VK_IMAGE_LAYOUT_COLOR_ATTACHMENT_OPTIMAL,
                     VK_PIPELINE_STAGE_2_COPY_BIT, 0, VK_PIPELINE_STAGE_2_COLOR_ATTACHMENT_OUTPUT_BIT,
                     VK_ACCESS_2_COLOR_ATTACHMENT_READ_BIT | VK_ACCESS_2_COLOR_ATTACHMENT_WRITE_BIT);
  }
  if (overlay_) {
    overlay_->build(overlayLines(), help_ ? kHelp : std::vector<std::string>{});
    overlay_->record(cmd_, *swapchain_, index);  // ends in PRESENT_SRC_KHR
  } else {
    vk::imageBarrier(cmd_, image, VK_IMAGE_ASPECT_COLOR_BIT, VK_IMAGE_LAYOUT_COLOR_ATTACHMENT_OPTIMAL, VK_IMAGE_LAYOUT_PRESENT_SRC_KHR,
                     VK_PIPELINE_STAGE_2_COLOR_ATTACHMENT_OUTPUT_BIT, VK_ACCESS_2_COLOR_ATTACHMENT_WRITE_BIT,
                     VK_PIPELINE_STAGE_2_NONE, 0);
  }
  VK_CHECK(vkEndCommandBuffer(cmd_));

  VkSemaphoreSubmitInfo wait{VK_STRUCTURE_TYPE_SEMAPHORE_SUBMIT_INFO};
  wait.semaphore = swapchain_->acquiredSemaphore();
  wait.stageMask = VK_PIPELINE_STAGE_2_COLOR_ATTACHMENT_OUTPUT_BIT;
  VkSemaphoreSubmitInfo signal{VK_STRUCTURE_TYPE_SEMAPHORE_SUBMIT_INFO};
  signal.semaphore = swapchain_->renderedSemaphore(index);
  signal.stageMask = VK_PIPELINE_STAGE_2_ALL_COMMANDS_BIT;
  VkCommandBufferSubmitInfo cbi{VK_STRUCTURE_TYPE_COMMAND_BUFFER_SUBMIT_INFO};
  cbi.commandBuffer = cmd_;
  VkSubmitInfo2 si{VK_STRUCTURE_TYPE_SUBMIT_INFO_2};
  si.waitSemaphoreInfoCount = 1;
  si.pWaitSemaphoreInfos = &wait;
  si.commandBufferInfoCount = 1;
  si.pCommandBufferInfos = &cbi;
  si.signalSemaphoreInfoCount = 1;
  si.pSignalSemaphoreInfos = &signal;
  VK_CHECK(vkResetFences(ctx_->device, 1, &fence_));
  VK_CHECK(vkQueueSubmit2(ctx_->queue, 1, &si, fence_));
  vk::Swapchain::Status ps = swapchain_->present(index);
  if (ps != vk::Swapchain::Status::Ok) needRecreate_ = true;
  VK_CHECK(ctx_->waitForFence(fence_));  // one frame in flight

  if (capture) {
    captured_.assign(size_t(extent.width) * extent.height * 3, 0);
    const uint8_t* src = static_cast<const uint8_t*>(staging->mapped());
    bool bgra = swapchain_->format() == VK_FORMAT_B8G8R8A8_SRGB || swapchain_->format() == VK_FORMAT_B8G8R8A8_UNORM;
    for (size_t i = 0; i < size_t(extent.width) * extent.height; ++i) {
      captured_[i * 3 + 0] = src[i * 4 + (bgra ? 2 : 0)];
      captured_[i * 3 + 1] = src[i * 4 + 1];
      captured_[i * 3 + 2] = src[i * 4 + (bgra ? 0 : 2)];
    }
    capturedW_ = extent.width;
    capturedH_ = extent.height;
  }
}

void Viewer::renderScene(double dt) {
  glm::dvec3 fly(0.0);
  if (keysDown_.count(GLFW_KEY_W)) fly.x += 1.0;
  if (keysDown_.count(GLFW_KEY_S)) fly.x -= 1.0;
  if (keysDown_.count(GLFW_KEY_D)) fly.y += 1.0;
  if (keysDown_.count(GLFW_KEY_A)) fly.y -= 1.0;
  if (keysDown_.count(GLFW_KEY_E)) fly.z += 1.0;
  if (keysDown_.count(GLFW_KEY_Q)) fly.z -= 1.0;
  camera_.fly(fly, dt, keysDown_.count(GLFW_KEY_LEFT_SHIFT) || keysDown_.count(GLFW_KEY_RIGHT_SHIFT));
  Clock::time_point t0 = Clock::now();
  try {
    renderer_->renderFrame(camera_.cam, stats_);
  } catch (const UserError& e) {  // a camera the controller should never make; keep the last good one
    std::fprintf(stderr, "nebel: %s (camera reset)\n", e.what());
    camera_.cam = home_;
    renderer_->renderFrame(camera_.cam, stats_);
  }
  double ms = msSince(t0);
  frameMs_ = frameMs_ == 0.0 ? ms : 0.9 * frameMs_ + 0.1 * ms;
}

nlohmann::ordered_json Viewer::cameraJson() const {
  nlohmann::ordered_json j;
  const CameraDesc& c = camera_.cam;
  j["camera"] = {{"position", vec3Json(c.position)}, {"look_at", vec3Json(c.lookAt)}, {"up", vec3Json(c.up)},
                 {"fov_y_deg", c.fovYDeg}, {"near", c.nearMetres}, {"far", c.farMetres}};
  j["width"] = renderer_ ? renderer_->width() : lastGoodW_;
  j["height"] = renderer_ ? renderer_->height() : lastGoodH_;
  j["settings"] = {{"fog", built_.fog}, {"clouds", built_.clouds}, {"terrain", built_.terrain},
                   {"method", built_.method >= 0 ? methodName(VolumeMethod(built_.method)) : "scene"},
                   {"quality", qualityName(built_.quality)}};
  bool complete = true;
  std::vector<std::string> set = o_.overrides;  // the viewer's own --set first; the camera keys win over them
  for (std::string& s : cameraAssignments(c)) set.push_back(std::move(s));
  if (data_)
    for (std::string& s : settingAssignments(data_->desc, built_, complete)) set.push_back(std::move(s));
  j["reproducible"] = complete;  // false: a toggle no --set key expresses (fog or terrain off)
  j["set"] = set;
  return j;
}

void Viewer::writeShot() {
  shotRequested_ = false;
  if (!renderer_) return;
  std::string base;
  do {
    base = fmt::format("nebel-view-{:03d}", ++shotCounter_);
  } while (fs::exists(base + ".png") || fs::exists(base + ".exr"));
  ImageRGBA image = renderer_->readback();
  for (float& v : image.pixels)
    if (!std::isfinite(v)) v = 0.0f;  // as nebel render
  DisplaySettings display{effective_.image.exposureEv, effective_.image.tonemap};
  writeImage(base + ".png", image, display);
  writeImage(base + ".exr", image, display);
  writeTextAtomic(base + ".json", cameraJson().dump(2) + "\n");
  std::printf("nebel: wrote %s.png, %s.exr, %s.json\n", base.c_str(), base.c_str(), base.c_str());
  std::fflush(stdout);
}

std::vector<std::string> Viewer::overlayLines() const {
  std::vector<std::string> lines;
  if (!renderer_ || loader_->busy()) {
    std::string what = loader_->busy() ? fmt::format("loading {}: {} ({:.1f} s)", sceneName_, loader_->status(),
                                                     loader_->elapsedMs() / 1000.0)
                                       : "no scene";
    lines.push_back(what);
  }
  if (renderer_) {
    lines.push_back(fmt::format("{}  {}x{}  {:.1f} ms a frame", sceneName_, renderer_->width(), renderer_->height(), frameMs_));
    std::string passes = "GPU ms:";
    for (size_t i = 0; i < stats_.passMs.size(); ++i) {
      if (i > 0 && i % 4 == 0) {
        lines.push_back(passes);
        passes = "       ";
      }
      passes += fmt::format(" {} {:.2f}", stats_.passMs[i].first, stats_.passMs[i].second);
    }
    lines.push_back(passes);
    lines.push_back(fmt::format("tets {}  prisms {}  triangles {}", stats_.tets, stats_.prisms, stats_.triangles));
    std::string method = built_.method >= 0 ? methodName(VolumeMethod(built_.method))
                         : (!effective_.volumes.empty() ? methodName(effective_.volumes[0].method) : "-");
    lines.push_back(fmt::format("fog {} [G]  clouds {} [C]  terrain {} [T]", built_.fog ? "on" : "off",
                                built_.clouds ? "on" : "off", built_.terrain ? "on" : "off"));
    lines.push_back(fmt::format("method {} [M]  quality {} [L]", method, qualityName(built_.quality)));
    const CameraDesc& c = camera_.cam;
    lines.push_back(fmt::format("eye ({:.1f}, {:.1f}, {:.1f})", c.position.x, c.position.y, c.position.z));
    lines.push_back(fmt::format("look_at ({:.1f}, {:.1f}, {:.1f})    H: keys", c.lookAt.x, c.lookAt.y, c.lookAt.z));
  }
  if (!error_.empty()) lines.push_back("error: " + error_ + (renderer_ ? " (showing the last good scene)" : ""));
  return lines;
}

void Viewer::updateTitle(double now, bool force) {
  if (!force && now - lastTitle_ < 0.25) return;
  lastTitle_ = now;
  std::string title = "nebel view - " + sceneName_;
  if (loader_->busy())
    title += fmt::format(" - loading: {} ({:.1f} s)", loader_->status(), loader_->elapsedMs() / 1000.0);
  if (renderer_) {
    title += fmt::format(" - {}x{} {:.1f} ms", renderer_->width(), renderer_->height(), frameMs_);
    if (!overlay_) {  // no panel: the overlay's numbers go here
      for (const auto& [name, ms] : stats_.passMs) title += fmt::format(" {} {:.1f}", name, ms);
      title += fmt::format(" - {} tets {} prisms {} tris", stats_.tets, stats_.prisms, stats_.triangles);
    }
  }
  if (!error_.empty()) title += " - ERROR: " + error_.substr(0, 160);
  glfwSetWindowTitle(window_->handle, title.c_str());
  if (o_.common.verbose && !overlay_ && renderer_ && now - lastPrint_ > 2.0) {
    lastPrint_ = now;
    for (const std::string& l : overlayLines()) std::printf("%s\n", l.c_str());
    std::fflush(stdout);
  }
}

int Viewer::run() {
  startLoad();
  double last = glfwGetTime();
  while (!glfwWindowShouldClose(window_->handle)) {
    glfwPollEvents();
    double now = glfwGetTime();
    collectBuild();
    pollSceneFile(now);
    maybeRebuild(now);
    if (loader_->phase() == Loader::Phase::WaitGpu) loader_->grantGpu();
    if (loader_->phase() == Loader::Phase::Gpu) {  // the worker owns the device: events and title only
      updateTitle(now);
      glfwWaitEventsTimeout(0.02);
      last = glfwGetTime();
      continue;
    }
    if (minimisedFor_ > 0) {  // scripted minimise: idle like a minimised window, then restore or close
      glfwWaitEventsTimeout(0.02);
      if (--minimisedFor_ == 0) {
        if (closeAfterMinimise_) {
          glfwSetWindowShouldClose(window_->handle, GLFW_TRUE);
          continue;
        }
        glfwRestoreWindow(window_->handle);
        int w, h;
        glfwGetFramebufferSize(window_->handle, &w, &h);
        onIconify(false);
        onFramebufferSize(w, h);
      }
      last = glfwGetTime();
      continue;
    }
    if (iconified_ || fbW_ <= 0 || fbH_ <= 0) {  // minimised: never a swapchain of zero extent; wait
      updateTitle(now);
      glfwWaitEventsTimeout(automated_ ? 0.02 : 0.25);
      last = glfwGetTime();
      continue;
    }
    if (needRecreate_ || !swapchain_->valid()) {
      int w, h;
      glfwGetFramebufferSize(window_->handle, &w, &h);
      if (!swapchain_->recreate(uint32_t(std::max(w, 0)), uint32_t(std::max(h, 0)))) {
        glfwWaitEventsTimeout(0.05);
        continue;
      }
      needRecreate_ = false;
    }
    updateTitle(now);
    if (!renderer_ || (automated_ && !settled())) {
      // Loading (or, in automated runs, waiting for a load or rebuild): the loading screen, or the last
      // frame again; nothing counts as a frame.
      drawFrame(rendererHasFrame_, false);
      if (!renderer_ || loader_->busy()) glfwWaitEventsTimeout(0.03);
      continue;
    }
    if (!applyScript()) continue;  // this frame's synthetic input ran: settle what it started first
    double dt = std::min(now - last, 0.1);
    last = now;
    renderScene(dt);
    rendererHasFrame_ = true;
    bool lastFrame = o_.frames > 0 && frame_ + 1 >= o_.frames;
    drawFrame(true, lastFrame && !o_.presentOut.empty());
    ++frame_;
    if (shotRequested_) writeShot();
    if (lastFrame) break;
  }
  finish();
  return 0;
}

void Viewer::finish() {
  if (o_.frames > 0 && frame_ < o_.frames && !glfwWindowShouldClose(window_->handle))
    fail("{}: stopped after {} of {} frames", o_.scene, frame_, o_.frames);
  loader_.reset();  // a load still running is waited for (or stopped before its GPU phase)
  if (ctx_->validationMessageCount() > 0)
    fail("{} Vulkan validation message(s) while viewing {}", ctx_->validationMessageCount(), o_.scene);
  if (!o_.screenshot.empty()) {
    if (!renderer_ || frame_ == 0) fail("--screenshot {}: no frame was rendered", o_.screenshot);
    ImageRGBA image = renderer_->readback();
    for (float& v : image.pixels)
      if (!std::isfinite(v)) v = 0.0f;
    writeImage(o_.screenshot, image, DisplaySettings{effective_.image.exposureEv, effective_.image.tonemap});
  }
  if (!o_.presentOut.empty()) {
    if (captured_.empty()) fail("--present-out {}: the last frame was not captured", o_.presentOut);
    writePng8(o_.presentOut, int(capturedW_), int(capturedH_), captured_, 3);
  }
  if (!o_.cameraOut.empty()) writeTextAtomic(o_.cameraOut, cameraJson().dump(2) + "\n");
  if (o_.common.verbose)
    std::fprintf(stderr, "nebel: %d frame(s), %.2f ms a frame (smoothed), swapchain %s%s\n", frame_, frameMs_,
                 swapchain_->srgb() ? "sRGB" : "UNORM (shader-encoded sRGB)", overlay_ ? ", Dear ImGui overlay" : "");
}

}  // namespace

int runView(const ViewOptions& options) {
  Viewer viewer(options);
  return viewer.run();
}

}  // namespace nebel
