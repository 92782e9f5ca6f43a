// Step 13 through the nebel binary: animations (--frames with frame patterns, camera paths, --fps,
// series steps by time), render-farm ranges (--frame-range: every frame byte-identical whatever range
// renders it), video through ffmpeg (a stand-in ffmpeg everywhere, the real one where installed), a
// GeoTIFF terrain, and the errors of each, which leave nothing behind.
#include "core/image_io.h"
#include "run_nebel.h"

#include <gdal.h>
#include <glm/glm.hpp>
#include <ogr_srs_api.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

namespace fs = std::filesystem;
using nebel::test::Result;

namespace {

Result run(const std::string& args, const std::string& env = "") { return nebel::test::runNebel(args, env); }
using nebel::test::readBytes;

// A 2x2x2 8-bit PVM of one value.
std::string tinyPvm(int value) { return "PVM\n2 2 2\n1\n" + std::string(8, char(value)); }

// A cloud over a fogged procedural terrain, the camera on a three-key path (2 s): every part of the
// renderer that depends on the view (terrain and fog LOD, its prefetch, the bricks' order).
const char* kPathCamera = R"("camera": {"position": [0, 60, 240], "look_at": [0, 0, 0], "far": 5000,
    "path": {"keys": [{"time": 0, "position": [0, 60, 240], "look_at": [0, 0, 0]},
                      {"time": 1, "position": [170, 80, 170], "look_at": [0, 10, 0], "fov_y_deg": 35},
                      {"time": 2, "position": [240, 50, 0], "look_at": [0, 0, 0]}]}})";

std::string flight(const std::string& camera = kPathCamera) {
  return R"({"image": {"width": 48, "height": 36}, "sky": {},
  "sun": {"direction": [0.4, 1, 0.3], "irradiance": 6},
  "terrain": {"procedural": {"seed": 3, "resolution": 65}, "size": [400, 400], "height_scale": 40},
  "fog": {"procedural": {"seed": 2}, "thickness_scale": 10},
  "volumes": [{"procedural": {"type": "cumulus", "size": 16}, "optics": "cloud", "extinction": 0.02,
               "transform": {"scale": 0.08, "translate": [0, 50, 0]}}], )" +
         camera + "}";
}

class Workflows : public nebel::test::TempFolderTest {
 protected:
  Workflows() : TempFolderTest("nebel-workflows") {}
  fs::path write(const std::string& name, const std::string& bytes) {
    fs::path p = dir / name;
    std::ofstream(p, std::ios::binary) << bytes;
    return p;
  }
  std::set<std::string> files() const {
    std::set<std::string> out;
    for (auto& e : fs::directory_iterator(dir)) out.insert(e.path().filename().string());
    return out;
  }
  std::string p(const std::string& name) const { return (dir / name).string(); }
};

}  // namespace

// Each pattern style writes every frame 0..N-1 under its own numbering; without a pattern only the
// last frame is written, and it is the pattern run's last frame byte for byte.
TEST_F(Workflows, FramePatternsWriteEveryFrame) {
  write("s.json", flight());
  struct Case {
    std::string output;
    std::vector<std::string> expect;
  } cases[] = {
      {"a_{frame:03}.exr", {"a_000.exr", "a_001.exr", "a_002.exr", "a_003.exr"}},
      {"b_####.exr", {"b_0000.exr", "b_0001.exr", "b_0002.exr", "b_0003.exr"}},
      {"c_%02d.png", {"c_00.png", "c_01.png", "c_02.png", "c_03.png"}},
  };
  for (const Case& c : cases) {
    Result r = run("render " + p("s.json") + " -o " + p(c.output) + " --frames 4 --fps 2 --quiet");
    ASSERT_EQ(r.exitCode, 0) << r.output;
    for (const std::string& f : c.expect) EXPECT_TRUE(fs::is_regular_file(dir / f)) << f;
  }
  Result last = run("render " + p("s.json") + " -o " + p("last.exr") + " --frames 4 --fps 2 --quiet");
  ASSERT_EQ(last.exitCode, 0) << last.output;
  EXPECT_EQ(readBytes(dir / "last.exr"), readBytes(dir / "a_003.exr"));
  EXPECT_NE(readBytes(dir / "a_000.exr"), readBytes(dir / "a_003.exr"));  // the camera moved
  std::set<std::string> expect = {"s.json", "last.exr"};
  for (const Case& c : cases) expect.insert(c.expect.begin(), c.expect.end());
  EXPECT_EQ(files(), expect);  // nothing else (no staged file left)
}

