// Step 13 through the nebel binary: animations (--frames with frame patterns, camera paths, --fps,
// series steps by time), render-farm ranges (--frame-range: every frame byte-identical whatever range
// renders it), video through ffmpeg (a stand-in ffmpeg everywhere, the real one where installed), and
// the errors of each, which leave nothing behind.
#include "core/image_io.h"
#include "run_nebel.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <set>

namespace fs = std::filesystem;
using nebel::test::Result;

namespace {

Result run(const std::string& args, const std::string& env = "") {
  return nebel::test::runShell(nebel::test::nebelEnvironment() + env + " " + NEBEL_BINARY + " " + args);
}

std::string readBytes(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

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

class Animation : public nebel::test::TempFolderTest {
 protected:
  Animation() : TempFolderTest("nebel-animation") {}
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
TEST_F(Animation, FramePatternsWriteEveryFrame) {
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
TEST_F(Animation, AFrameRangeRendersTheSameFramesAsTheWhole) {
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
TEST_F(Animation, AFrameAtAKeyIsTheStillOfItsCamera) {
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
TEST_F(Animation, SeriesStepsFollowTheFramesTime) {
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
TEST_F(Animation, StatsPerFrameOrPerRun) {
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
TEST_F(Animation, VideoFramesGoThroughFfmpeg) {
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
TEST_F(Animation, VideoWithTheRealFfmpeg) {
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
TEST_F(Animation, BadAnimationOptionsNameTheProblemAndLeaveNothing) {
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
TEST_F(Animation, TheShippedFlythroughRendersAPartOfItsPath) {
  const fs::path scene = fs::path(NEBEL_SOURCE_DIR) / "scenes" / "flythrough.json";
  const std::string small = " --width 32 --height 24 --set volumes.0.procedural.size=16 --set terrain.procedural.resolution=33";
  Result r = run("render " + scene.string() + " -o " + p("fly_####.png") + " --frame-range 0:144:72 --quiet" + small);
  ASSERT_EQ(r.exitCode, 0) << r.output;
  EXPECT_EQ(files(), (std::set<std::string>{"fly_0000.png", "fly_0072.png", "fly_0144.png"}));
  Result beyond = run("render " + scene.string() + " -o " + p("fly_####.png") + " --frame-range 140:145 --quiet" + small);
  EXPECT_EQ(beyond.exitCode, 1);
  EXPECT_NE(beyond.output.find("frames are 0..144"), std::string::npos) << beyond.output;
}
