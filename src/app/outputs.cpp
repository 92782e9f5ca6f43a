// Output checks and staged outputs (outputs.h).
#include "app/outputs.h"

#include "core/error.h"
#include "core/scene.h"
#include "core/temp_files.h"

#include <fmt/format.h>

#include <cerrno>
#include <climits>
#include <cstring>
#include <fcntl.h>
#include <map>
#include <optional>
#include <sys/stat.h>
#include <system_error>
#include <unistd.h>

namespace nebel {
namespace fs = std::filesystem;

namespace {

// Longest file name a folder takes (ext4, tmpfs, xfs: 255 bytes); a staged name adds its prefix to it.
constexpr size_t kNameMax = NAME_MAX;
constexpr size_t kStagePrefixMax = 32;

std::string describe(const NamedPath& p) { return p.what + " " + p.path.string(); }

// Long path components make the filesystem calls throw a raw "filesystem error": name the key instead.
// `reserve`: bytes the file name (the last component) must leave for a staging prefix.
void checkNameLengths(const NamedPath& p, size_t reserve) {
  for (const fs::path& part : p.path) {
    const size_t max = part == p.path.filename() ? kNameMax - reserve : kNameMax;
    if (part.native().size() > max)
      fail("{}: a file or folder name is {} bytes long (at most {}): {}...", p.what, part.native().size(), max,
           part.native().substr(0, 60));
  }
}

fs::path resolved(const fs::path& p) {
  std::error_code ec;
  fs::path abs = fs::absolute(p, ec);
  if (ec) return p.lexically_normal();
  fs::path canonical = fs::weakly_canonical(abs, ec);
  return ec ? abs.lexically_normal() : canonical;
}

void checkOutputPath(const NamedPath& o) {
  if (o.path.empty()) fail("{}: an output file name is required", o.what);
  checkNameLengths(o, kStagePrefixMax);
  if (o.path.filename().empty() || o.path.filename() == "." || o.path.filename() == "..")
    fail("{}: names a folder, not a file", describe(o));
  std::error_code ec;
  fs::file_status st = fs::status(o.path, ec);
  if (fs::is_directory(st)) fail("{}: is a folder, not a file", describe(o));
  if (fs::exists(st) && !fs::is_regular_file(st)) fail("{}: exists and is not a regular file", describe(o));
  const fs::path folder = o.path.has_parent_path() ? o.path.parent_path() : fs::path(".");
  fs::file_status fst = fs::status(folder, ec);
  if (!fs::exists(fst)) fail("{}: no such folder {}", describe(o), folder.string());
  if (!fs::is_directory(fst)) fail("{}: {} is not a folder", describe(o), folder.string());
}

}  // namespace

std::vector<NamedPath> sceneInputs(const SceneDesc& scene) {
  std::vector<NamedPath> in;
  if (!scene.file.empty()) in.push_back({"the scene file", scene.file});
  for (size_t i = 0; i < scene.volumes.size(); ++i) {
    const VolumeDesc& v = scene.volumes[i];
    const std::string key = fmt::format("volumes.{}.file", i);
    if (v.file.empty()) continue;
    if (!v.series) {
      in.push_back({key, v.file});
      continue;
    }
    for (int frame = v.seriesFirst; frame <= v.seriesLast; ++frame)
      in.push_back({fmt::format("{} (series frame {})", key, frame), formatFrame(v.file.string(), frame, key)});
  }
  if (scene.terrain.enabled) {
    if (!scene.terrain.heightMap.empty()) in.push_back({"terrain.height_map", scene.terrain.heightMap});
    if (!scene.terrain.texture.empty()) in.push_back({"terrain.texture", scene.terrain.texture});
  }
  if (scene.fog.enabled) {
    if (!scene.fog.thicknessMap.empty()) in.push_back({"fog.thickness_map", scene.fog.thicknessMap});
    for (size_t i = 0; i < scene.fog.layers.size(); ++i) {
      const FogLayerDesc& l = scene.fog.layers[i];
      if (!l.thicknessMap.empty()) in.push_back({fmt::format("fog.layers.{}.thickness_map", i), l.thicknessMap});
      if (!l.baseIsTerrain && !l.baseHeightMap.empty())
        in.push_back({fmt::format("fog.layers.{}.base.height_map", i), l.baseHeightMap});
    }
  }
  return in;
}

void checkOutputs(const std::vector<NamedPath>& outputs, const std::vector<NamedPath>& inputs) {
  for (const NamedPath& in : inputs) {
    checkNameLengths(in, 0);
    // Every step of a series before the first frame; other inputs are named by their loaders.
    if (in.what.find("(series frame") != std::string::npos) {
      std::error_code ec;
      if (!fs::is_regular_file(in.path, ec))
        fail("{}: {}: no such file (every step of a series must exist before the first is rendered)", in.what,
             in.path.string());
    }
  }
  for (const NamedPath& o : outputs) checkOutputPath(o);
  // Outputs against each other by resolved path and, where they exist, by inode (hard links): maps,
  // so an animation's thousands of frame names cost n log n, not n^2 filesystem calls.
  std::map<fs::path, size_t> byPath;
  std::map<std::pair<dev_t, ino_t>, size_t> byInode;
  auto inode = [](const fs::path& p) -> std::optional<std::pair<dev_t, ino_t>> {
    struct stat st;
    if (::stat(p.c_str(), &st) != 0) return std::nullopt;
    return std::make_pair(st.st_dev, st.st_ino);
  };
  for (size_t j = 0; j < outputs.size(); ++j) {
    auto [it, fresh] = byPath.emplace(resolved(outputs[j].path), j);
    if (!fresh) fail("{}: the same file as {}", describe(outputs[j]), describe(outputs[it->second]));
    if (auto id = inode(outputs[j].path)) {
      auto [at, freshInode] = byInode.emplace(*id, j);
      if (!freshInode) fail("{}: the same file as {}", describe(outputs[j]), describe(outputs[at->second]));
    }
  }
  for (const NamedPath& in : inputs) {
    auto it = byPath.find(resolved(in.path));
    std::optional<std::pair<dev_t, ino_t>> id = inode(in.path);
    auto at = id ? byInode.find(*id) : byInode.end();
    const NamedPath* o = it != byPath.end() ? &outputs[it->second] : at != byInode.end() ? &outputs[at->second] : nullptr;
    if (o) fail("{}: would overwrite {} ({}), which is read as input", describe(*o), in.what, in.path.string());
  }
}

void checkViewOutputs(const std::string& screenshot, const std::string& cameraOut, const std::string& presentOut,
                      const std::string& pathOut, const SceneDesc& scene) {
  std::vector<NamedPath> outputs;
  if (!pathOut.empty()) outputs.push_back({"--path-out", pathOut});
  if (!screenshot.empty()) outputs.push_back({"--screenshot", screenshot});
  if (!cameraOut.empty()) outputs.push_back({"--camera-out", cameraOut});
  if (!presentOut.empty()) outputs.push_back({"--present-out", presentOut});
  checkOutputs(outputs, sceneInputs(scene));
}

struct OutputStage::Entry {
  NamedPath output;
  fs::path staged;
  TrackedTemp tracked;
  bool done = false;
  Entry(NamedPath o, fs::path s) : output(std::move(o)), staged(s), tracked(s) {}
};

OutputStage::OutputStage() = default;

OutputStage::~OutputStage() {
  for (auto& e : entries_)
    if (!e->done) ::unlink(e->staged.c_str());
}

fs::path OutputStage::stage(const NamedPath& output) {
  const fs::path folder = output.path.has_parent_path() ? output.path.parent_path() : fs::path(".");
  const std::string prefix = fmt::format(".nebel-{}-{}-", int64_t(::getpid()), entries_.size());
  NEBEL_CHECK(prefix.size() <= kStagePrefixMax, "{}", prefix);
  fs::path staged = folder / (prefix + output.path.filename().string());
  auto entry = std::make_unique<Entry>(output, staged);
  int fd = ::open(staged.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0644);
  if (fd < 0) fail("{}: cannot create a file in {} ({})", describe(output), folder.string(), std::strerror(errno));
  ::close(fd);
  entries_.push_back(std::move(entry));
  return staged;
}

void OutputStage::commit() {
  for (auto& e : entries_) {
    std::error_code ec;
    fs::rename(e->staged, e->output.path, ec);
    if (ec) fail("{}: cannot write ({})", describe(e->output), ec.message());
    e->done = true;
  }
}

}  // namespace nebel