// A render farm's share: frames of a range (with a step) equal the same frames of the whole
// animation, byte for byte, with the path, an orbit, terrain LOD and fog and a lit cloud. Without
// --frames the camera path's length decides: 2 s at 3 fps is frames 0..6.
TEST_F(Workflows, AFrameRangeRendersTheSameFramesAsTheWhole) {
  write("s.json", flight());
  fs::create_directories(dir / "whole");
  fs::create_directories(dir / "part");
  Result whole = run("render " + p("s.json") + " -o " + p("whole/f_##.exr") + " --fps 3 --orbit 5 --quiet");
  ASSERT_EQ(whole.exitCode, 0) << whole.output;
  std::set<std::string> all;
  for (auto& e : fs::directory_iterator(dir / "whole")) all.insert(e.path().filename().string());
  EXPECT_EQ(all, (std::set<std::string>{"f_00.exr", "f_01.exr", "f_02.exr", "f_03.exr", "f_04.exr", "f_05.exr", "f_06.exr"}));
  Result part = run("render " + p("s.json") + " -o " + p("part/f_##.exr") + " --fps 3 --orbit 5 --frame-range 3:6:2 --quiet");
  ASSERT_EQ(part.exitCode, 0) << part.output;
  std::set<std::string> some;
  for (auto& e : fs::directory_iterator(dir / "part")) some.insert(e.path().filename().string());
  EXPECT_EQ(some, (std::set<std::string>{"f_03.exr", "f_05.exr"}));
  for (const char* f : {"f_03.exr", "f_05.exr"})
    EXPECT_EQ(readBytes(dir / "part" / f), readBytes(dir / "whole" / f)) << f;
  EXPECT_NE(readBytes(dir / "whole/f_03.exr"), readBytes(dir / "whole/f_05.exr"));
}

// A frame at a key's time is the still image of that key's camera, bit for bit (the path passes
// through its keys, and a key without fov_y_deg takes the camera's).
TEST_F(Workflows, AFrameAtAKeyIsTheStillOfItsCamera) {
  write("s.json", flight());
  Result path = run("render " + p("s.json") + " -o " + p("k_#.exr") + " --fps 1 --quiet");
  ASSERT_EQ(path.exitCode, 0) << path.output;
  // The still: no path, the camera at key 1.
  write("still.json", flight(R"("camera": {"position": [170, 80, 170], "look_at": [0, 10, 0], "fov_y_deg": 35, "far": 5000})"));
  Result still = run("render " + p("still.json") + " -o " + p("still.exr") + " --quiet");
  ASSERT_EQ(still.exitCode, 0) << still.output;
  EXPECT_EQ(readBytes(dir / "k_1.exr"), readBytes(dir / "still.exr"));
}

// With a series and an animation each frame takes the step of its time: 3 files at series.fps 2,
// frames at 4 fps: steps 0 0 1 1 2 2 (held at the last after). Each frame equals the still of its file.
TEST_F(Workflows, SeriesStepsFollowTheFramesTime) {
  for (int i = 1; i <= 3; ++i) write("v" + std::to_string(i) + ".pvm", tinyPvm(60 * i));
  auto scene = [](const std::string& file) {
    return R"({"image": {"width": 16, "height": 12}, "camera": {"position": [0.5, 0.5, 4], "look_at": [0.5, 0.5, 0.5]},
      "volumes": [{)" + file + R"(, "emission": [[0, [0, 0, 0]], [1, [4, 4, 4]]], "extinction": [[0, 0], [1, 2]]}]})";
  };
  write("s.json", scene(R"("file": "v{frame}.pvm", "series": {"first": 1, "last": 3, "fps": 2})"));
  Result r = run("render " + p("s.json") + " -o " + p("f_#.exr") + " --frames 7 --fps 4 --quiet");
  ASSERT_EQ(r.exitCode, 0) << r.output;
  const int steps[] = {1, 1, 2, 2, 3, 3, 3};
  for (int i = 1; i <= 3; ++i) {
    const std::string n = std::to_string(i);
    write("still" + n + ".json", scene(R"("file": "v)" + n + R"(.pvm")"));
    Result still = run("render " + p("still" + n + ".json") + " -o " + p("still" + n + ".exr") + " --quiet");
    ASSERT_EQ(still.exitCode, 0) << still.output;
  }
  for (int f = 0; f < 7; ++f)
    EXPECT_EQ(readBytes(dir / ("f_" + std::to_string(f) + ".exr")),
              readBytes(dir / ("still" + std::to_string(steps[f]) + ".exr")))
        << "frame " << f;
  // Without animation options the series keeps its own images, named by its frame numbers.
  Result own = run("render " + p("s.json") + " -o " + p("own_{frame}.exr") + " --quiet");
  ASSERT_EQ(own.exitCode, 0) << own.output;
  for (int i = 1; i <= 3; ++i)
    EXPECT_EQ(readBytes(dir / ("own_" + std::to_string(i) + ".exr")), readBytes(dir / ("still" + std::to_string(i) + ".exr")));
}

