// What a command writes, checked against itself and against what the scene reads, before any work
// (one place for every command: render, reference, bench, view, import, mkcloud); and outputs written
// together or not at all.
#pragma once

#include <filesystem>
#include <memory>
#include <string>
#include <vector>

namespace nebel {

struct SceneDesc;
class TrackedTemp;

// A file named on the command line or in the scene, with what named it ("-o", "--stats",
// "terrain.height_map", "volumes.0.file (frame 3)", "the scene file").
struct NamedPath {
  std::string what;
  std::filesystem::path path;
};

// Every file the scene reads: the scene file, height, fog and base maps, the texture, and each volume
// file (a series' file at every frame).
std::vector<NamedPath> sceneInputs(const SceneDesc& scene);

// Before rendering: every output names a file (not a folder, not a device) in an existing folder; no
// two outputs are the same file and no output is an input (compared by resolved path, and by inode
// where both exist: hard links and symbolic links count as the same file); every input of a series
// step exists (a missing middle step is found before the first frame). UserError naming both.
void checkOutputs(const std::vector<NamedPath>& outputs, const std::vector<NamedPath>& inputs);

// Outputs written whole and together: `stage(final)` creates an empty hidden file beside `final`
// (".nebel-PID-N-name", so a folder that cannot take files is found before any work) and returns its
// path to write to; commit() renames every staged file onto its final name. Destroyed without
// commit() (an error on the way) or interrupted by a signal, no staged file is left.
class OutputStage {
 public:
  OutputStage();
  ~OutputStage();
  OutputStage(const OutputStage&) = delete;
  OutputStage& operator=(const OutputStage&) = delete;
  std::filesystem::path stage(const NamedPath& output);
  void commit();

 private:
  struct Entry;
  std::vector<std::unique_ptr<Entry>> entries_;
};

// `nebel view`: --screenshot and --camera-out against each other and the scene (the present-out test
// hook too).
void checkViewOutputs(const std::string& screenshot, const std::string& cameraOut, const std::string& presentOut,
                      const std::string& pathOut, const SceneDesc& scene);

}  // namespace nebel
