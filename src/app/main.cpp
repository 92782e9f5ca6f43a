// nebel's command line: parse, dispatch, and turn every error into a message and exit code 1.
#include "app/commands.h"
#include "app/volume_tools.h"
#include "core/enum_names.h"
#include "core/error.h"
#include "viewer/viewer.h"
#include "core/temp_files.h"
#include "optics/reference.h"
#include "optics/walks.h"
#include "core/version.h"
#include "vk/vk.h"

#include <CLI/CLI.hpp>

#include <cstdio>
#include <new>

int main(int argc, char** argv) {
  nebel::installTempFileCleanup();  // an interrupted write leaves no temporary file
  CLI::App app{"nebel: real-time volumetric fog and clouds on Vulkan"};
  app.require_subcommand(1);
  app.set_version_flag("--version", std::string("nebel ") + nebel::kVersion);

  nebel::RenderOptions render;
  CLI::App* renderCmd = app.add_subcommand("render", "Render a scene file to an image (EXR: linear float; PNG: tone-mapped sRGB)");
  renderCmd->add_option("scene", render.scene, "Scene file (JSON)")->required();
  renderCmd->add_option("-o,--output", render.output,
                        "Output: image .exr or .png, a frame pattern (fly_{frame:04}.png, fly_####.exr, fly_%04d.png: every "
                        "frame), or a video .mp4 / .webm (through ffmpeg)")->required();
  renderCmd->add_option("--width", render.width, "Override image.width")->check(CLI::Range(1, 16384));
  renderCmd->add_option("--height", render.height, "Override image.height")->check(CLI::Range(1, 16384));
  renderCmd->add_option("--frames", render.frames,
                        "Frames 0..N-1 (default: 1, or camera.path's length at --fps); all written with a frame pattern "
                        "or a video, else the last")->check(CLI::Range(1, 1000000));
  renderCmd->add_option("--frame-range", render.frameRange,
                        "Only frames FIRST..LAST (inclusive), every STEP: FIRST:LAST[:STEP], e.g. 0:119 or 10:20:2 (a "
                        "render farm's share; each frame is the same whatever range renders it)");
  renderCmd->add_option("--fps", render.fps, "Frames a second: frame N is at time N / fps on camera.path and series")
      ->capture_default_str();
  renderCmd->add_option("--orbit", render.orbitDeg, "Degrees the camera turns per frame about look_at, around up");
  renderCmd->add_option("--stats", render.statsFile, "Write frame statistics as JSON");
  renderCmd->add_option("--layers", render.layers,
                        "Render layers into a multi-layer EXR: beauty,volumes,fog,haze,surfaces,depth,transmittance "
                        "(any of them, comma-separated) or all");
  renderCmd->add_option("--set", render.overrides, "Override a scene key: key.path=value (JSON value)");
  renderCmd->add_option("--device", render.common.device, "Vulkan device: index or name substring (see `nebel devices`)");
  renderCmd->add_flag("-v,--verbose", render.common.verbose, "Print the device and per-stage timings");
  renderCmd->add_flag("-q,--quiet", render.common.quiet, "No progress output");
  renderCmd->footer(
      "Examples: nebel render scenes/default.json -o out.png --frames 10 --orbit 2 --stats stats.json\n"
      "          nebel render scenes/flythrough.json -o fly_####.png --frame-range 0:47\n"
      "          nebel render scenes/flythrough.json -o fly.mp4\n"
      "          nebel render scenes/default.json -o layers.exr --layers all");

  nebel::ViewOptions view;
  CLI::App* viewCmd = app.add_subcommand("view", "Show a scene in a window (same renderer as render; reloads the file when it changes)");
  viewCmd->add_option("scene", view.scene, "Scene file (JSON)")->required();
  viewCmd->add_option("--width", view.width, "Initial window width (default: image.width)")->check(CLI::Range(1, 16384));
  viewCmd->add_option("--height", view.height, "Initial window height (default: image.height)")->check(CLI::Range(1, 16384));
  viewCmd->add_option("--frames", view.frames, "Render this many frames, then exit")->check(CLI::Range(1, 1000000));
  viewCmd->add_option("--screenshot", view.screenshot, "Write the last frame (.png or .exr, as render -o) on exit");
  viewCmd->add_option("--camera-out", view.cameraOut, "Write the final camera and settings as JSON (with the --set keys for render)");
  viewCmd->add_option("--path-out", view.pathOut,
                      "Where K writes the scene with its camera path (default: beside the scene, <stem>.path.json)");
  viewCmd->add_option("--set", view.overrides, "Override a scene key: key.path=value (JSON value)");
  viewCmd->add_option("--device", view.common.device, "Vulkan device: index or name substring (see `nebel devices`)");
  viewCmd->add_flag("--no-overlay", view.noOverlay, "No Dear ImGui panel (the window title still shows the numbers)");
  viewCmd->add_flag("-v,--verbose", view.common.verbose, "Print the device and timings");
  viewCmd->add_flag("-q,--quiet", view.common.quiet, "No progress output");
  // Hidden (tests): synthetic input per frame, and the last swapchain image before the overlay.
  viewCmd->add_option("--events", view.events, "")->group("");
  viewCmd->add_option("--script", view.scriptFile, "")->group("");
  viewCmd->add_option("--present-out", view.presentOut, "")->group("");
  viewCmd->footer(
      "Mouse: left drag orbit, middle or shift+left drag pan, wheel or right drag zoom. Keys: W A S D Q E fly (shift: faster),\n"
      "F frame the scene, R reset the camera, G fog, C clouds, T terrain, M method, L quality, P screenshot, H help, Esc quit,\n"
      "K add the camera to the camera path (written to --path-out), J play the path.\n"
      "Example: nebel view scenes/default.json");

  nebel::ReferenceOptions ref;
  CLI::App* refCmd = app.add_subcommand("reference", "Render a scene on the CPU, exactly in double precision (the oracle)");
  refCmd->add_option("scene", ref.scene, "Scene file (JSON)")->required();
  refCmd->add_option("-o,--output", ref.output, "Output image, .exr or .png")->required();
  refCmd->add_option("--width", ref.width, "Override image.width")->check(CLI::Range(1, 16384));
  refCmd->add_option("--height", ref.height, "Override image.height")->check(CLI::Range(1, 16384));
  refCmd->add_option("--terrain-lod", ref.terrainLod,
                     "Terrain and fog meshes: full (the full-resolution height field) or frame (the LOD mesh `render` "
                     "draws for the scene's camera)")
      ->check(CLI::IsMember(nebel::enumNames<nebel::ReferenceTerrainLod>()))
      ->capture_default_str();
  refCmd->add_option("--set", ref.overrides, "Override a scene key: key.path=value (JSON value)");
  refCmd->add_flag("-v,--verbose", ref.common.verbose, "Print timings");
  refCmd->add_flag("-q,--quiet", ref.common.quiet, "No progress output");
  refCmd->footer(
      "Every medium (volumes, fog layers, haze) is one medium along each ray, integrated exactly; the terrain at full\n"
      "resolution unless --terrain-lod frame (docs/accuracy.md).\n"
      "Examples: nebel reference scenes/default.json -o ref.exr --width 128 --height 96\n"
      "          nebel reference scenes/yukon.json -o lod.exr --terrain-lod frame");

  nebel::BenchOptions bench;
  CLI::App* benchCmd = app.add_subcommand("bench", "Render a scene at a sweep of quality settings; time and error against the reference per setting, as CSV");
  benchCmd->add_option("scene", bench.scene, "Scene file (JSON)")->required();
  benchCmd->add_option("--csv", bench.csv, "Output CSV, one row per setting")->required();
  benchCmd->add_option("--width", bench.width, "Override image.width")->check(CLI::Range(1, 16384));
  benchCmd->add_option("--height", bench.height, "Override image.height")->check(CLI::Range(1, 16384));
  benchCmd->add_option("--frames", bench.frames, "Timed frames per setting (after one untimed)")->check(CLI::Range(1, 1000000))->capture_default_str();
  benchCmd->add_option("--set", bench.overrides, "Override a scene key: key.path=value (JSON value)");
  benchCmd->add_option("--device", bench.common.device, "Vulkan device: index or name substring (see `nebel devices`)");
  benchCmd->add_flag("-v,--verbose", bench.common.verbose, "Print the device and timings");
  benchCmd->add_flag("-q,--quiet", bench.common.quiet, "No progress lines");
  benchCmd->footer("Example: nebel bench scenes/default.json --csv default.csv --width 128 --height 96 --frames 2");

  std::string infoFile;
  CLI::App* infoCmd = app.add_subcommand("info", "Describe what a file holds (scene, image, OpenVDB)");
  infoCmd->add_option("file", infoFile, "File to describe")->required();

  nebel::ImportOptions import;
  CLI::App* importCmd = app.add_subcommand("import", "Convert a PVM volume (Röttger's V^3 format, plain or DDS-compressed) to an OpenVDB fog volume");
  importCmd->add_option("input", import.input, "PVM file (PVM, PVM2, PVM3; 8- or 16-bit)")->required();
  importCmd->add_option("-o,--output", import.output, "Output OpenVDB file (.vdb)")->required();
  importCmd->add_option("--grid", import.grid, "Grid name in the output")->capture_default_str();
  importCmd->add_flag("-q,--quiet", import.quiet, "No summary output");
  importCmd->footer("Example: nebel import ../shared/data/storm/Storm.pvm-t13 -o storm13.vdb");

  nebel::MkcloudOptions mkcloud;
  CLI::App* mkcloudCmd = app.add_subcommand("mkcloud", "Generate a procedural cloud (OpenVDB fog volume, base at y = 0, metres)");
  mkcloudCmd->add_option("--type", mkcloud.type, "Cloud shape")
      ->check(CLI::IsMember(nebel::enumNames<nebel::CloudType>()))->capture_default_str();
  // The ranges a scene's "procedural" cloud takes (docs/scene-format.md), checked on the text: CLI11
  // would wrap -1 to 2^64 - 1 and clamp larger seeds.
  mkcloudCmd->add_option("--seed", mkcloud.seed, "Noise seed in [0, 2147483647] (same seed, same cloud)")
      ->check(CLI::Validator(
          [](std::string& v) {
            bool digits = !v.empty() && v.size() <= 10 && v.find_first_not_of("0123456789") == std::string::npos;
            return digits && std::stoll(v) <= 2147483647 ? std::string() : "must be an integer in [0, 2147483647], got " + v;
          },
          "SEED"))
      ->capture_default_str();
  mkcloudCmd->add_option("--size", mkcloud.size, "Voxels along the longest axis")->check(CLI::Range(8, 1024))->capture_default_str();
  mkcloudCmd->add_option("-o,--output", mkcloud.output, "Output OpenVDB file (.vdb)")->required();
  mkcloudCmd->add_option("--grid", mkcloud.grid, "Grid name in the output")->capture_default_str();
  mkcloudCmd->add_flag("-q,--quiet", mkcloud.quiet, "No progress or summary output");
  mkcloudCmd->footer("Example: nebel mkcloud --type cumulus --seed 7 --size 256 -o cumulus.vdb");

  CLI::App* devicesCmd = app.add_subcommand("devices", "List the Vulkan devices");

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 1;
  }

  try {
    // The accurate lighting's walks (seconds to minutes at load) report their progress unless --quiet.
    if (*renderCmd) return nebel::setWalkProgress(!render.common.quiet), nebel::runRender(render);
    if (*viewCmd) return nebel::setWalkProgress(!view.common.quiet), nebel::runView(view);
    if (*refCmd) return nebel::setWalkProgress(!ref.common.quiet), nebel::runReference(ref);
    if (*benchCmd) return nebel::setWalkProgress(!bench.common.quiet), nebel::runBench(bench);
    if (*infoCmd) return nebel::runInfo(infoFile);
    if (*importCmd) return nebel::runImport(import);
    if (*mkcloudCmd) return nebel::runMkcloud(mkcloud);
    if (*devicesCmd) return nebel::runDevices();
  } catch (const nebel::UserError& e) {
    std::fprintf(stderr, "nebel: %s\n", e.what());
  } catch (const nebel::vk::VulkanError& e) {
    std::fprintf(stderr, "nebel: %s\n", e.what());
  } catch (const std::bad_alloc&) {
    std::fprintf(stderr, "nebel: out of memory\n");
  } catch (const std::exception& e) {
    std::fprintf(stderr, "nebel: %s\n", e.what());
  }
  return 1;
}