// --stats with a frame field: one file a frame (frames = 1 each); without: one for the run.
TEST_F(Workflows, StatsPerFrameOrPerRun) {
  write("s.json", flight());
  Result r = run("render " + p("s.json") + " -o " + p("f_#.png") + " --frames 3 --stats " + p("st_#.json") + " --quiet");
  ASSERT_EQ(r.exitCode, 0) << r.output;
  for (int f = 0; f < 3; ++f) {
    std::ifstream in(dir / ("st_" + std::to_string(f) + ".json"));
    ASSERT_TRUE(in) << f;
    std::string text((std::istreambuf_iterator<char>(in)), {});
    EXPECT_NE(text.find("\"frames\": 1"), std::string::npos) << text;
  }
  Result one = run("render " + p("s.json") + " -o " + p("g_#.png") + " --frames 3 --stats " + p("run.json") + " --quiet");
  ASSERT_EQ(one.exitCode, 0) << one.output;
  std::string text = readBytes(dir / "run.json");
  EXPECT_NE(text.find("\"frames\": 3"), std::string::npos) << text;
}

// Video through a stand-in ffmpeg (NEBEL_FFMPEG): it receives every frame as raw 8-bit RGB at the
// image size and rate asked for, and its output is renamed into place only when it succeeds.
TEST_F(Workflows, VideoFramesGoThroughFfmpeg) {
  write("s.json", flight());
  // Records its arguments, copies stdin to its output (the last argument); fails when asked to.
  write("ffmpeg", "#!/bin/sh\nfor a in \"$@\"; do echo \"$a\"; done > \"" + p("args.txt") +
                      "\"\nfor a in \"$@\"; do out=\"$a\"; done\ncat > \"$out\"\n[ -z \"$FAKE_FFMPEG_FAIL\" ] || "
                      "{ echo 'Unknown encoder libx264' >&2; exit 1; }\n");
  fs::permissions(dir / "ffmpeg", fs::perms::owner_all);
  const std::string env = "NEBEL_FFMPEG=" + p("ffmpeg");
  Result r = run("render " + p("s.json") + " -o " + p("fly.mp4") + " --frames 5 --fps 12 --quiet", env);
  ASSERT_EQ(r.exitCode, 0) << r.output;
  EXPECT_EQ(fs::file_size(dir / "fly.mp4"), size_t(48 * 36 * 3 * 5));
  const std::string args = readBytes(dir / "args.txt");
  for (const char* a : {"rawvideo\n", "rgb24\n", "48x36\n", "-framerate\n12\n", "libx264\n", "mp4\n"})
    EXPECT_NE(args.find(a), std::string::npos) << a << " in\n" << args;
  Result webm = run("render " + p("s.json") + " -o " + p("fly.webm") + " --frames 2 --quiet", env);
  ASSERT_EQ(webm.exitCode, 0) << webm.output;
  EXPECT_NE(readBytes(dir / "args.txt").find("libvpx-vp9"), std::string::npos);

  // ffmpeg fails: exit 1 with its message, no video left (the earlier one untouched).
  const std::string before = readBytes(dir / "fly.mp4");
  Result bad = run("render " + p("s.json") + " -o " + p("fly.mp4") + " --frames 2 --quiet", env + " FAKE_FFMPEG_FAIL=1");
  EXPECT_EQ(bad.exitCode, 1) << bad.output;
  EXPECT_NE(bad.output.find("Unknown encoder libx264"), std::string::npos) << bad.output;
  EXPECT_EQ(readBytes(dir / "fly.mp4"), before);
  // No ffmpeg on PATH: an error before any work naming the program and its package.
  Result none = run("render " + p("s.json") + " -o " + p("none.mp4") + " --quiet", "PATH=/nonexistent");
  EXPECT_EQ(none.exitCode, 1) << none.output;
  EXPECT_NE(none.output.find("apt-get install ffmpeg"), std::string::npos) << none.output;
  EXPECT_EQ(files(), (std::set<std::string>{"s.json", "ffmpeg", "args.txt", "fly.mp4", "fly.webm"}));
}

// The real ffmpeg where it is installed: an MP4 and a WebM whose frame count and size ffprobe reads back.
TEST_F(Workflows, VideoWithTheRealFfmpeg) {
  if (nebel::test::runShell("command -v ffmpeg && command -v ffprobe").exitCode != 0)
    GTEST_SKIP() << "ffmpeg is not installed (apt-get install ffmpeg)";
  write("s.json", flight());
  for (const char* name : {"fly.mp4", "fly.webm"}) {
    Result r = run("render " + p("s.json") + " -o " + p(name) + " --frames 6 --fps 12 --quiet");
    ASSERT_EQ(r.exitCode, 0) << r.output;
    Result probe = nebel::test::runShell("ffprobe -v error -count_frames -show_entries stream=nb_read_frames,width,height -of csv=p=0 " + p(name));
    ASSERT_EQ(probe.exitCode, 0) << probe.output;
    EXPECT_EQ(probe.output, "48,36,6\n") << name;
  }
}

// Every error of the animation options: exit 1 naming the option or key, nothing written.
TEST_F(Workflows, BadAnimationOptionsNameTheProblemAndLeaveNothing) {
  write("s.json", flight());
  // A key whose camera looks at itself.
  write("turn.json", flight(R"("camera": {"path": {"keys": [{"time": 0, "position": [0, 60, 240], "look_at": [0, 0, 0]},
                                                            {"time": 1, "position": [0, 10, 0], "look_at": [0, 10, 0]}]}})"));
  struct Case {
    std::string args, mustContain;
  } cases[] = {
      {"s.json -o f_#.png --frame-range 3:9 --fps 3", "--frame-range 3:9: frame 9 is beyond"},
      {"s.json -o f_#.png --frame-range 5:3", "LAST must not be less than FIRST"},
      {"s.json -o f_#.png --frame-range 1-3", "--frame-range 1-3"},
      {"s.json -o f_#.png --frames 4 --frame-range 2:4", "frames are 0..3 (--frames)"},
      {"s.json -o f.png --stats st_#.json", "--stats"},
      {"s.json -o f_#.png --fps 0", "--fps"},
      {"s.json -o f.gif", "unknown image format"},
      {"turn.json -o f_#.png", "camera.path.keys.1.look_at"},
  };
  for (const Case& c : cases) {
    Result r = run("render " + p(c.args.substr(0, c.args.find(' '))) + c.args.substr(c.args.find(' ')) + " --quiet");
    EXPECT_EQ(r.exitCode, 1) << c.args << "\n" << r.output;
    EXPECT_NE(r.output.find(c.mustContain), std::string::npos) << c.args << "\n" << r.output;
  }
  EXPECT_EQ(files(), (std::set<std::string>{"s.json", "turn.json"}));
}

// The shipped fly-through (made small): its path is 6 s, frames 0..144 at 24 fps; a range of it renders.
TEST_F(Workflows, TheShippedFlythroughRendersAPartOfItsPath) {
  const fs::path scene = fs::path(NEBEL_SOURCE_DIR) / "scenes" / "flythrough.json";
  const std::string small = " --width 32 --height 24 --set volumes.0.procedural.size=16 --set terrain.procedural.resolution=33";
  Result r = run("render " + scene.string() + " -o " + p("fly_####.png") + " --frame-range 0:144:72 --quiet" + small);
  ASSERT_EQ(r.exitCode, 0) << r.output;
  EXPECT_EQ(files(), (std::set<std::string>{"fly_0000.png", "fly_0072.png", "fly_0144.png"}));
  Result beyond = run("render " + scene.string() + " -o " + p("fly_####.png") + " --frame-range 140:145 --quiet" + small);
  EXPECT_EQ(beyond.exitCode, 1);
  EXPECT_NE(beyond.output.find("frames are 0..144"), std::string::npos) << beyond.output;
}

// A GeoTIFF DEM (metres, UTM, 20 m pixels, a void) as a terrain: the scene names only the file, and
// the image is that of the same heights in an EXR with the size and height scale written out,
// bit for bit (the georeference gives (65 - 1) x 20 m; height_scale is 1; the void takes the lowest).
TEST_F(Workflows, AGeoTiffTerrainIsTheSameTerrainInMetres) {
  const int n = 65;
  std::vector<float> heights(size_t(n) * n);
  for (int y = 0; y < n; ++y)
    for (int x = 0; x < n; ++x)
      heights[size_t(y) * n + x] = float(80.0 + 60.0 * std::sin(x * 0.21) * std::cos(y * 0.17) + 0.5 * x);
  heights[size_t(20) * n + 30] = -9999.0f;  // a void
  GDALAllRegister();
  GDALDatasetH d = GDALCreate(GDALGetDriverByName("GTiff"), p("dem.tif").c_str(), n, n, 1, GDT_Float32, nullptr);
  ASSERT_NE(d, nullptr);
  double gt[6] = {600000.0, 20.0, 0.0, 4500000.0, 0.0, -20.0};
  GDALSetGeoTransform(d, gt);
  OGRSpatialReferenceH srs = OSRNewSpatialReference(nullptr);
  OSRImportFromEPSG(srs, 32633);
  GDALSetSpatialRef(d, srs);
  OSRDestroySpatialReference(srs);
  GDALSetRasterNoDataValue(GDALGetRasterBand(d, 1), -9999.0);
  ASSERT_EQ(GDALRasterIO(GDALGetRasterBand(d, 1), GF_Write, 0, 0, n, n, heights.data(), n, n, GDT_Float32, 0, 0), CE_None);
  GDALClose(d);
  float lowest = 1e30f;
  for (float h : heights)
    if (h != -9999.0f) lowest = std::min(lowest, h);
  heights[size_t(20) * n + 30] = lowest;
  nebel::ImageRGBA exr;
  exr.width = exr.height = n;
  exr.pixels.resize(size_t(n) * n * 4);
  for (size_t i = 0; i < heights.size(); ++i) exr.pixels[i * 4] = heights[i], exr.pixels[i * 4 + 3] = 1.0f;
  nebel::writeExr(dir / "dem.exr", exr);
  const std::string rest = R"(, "albedo": [0.4, 0.4, 0.3]}, "sky": {}, "sun": {"direction": [0.3, 1, 0.2]},
    "image": {"width": 48, "height": 36}, "camera": {"position": [700, 500, 700], "look_at": [0, 80, 0], "far": 20000}})";
  write("tif.json", R"({"terrain": {"height_map": "dem.tif")" + rest);
  write("exr.json", R"({"terrain": {"height_map": "dem.exr", "size": [1280, 1280], "height_scale": 1)" + rest);
  Result a = run("render " + p("tif.json") + " -o " + p("tif.exr") + " --quiet");
  ASSERT_EQ(a.exitCode, 0) << a.output;
  Result b = run("render " + p("exr.json") + " -o " + p("exr.exr") + " --quiet");
  ASSERT_EQ(b.exitCode, 0) << b.output;
  EXPECT_EQ(readBytes(dir / "tif.exr"), readBytes(dir / "exr.exr"));
  // Without the conversion (the PGM default's 100 m per unit, a 1000 m square) the image differs.
  write("wrong.json", R"({"terrain": {"height_map": "dem.exr")" + rest);
  Result c = run("render " + p("wrong.json") + " -o " + p("wrong.exr") + " --quiet");
  ASSERT_EQ(c.exitCode, 0) << c.output;
  EXPECT_NE(readBytes(dir / "wrong.exr"), readBytes(dir / "exr.exr"));
}

namespace {

// Every medium and surface at once: terrain under haze, PCP valley fog, a preintegrated fog deck, a lit
// cloud in the deck (their boxes intersect: drawn interleaved in 34 slices, the deck in the volumes
// layer with the cloud), the sky.
const char* kLayered = R"({"image": {"width": 48, "height": 36}, "sky": {},
  "sun": {"direction": [0.4, 1, 0.3], "irradiance": 6},
  "camera": {"position": [0, 60, 240], "look_at": [0, 30, 0], "far": 5000},
  "terrain": {"procedural": {"seed": 3, "resolution": 65}, "size": [400, 400], "height_scale": 40},
  "fog": {"procedural": {"seed": 2}, "thickness_scale": 10, "emission": [0.01, 0.01, 0.012],
          "layers": [{"name": "deck", "procedural": {"seed": 5}, "displace": 20, "thickness_scale": 8,
                      "method": "preintegrated", "absorption": 0.02, "emission": [0.01, 0.01, 0.01]}]},
  "haze": {"density": 300},
  "volumes": [{"procedural": {"type": "cumulus", "size": 16}, "optics": "cloud", "extinction": 0.05,
               "transform": {"scale": 0.08, "translate": [0, 50, 0]}}]})";

const std::vector<float>& channelOf(const nebel::ExrLayers& e, const std::string& name) {
  static const std::vector<float> none;
  auto it = e.channels.find(name);
  EXPECT_NE(it, e.channels.end()) << "no channel " << name;
  return it == e.channels.end() ? none : it->second;
}


// Long work besides animations: `nebel reference` counts rows and `nebel mkcloud` voxel layers, a line
// a tenth off a terminal (NEBEL_PROGRESS_DELAY=0: from the start; by default only after a second, so a
// quick run writes nothing), each with the rate and the time left, ending at the total; --quiet: none.
TEST_F(Workflows, ProgressOfReferenceAndMkcloud) {
  write("s.json", flight());
  auto lines = [](const std::string& out, const std::string& prefix) {
    std::vector<std::string> found;
    std::istringstream in(out);
    for (std::string l; std::getline(in, l);)
      if (l.rfind(prefix, 0) == 0) found.push_back(l);
    return found;
  };
  Result ref = run("reference " + p("s.json") + " -o " + p("r.exr") + " --height 40", "NEBEL_PROGRESS_DELAY=0");
  ASSERT_EQ(ref.exitCode, 0) << ref.output;
  std::vector<std::string> rows = lines(ref.output, "nebel reference: row ");
  ASSERT_EQ(rows.size(), 10u) << ref.output;
  EXPECT_EQ(rows.back().rfind("nebel reference: row 40/40, ", 0), 0u) << rows.back();
  for (const std::string& l : rows) EXPECT_NE(l.find(" a second, "), std::string::npos) << l;
  EXPECT_NE(rows.front().find(" left"), std::string::npos) << rows.front();
  Result quiet = run("reference " + p("s.json") + " -o " + p("q.exr") + " --quiet", "NEBEL_PROGRESS_DELAY=0");
  ASSERT_EQ(quiet.exitCode, 0);
  EXPECT_EQ(quiet.output, "");
  Result quick = run("reference " + p("s.json") + " -o " + p("d.exr"));  // well under the default second
  ASSERT_EQ(quick.exitCode, 0);
  EXPECT_EQ(quick.output, "");

  Result cloud = run("mkcloud --size 24 -o " + p("c.vdb"), "NEBEL_PROGRESS_DELAY=0");
  ASSERT_EQ(cloud.exitCode, 0) << cloud.output;
  std::vector<std::string> layers = lines(cloud.output, "nebel mkcloud: voxel layer ");
  ASSERT_FALSE(layers.empty()) << cloud.output;
  EXPECT_LE(layers.size(), 10u);
  EXPECT_EQ(layers.back().rfind("nebel mkcloud: voxel layer 24/24, ", 0), 0u) << layers.back();
  Result cloudQuiet = run("mkcloud --size 24 --quiet -o " + p("q.vdb"), "NEBEL_PROGRESS_DELAY=0");
  ASSERT_EQ(cloudQuiet.exitCode, 0);
  EXPECT_EQ(cloudQuiet.output, "");
}

}  // namespace

// --layers all: each medium premultiplied over nothing; volumes over fog over haze (its opacity per
// channel) over surfaces is the beauty within float rounding, and the beauty is `render -o`'s image bit
// for bit. Every layer holds something in this scene, so a layer left empty fails.
TEST_F(Workflows, RenderLayersRecombineToTheBeauty) {
  write("s.json", kLayered);
  Result r = run("render " + p("s.json") + " -o " + p("layers.exr") + " --layers all --quiet");
  ASSERT_EQ(r.exitCode, 0) << r.output;
  Result plain = run("render " + p("s.json") + " -o " + p("plain.exr") + " --quiet");
  ASSERT_EQ(plain.exitCode, 0) << plain.output;
  nebel::ExrLayers e = nebel::readExrLayers(dir / "layers.exr");
  std::set<std::string> names;
  for (const auto& [name, v] : e.channels) names.insert(name);
  EXPECT_EQ(names, (std::set<std::string>{"R", "G", "B", "A", "volumes.R", "volumes.G", "volumes.B", "volumes.A", "fog.R",
                                          "fog.G", "fog.B", "fog.A", "haze.R", "haze.G", "haze.B", "haze.A", "haze.AR",
                                          "haze.AG", "haze.AB", "surfaces.R", "surfaces.G", "surfaces.B", "surfaces.A",
                                          "depth.Z", "depth.media", "transmittance.R", "transmittance.G",
                                          "transmittance.B"}));
  nebel::ImageRGBA beauty = nebel::readExr(dir / "plain.exr");
  const size_t n = size_t(e.width) * size_t(e.height);
  ASSERT_EQ(beauty.pixels.size(), n * 4);
  double worst = 0.0;
  const char* rgb[3] = {"R", "G", "B"};
  for (int c = 0; c < 3; ++c) {
    const std::string k = rgb[c];
    const auto &b = channelOf(e, k), &v = channelOf(e, "volumes." + k), &va = channelOf(e, "volumes.A");
    const auto &f = channelOf(e, "fog." + k), &fa = channelOf(e, "fog.A"), &h = channelOf(e, "haze." + k);
    const auto &ha = channelOf(e, "haze.A" + k), &s = channelOf(e, "surfaces." + k), &t = channelOf(e, "transmittance." + k);
    for (size_t i = 0; i < n; ++i) {
      EXPECT_EQ(b[i], beauty.pixels[i * 4 + size_t(c)]) << "beauty differs from render -o at " << i;
      const double rec = v[i] + (1.0 - va[i]) * (f[i] + (1.0 - fa[i]) * (h[i] + (1.0 - ha[i]) * s[i]));
      worst = std::max(worst, std::abs(rec - b[i]) / std::max(double(b[i]), 1e-3));
      // transmittance: everything's, so beauty = the media over nothing + transmittance x surfaces.
      const double media = v[i] + (1.0 - va[i]) * (f[i] + (1.0 - fa[i]) * h[i]);
      EXPECT_NEAR(media + t[i] * s[i], b[i], 1e-5 * std::max(double(b[i]), 1.0)) << i;
    }
  }
  std::printf("layers against the beauty: max relative difference %.3g\n", worst);
  EXPECT_LT(worst, 1e-5);  // float rounding of three blends: ~1e-7 relative each
  // The fog layer holds the PCP fog (emission only: no alpha), the volumes layer the cloud and the deck
  // (when the fog layer held the deck, volumes over fog missed the deck in front of the cloud).
  EXPECT_EQ(*std::max_element(channelOf(e, "fog.A").begin(), channelOf(e, "fog.A").end()), 0.0f);
  for (const char* k : {"volumes.A", "fog.R", "haze.R", "haze.AB", "surfaces.G"}) {
    const auto& v = channelOf(e, k);
    EXPECT_GT(*std::max_element(v.begin(), v.end()), 0.01f) << k << " is empty";
  }
  // The layers asked for, and only those.
  Result some = run("render " + p("s.json") + " -o " + p("some.exr") + " --layers volumes,depth --quiet");
  ASSERT_EQ(some.exitCode, 0) << some.output;
  std::set<std::string> few;
  for (const auto& [name, v] : nebel::readExrLayers(dir / "some.exr").channels) few.insert(name);
  EXPECT_EQ(few, (std::set<std::string>{"volumes.R", "volumes.G", "volumes.B", "volumes.A", "depth.Z", "depth.media"}));
}

// The header: OpenEXR's worldToCamera and worldToNDC put look_at at the image centre and a point on
// the image's right edge at x = 1; the scene's name and nebel's version. depth.Z is the exact distance
// of the ground plane per pixel; depth.media the transmittance-weighted distance of an opaque cube, by
// quadrature of its field along the centre pixel's ray.
TEST_F(Workflows, LayerHeadersAndDepthsMeetTheirClosedForms) {
  // An 8^3 PVM of 255: a 2 m cube (voxels of 0.25 m) whose field ramps from 0 one voxel outside its
  // outer voxel centres; extinction 50 per metre at s = 1.
  std::string pvm = "PVM\n8 8 8\n1\n" + std::string(512, char(255));
  write("cube.pvm", pvm);
  write("s.json", R"({"image": {"width": 40, "height": 30}, "sky": {}, "ground": {"height": -3},
    "camera": {"position": [0.875, 0.875, 6], "look_at": [0.875, 0.875, 0], "fov_y_deg": 40},
    "volumes": [{"file": "cube.pvm", "emission": [[0, [0, 0, 0]], [1, [5, 5, 5]]], "extinction": [[0, 0], [1, 50]],
                 "transform": {"scale": 0.25}}]})");
  Result r = run("render " + p("s.json") + " -o " + p("l.exr") + " --layers depth,beauty --quiet");
  ASSERT_EQ(r.exitCode, 0) << r.output;
  nebel::ExrLayers e = nebel::readExrLayers(dir / "l.exr");
  ASSERT_TRUE(e.worldToCamera && e.worldToNDC);
  EXPECT_NE(e.strings["nebelScene"].find("s.json"), std::string::npos);
  EXPECT_NE(e.strings["software"].find("nebel"), std::string::npos);
  auto ndc = [&](glm::dvec3 q) {  // Imath row vectors: [x y z 1] M
    const auto& m = *e.worldToNDC;
    double out[4];
    for (int k = 0; k < 4; ++k) out[k] = q.x * m[0 * 4 + k] + q.y * m[1 * 4 + k] + q.z * m[2 * 4 + k] + m[3 * 4 + k];
    return glm::dvec2(out[0] / out[3], out[1] / out[3]);
  };
  const glm::dvec2 centre = ndc({0.875, 0.875, 0.0});
  EXPECT_NEAR(centre.x, 0.5, 1e-5);
  EXPECT_NEAR(centre.y, 0.5, 1e-5);
  const double tanY = std::tan(glm::radians(20.0)), tanX = tanY * 40.0 / 30.0;
  const glm::dvec2 right = ndc({0.875 + 6.0 * tanX, 0.875 + 6.0 * tanY, 0.0});  // the top right corner
  EXPECT_NEAR(right.x, 1.0, 1e-5);
  EXPECT_NEAR(right.y, 0.0, 1e-5);
  const auto& m = *e.worldToCamera;  // the eye to the origin, the view along +z
  EXPECT_NEAR(0.875 * m[8] + 0.875 * m[9] + 0.0 * m[10] + m[14], 6.0, 1e-5);

  // depth.Z: the ground plane y = -3 where rays reach it; the sky 1e10.
  const auto& z = channelOf(e, "depth.Z");
  int ground = 0;
  for (int y = 0; y < e.height; ++y)
    for (int x = 0; x < e.width; ++x) {
      const double nx = 2.0 * (x + 0.5) / e.width - 1.0, ny = 1.0 - 2.0 * (y + 0.5) / e.height;
      const glm::dvec3 dir(nx * tanX, ny * tanY, -1.0);  // camera axes are the world's here
      const double zi = z[size_t(y) * size_t(e.width) + size_t(x)];
      if (dir.y < 0.0) {
        const double t = (-3.0 - 0.875) / dir.y;
        EXPECT_NEAR(zi, t * glm::length(dir), 2e-5 * t * glm::length(dir)) << x << "," << y;
        ++ground;
      } else {
        EXPECT_EQ(zi, 1e10f) << x << "," << y;
      }
    }
  EXPECT_GT(ground, 100);
  // depth.media at the centre pixel (x = y = 0.875 on the ray, inside the cube's x, y): the field is
  // 0 at z = 2, 1 from z = 1.75 on, linear between (the ghost points outside are 0).
  const double d = channelOf(e, "depth.media")[size_t(15) * 40 + 20];
  double num = 0.0, tau = 0.0;
  const int steps = 200000;
  for (int i = 0; i < steps; ++i) {
    const double zz = 2.0 - (i + 0.5) * (2.25 / steps), dz = 2.25 / steps;  // z from 2 to -0.25
    const double s = zz > 1.75 ? (2.0 - zz) / 0.25 : zz >= 0.0 ? 1.0 : std::max(0.0, (zz + 0.25) / 0.25);
    const double sigma = 50.0 * s;
    num += (6.0 - zz) * sigma * std::exp(-tau) * dz;
    tau += sigma * dz;
  }
  const double expect = num / (1.0 - std::exp(-tau));
  std::printf("depth.media %.5f m against the quadrature's %.5f m\n", d, expect);
  EXPECT_NEAR(d, expect, 0.01);  // the pieces are weighted at their middles: ~tau L / 12 a piece
}

TEST_F(Workflows, BadLayerOptionsAreErrors) {
  write("s.json", kLayered);
  write("mip.json", std::string(kLayered).replace(std::string(kLayered).find("\"method\": \"preintegrated\""), 25,
                                                  "\"method\": \"mip\""));
  struct Case {
    std::string args, mustContain;
  } cases[] = {
      {"s.json -o l.png --layers all", "not .exr"},
      {"s.json -o l.exr --layers volumes,clouds", "unknown layer 'clouds'"},
      {"s.json -o l.mp4 --layers all", "--layers"},
      {"mip.json -o l.exr --layers fog", "mip"},
  };
  for (const Case& c : cases) {
    Result r = run("render " + p(c.args.substr(0, c.args.find(' '))) + c.args.substr(c.args.find(' ')) + " --quiet",
                   "NEBEL_FFMPEG=/bin/true");
    EXPECT_EQ(r.exitCode, 1) << c.args << "\n" << r.output;
    EXPECT_NE(r.output.find(c.mustContain), std::string::npos) << c.args << "\n" << r.output;
  }
  EXPECT_EQ(files(), (std::set<std::string>{"s.json", "mip.json"}));
}

// Progress: a line a frame when stderr is no terminal (with the rate and the time left), nothing with
// --quiet, nothing for a single image; a path scene written to one image is frame 0, the path's start.
TEST_F(Workflows, ProgressLinesAndAPathsStill) {
  write("s.json", flight());
  Result r = run("render " + p("s.json") + " -o " + p("f_#.png") + " --frames 3");
  ASSERT_EQ(r.exitCode, 0) << r.output;
  for (int f = 1; f <= 3; ++f)
    EXPECT_NE(r.output.find("nebel: frame " + std::to_string(f) + "/3, "), std::string::npos) << r.output;
  EXPECT_NE(r.output.find(" a second, "), std::string::npos) << r.output;
  EXPECT_NE(r.output.find(" left"), std::string::npos) << r.output;
  Result quiet = run("render " + p("s.json") + " -o " + p("g_#.png") + " --frames 3 --quiet");
  ASSERT_EQ(quiet.exitCode, 0);
  EXPECT_EQ(quiet.output, "");
  Result still = run("render " + p("s.json") + " -o " + p("still.exr"));
  ASSERT_EQ(still.exitCode, 0) << still.output;
  EXPECT_EQ(still.output.find("frame"), std::string::npos) << still.output;
  Result first = run("render " + p("s.json") + " -o " + p("first_#.exr") + " --frame-range 0:0 --quiet");
  ASSERT_EQ(first.exitCode, 0) << first.output;
  EXPECT_EQ(readBytes(dir / "still.exr"), readBytes(dir / "first_0.exr"));
}

// The shipped real-terrain scene: tools/dem_geotiff writes the USGS DEM Debian's matplotlib carries as a
// GeoTIFF (EPSG:4326, int16 metres), and scenes/jacksboro.json renders it (made small).
TEST_F(Workflows, TheShippedDemSceneRendersARealTerrain) {
  const fs::path tool = fs::path(NEBEL_SOURCE_DIR) / "tools" / "dem_geotiff";
  if (nebel::test::runShell("/usr/bin/python3 -c 'import osgeo.gdal, numpy' && test -f "
                            "/usr/share/matplotlib/mpl-data/sample_data/jacksboro_fault_dem.npz").exitCode != 0)
    GTEST_SKIP() << "python3-gdal or matplotlib's sample data is missing (tools/setup installs them)";
  Result made = nebel::test::runShell("/usr/bin/python3 " + tool.string() + " " + p("dem.tif"));
  ASSERT_EQ(made.exitCode, 0) << made.output;
  Result info = run("info " + p("dem.tif"));
  EXPECT_NE(info.output.find("403x344"), std::string::npos) << info.output;
  const fs::path scene = fs::path(NEBEL_SOURCE_DIR) / "scenes" / "jacksboro.json";
  Result r = run("render " + scene.string() + " -o " + p("j.png") + " --width 48 --height 36 --stats " + p("st.json") +
                 " --set terrain.height_map=" + p("dem.tif") + " --set volumes.0.procedural.size=16 --quiet");
  ASSERT_EQ(r.exitCode, 0) << r.output;
  const std::string st = readBytes(dir / "st.json");
  EXPECT_NE(st.find("\"triangles\": "), std::string::npos) << st;
  EXPECT_EQ(st.find("\"triangles\": 0,"), std::string::npos) << st;  // the terrain's LOD mesh was drawn
  // The heights as they are: the same scene with the file's heights halved by height_scale differs.
  Result half = run("render " + scene.string() + " -o " + p("h.png") + " --width 48 --height 36 --set terrain.height_map=" +
                    p("dem.tif") + " --set terrain.height_scale=0.5 --set volumes.0.procedural.size=16 --quiet");
  ASSERT_EQ(half.exitCode, 0) << half.output;
  EXPECT_NE(readBytes(dir / "j.png"), readBytes(dir / "h.png"));
}
