// Step 9 (issue 14), hostile input as an outside pass meets it through the CLI: sizes the user sets
// checked against the device before anything is allocated (naming the key and the limit), thin height
// maps, the grid budget of tiny VDB files, scene files that never end, {frame} patterns of any width
// and values beyond the renderers' float range. Each case also bounds the process's peak resident
// memory, the symptom the issue found (gigabytes from kilobyte inputs), and runs under `timeout`, so
// that a regression fails instead of taking the machine. (NEBEL_HOSTILE_SLOW, test_hostile_slow, label slow: the per-frame memory soak.)
#include "core/image_io.h"
#include "run_nebel.h"

#include <fmt/format.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <fcntl.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>

namespace fs = std::filesystem;

namespace {

#ifdef NEBEL_HOSTILE_SLOW
constexpr int kTimeoutSeconds = 900;  // thousands of frames
#else
constexpr int kTimeoutSeconds = 120;
#endif

struct Measured {
  int exitCode = -1;
  std::string output;       // stdout and stderr
  double peakRssBytes = 0;  // of the nebel process alone (wait4 on the exec'd shell)
};

class Hostile : public nebel::test::TempFolderTest {
 protected:
  Hostile() : TempFolderTest("nebel-hostile") {}

  // nebel `args` under `timeout`, with its own peak resident size (the shell execs timeout, which
  // runs nebel as its child and is waited for: wait4 reports the largest of the two).
  // `addressSpaceKiB` > 0: under `ulimit -v` (a leak then ends in a failed allocation, not in swap).
  Measured run(const std::string& args, const std::string& env = "", long addressSpaceKiB = 0) {
    const fs::path log = dir / "run.log";
    const std::string cmd = (addressSpaceKiB > 0 ? "ulimit -v " + std::to_string(addressSpaceKiB) + "; " : std::string()) +
                            "exec env " + nebel::test::nebelEnvironment() + env + " timeout " + std::to_string(kTimeoutSeconds) + " " + NEBEL_BINARY + " " +
                            args + " > " + log.string() + " 2>&1";
    Measured m;
    pid_t pid = fork();
    if (pid == 0) {
      execl("/bin/sh", "sh", "-c", cmd.c_str(), static_cast<char*>(nullptr));
      _exit(127);
    }
    int status = 0;
    rusage ru{};
    if (pid > 0 && wait4(pid, &status, 0, &ru) == pid) {
      m.exitCode = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
      m.peakRssBytes = double(ru.ru_maxrss) * 1024.0;
    }
    std::ifstream in(log, std::ios::binary);
    m.output.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
    fs::remove(log);
    return m;
  }
  fs::path write(const std::string& name, const std::string& text) {
    fs::path p = dir / name;
    std::ofstream(p, std::ios::binary) << text;
    return p;
  }
  // A clean refusal: exit 1, the message (short: no gigabyte of pattern), no validation message, no
  // image left, within `maxRssMiB` of memory.
  void expectRefused(const Measured& r, const std::vector<std::string>& mustContain, double maxRssMiB = 1024.0) {
    EXPECT_EQ(r.exitCode, 1) << r.output.substr(0, 4000);
    for (const std::string& s : mustContain) EXPECT_NE(r.output.find(s), std::string::npos) << s << "\n" << r.output.substr(0, 4000);
    EXPECT_LT(r.output.size(), 2000u) << r.output.substr(0, 2000);
    EXPECT_EQ(r.output.find("validation"), std::string::npos) << r.output.substr(0, 4000);
    EXPECT_EQ(r.output.find("internal error"), std::string::npos) << r.output.substr(0, 4000);
    EXPECT_FALSE(fs::exists(dir / "o.exr"));
    EXPECT_LT(r.peakRssBytes, maxRssMiB * (1 << 20)) << "peak resident memory";
  }
};

[[maybe_unused]] const char* kSmall = R"({"image": {"width": 32, "height": 24, "background": [0.25, 0.5, 0.75]},
  "camera": {"position": [0, 2, 8], "look_at": [0, 0, 0]}, "ground": {"albedo": [0.5, 0.5, 0.5]}, "sky": {}})";

std::string cloudScene(int volumes, const std::string& extra = "") {
  std::string list;
  for (int i = 0; i < volumes; ++i)
    list += fmt::format(R"({}{{"procedural": {{"type": "cumulus", "seed": {}, "size": 8}},
        "transform": {{"translate": [{}, 0, 0]}},
        "emission": [[0, [0, 0, 0]], [1, [0.004, 0.003, 0.002]]], "absorption": [[0, 0], [1, 0.003]]{}}})",
                        i ? ", " : "", i + 1, 600.0 * (i % 10), extra);
  return R"({"image": {"width": 16, "height": 12}, "camera": {"position": [3000, 400, 6000], "look_at": [3000, 300, 300],
             "far": 40000}, "volumes": [)" + list + "]}";
}

const fs::path kCorpus = fs::path(NEBEL_SOURCE_DIR) / "tests/fuzz/corpus/fuzz_vdb";

}  // namespace

#ifndef NEBEL_HOSTILE_SLOW

// Issue 14 items 1 and 13: every size the user controls is checked against the device before use, the
// error naming the key and the limit; no validation message (VUID-vkAllocateMemory-pAllocateInfo-01713,
// VUID-VkImageCreateInfo-extent-02252) and no allocation is tried. NEBEL_LIMIT_MEMORY_ALLOCATION_SIZE
// states lavapipe's 2 GiB (maxMemoryAllocationSize) whatever the driver version reports.
TEST_F(Hostile, UserSizesAreCheckedAgainstTheDeviceBeforeAllocating) {
  const std::string limit = "NEBEL_LIMIT_MEMORY_ALLOCATION_SIZE=2147483648";
  const fs::path s = write("s.json", kSmall);
  const std::string o = " -o " + (dir / "o.exr").string() + " --quiet";
  // A 4 GiB colour target.
  expectRefused(run("render " + s.string() + o + " --width 16384 --height 16384", limit),
                {"--width/--height (image.width x image.height) 16384x16384, the colour target", "maxMemoryAllocationSize",
                 "4.00 GiB"});
  // A table inside the documented range, 3.4 GB of RGBA32F.
  const fs::path c = write("c.json", cloudScene(1));
  expectRefused(run("render " + c.string() + o + " --set quality.preint_table=[1024,1024,200]", limit),
                {"quality.preint_table [1024, 1024, 200]", "maxMemoryAllocationSize"});
  // The same check inside vk::Buffer, for an allocation no key names (the terrain's vertices, 247 KB):
  // refused by name.
  const fs::path terrain = write("terrain.json", R"({"image": {"width": 16, "height": 12},
      "camera": {"position": [0, 300, 900], "look_at": [0, 0, 0]}, "terrain": {"procedural": {"resolution": 129}}})");
  expectRefused(run("render " + terrain.string() + o, "NEBEL_LIMIT_MEMORY_ALLOCATION_SIZE=20000"),
                {"buffer 'terrain': needs ", "bytes in one allocation", "allows at most 20000 bytes (maxMemoryAllocationSize)"});
  // A 16385x1 texture: beyond maxImageDimension2D (without the check: an invalid image, exit 0), named
  // by its key and file (vk::Image's own check named only the allocation, "image 'terrain texture'").
  std::vector<uint8_t> row(16385 * 3, 128);
  nebel::writePng8(dir / "wide.png", 16385, 1, row, 3);
  const fs::path t = write("t.json", R"({"image": {"width": 16, "height": 12}, "camera": {"position": [0, 300, 900], "look_at": [0, 0, 0]},
      "terrain": {"procedural": {"resolution": 17}, "texture": "wide.png"}})");
  expectRefused(run("render " + t.string() + o, limit), {"terrain.texture: " + (dir / "wide.png").string() + ": an image of 16385x1 texels", "allows at most 16384 a side (maxImageDimension2D)"});
}

// Issue 14 item 1: a thin height map is resampled to a bounded square (terrain_lod.h lodGridSize), not
// to a square of its long side: an 8193x3 map (24 KB) took 9.4 GB and crashed in lavapipe. Bound: 1 GiB
// peak resident (a 513^2 grid; measured below).
// Issue 14 item 2: hundreds of volumes render (about 130 aborted in the pass timer, 200 took 6.3 GB):
// pipelines are built once per description and shared (ctx.pipelines()), and volumes whose tables are
// alike share one (copies of one cloud: one table). 200 copies at 16x12: exit 0, one table, and within
// 512 MiB of memory (measured: 201 MB, 2.2 s; 6.3 GB before).
TEST_F(Hostile, HundredsOfVolumesShareTablesAndPipelines) {
  std::string list;
  for (int i = 0; i < 200; ++i)
    list += fmt::format(R"({}{{"procedural": {{"type": "cumulus", "seed": 3, "size": 8}},
        "transform": {{"translate": [{}, 0, {}]}},
        "emission": [[0, [0, 0, 0]], [1, [0.004, 0.003, 0.002]]], "absorption": [[0, 0], [1, 0.003]]}})",
                        i ? ", " : "", 600.0 * (i % 20), -600.0 * (i / 20));
  const fs::path s = write("many.json", R"({"image": {"width": 16, "height": 12}, "camera": {"position": [6000, 3000, 9000],
      "look_at": [6000, 300, -3000], "far": 60000}, "volumes": [)" + list + "]}");
  const Measured r = run("render " + s.string() + " -o " + (dir / "many.exr").string() + " --stats " +
                         (dir / "many.json.stats").string() + " --quiet");
  ASSERT_EQ(r.exitCode, 0) << r.output.substr(0, 4000);
  EXPECT_EQ(r.output.find("validation"), std::string::npos) << r.output.substr(0, 4000);
  EXPECT_TRUE(fs::exists(dir / "many.exr"));
  std::ifstream in(dir / "many.json.stats");
  const std::string stats((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_NE(stats.find("\"tables\": 1"), std::string::npos) << stats.substr(0, 2000);
  EXPECT_LT(r.peakRssBytes, 512.0 * double(1 << 20)) << "peak resident memory";
}

TEST_F(Hostile, ThinHeightMapsStayWithinMemory) {
  for (auto [w, h] : {std::pair{8193, 3}, std::pair{3, 8193}}) {
    std::string pgm = fmt::format("P5\n{} {}\n255\n", w, h);
    for (int i = 0; i < w * h; ++i) pgm += char(uint8_t((i * 37) % 251));
    write("thin.pgm", pgm);
    const fs::path s = write("s.json", R"({"image": {"width": 32, "height": 24}, "camera": {"position": [0, 400, 900], "look_at": [0, 0, 0]},
        "terrain": {"height_map": "thin.pgm", "size": [1000, 1000], "height_scale": 0.5}})");
    Measured r = run("render " + s.string() + " -o " + (dir / "o.exr").string() + " --quiet");
    EXPECT_EQ(r.exitCode, 0) << w << "x" << h << "\n" << r.output.substr(0, 4000);
    EXPECT_LT(r.peakRssBytes, 1024.0 * (1 << 20)) << w << "x" << h;
    std::fprintf(stderr, "%dx%d height map: %.0f MB peak resident\n", w, h, r.peakRssBytes / 1e6);
    fs::remove(dir / "o.exr");
  }
}

// Issue 14 items 4 and 5: the grid budget (lattice_mesh.h) holds for every path that reads a volume,
// before anything is voxelized: a 594-byte VDB with one active 4096^3 tile (7.9 GB before), two voxels
// 1000 apart (4 GB in reference, 6.4 GB with lod_error, a 4 GB density image with optics cloud).
TEST_F(Hostile, TinyVdbFilesBeyondTheGridBudgetAreRefusedOnEveryPath) {
  for (const char* file : {"hostile-tile-4096.vdb", "hostile-two-voxels-1000-apart.vdb"}) {
    const fs::path vdb = kCorpus / file;
    ASSERT_TRUE(fs::exists(vdb)) << vdb;
    const std::string scene = R"({"image": {"width": 16, "height": 12}, "camera": {"position": [0, 0, 5000], "look_at": [0, 0, 0], "far": 1e5},
        "sun": {}, "volumes": [{"file": ")" + vdb.string() + R"("}]})";
    const fs::path s = write("s.json", scene);
    const std::string o = " -o " + (dir / "o.exr").string() + " --quiet";
    for (const std::string& cmd : {"render " + s.string() + o, "reference " + s.string() + " -o " + (dir / "o.exr").string(),
                                   "render " + s.string() + o + " --set quality.lod_error=1",
                                   "render " + s.string() + o + " --set volumes.0.optics=\"cloud\" --set volumes.0.absorption=0.01"}) {
      SCOPED_TRACE(cmd);
      expectRefused(run(cmd), {file, "grid budget", "at most 2048x2048x1024 and 256 M points"});
    }
    Measured info = run("info " + vdb.string());  // info reads the grid but never voxelizes it
    EXPECT_EQ(info.exitCode, 0) << info.output;
    EXPECT_LT(info.peakRssBytes, 1024.0 * (1 << 20));
  }
}

// Issue 14 item 6: a scene file that never ends (a link to /dev/zero), a FIFO, a directory and a file
// beyond 16 MiB are refused before parsing, by every command that reads a scene.
TEST_F(Hostile, SceneFilesAreRegularAndBounded) {
  fs::create_symlink("/dev/zero", dir / "zero.json");
  ASSERT_EQ(mkfifo((dir / "fifo.json").c_str(), 0600), 0);
  fs::create_directory(dir / "folder.json");
  {
    std::ofstream big(dir / "big.json", std::ios::binary);
    big << "{\"comment\": \"" << std::string((16 << 20) + 16, 'x') << "\"}";
  }
  struct Case {
    std::string file, mustContain;
  } cases[] = {{"zero.json", "not a regular file"},
               {"fifo.json", "not a regular file"},
               {"folder.json", "is a directory"},
               {"big.json", "scene file larger than 16 MiB"}};
  const std::string o = " -o " + (dir / "o.exr").string() + " --quiet";
  for (const Case& c : cases) {
    const std::string f = (dir / c.file).string();
    for (const std::string& cmd : {"info " + f, "render " + f + o, "reference " + f + " -o " + (dir / "o.exr").string(),
                                   "bench " + f + " --csv " + (dir / "b.csv").string() + " --quiet"}) {
      SCOPED_TRACE(cmd);
      expectRefused(run(cmd), {c.file, c.mustContain}, 256.0);
      EXPECT_FALSE(fs::exists(dir / "b.csv"));
    }
  }
}

// Issue 14 item 7: a {frame} field of any width (`x{frame:>1000000000}.pvm`: 5.9 GB and a 1 GB
// message) is refused at the scene's reading, with a short message; so is one for an output name.
TEST_F(Hostile, FramePatternsAreBounded) {
  for (const std::string& pattern : {std::string("x{frame:>1000000000}.pvm"), std::string("x{frame:0999}.pvm"),
                                     std::string("x{frame:.100}.pvm"), "x" + std::string(5000, 'y') + "{frame}.pvm"}) {
    const fs::path s = write("s.json", R"({"volumes": [{"file": ")" + pattern + R"(", "series": {"first": 1, "last": 3}}]})");
    SCOPED_TRACE(pattern.substr(0, 40));
    expectRefused(run("render " + s.string() + " -o " + (dir / "o{frame}.exr").string() + " --quiet"),
                  {"s.json", "volumes.0.file"}, 256.0);
  }
}

// Issue 14, the float range: values that overflow the renderers' float arithmetic are refused
// by every command that reads them, naming the key or the file and the bound, never an image that is
// silently wrong (a terrain that vanished, an empty or clamped half-float volume) or +Inf pixels (pcp on
// values of 3e38: an error that named no volume).
// The bounds: terrain maps' metres within 1e7 (as terrain.size), maps of at least 2x2 named by their
// key, a volume's scalars (density_scale x value, knot positions) within 1e38, a cloud's extinction
// within 1e9 per metre, and +Inf only where a finite value stands for it (not in a half-float grid).
TEST_F(Hostile, ValuesBeyondTheFloatRangeAreRefusedNamingTheKeyOrFile) {
  nebel::ImageRGBA huge;
  huge.width = 4;
  huge.height = 4;
  huge.pixels.assign(4 * 4 * 4, 3e38f);
  nebel::writeExr(dir / "huge.exr", huge);
  write("one.pgm", std::string("P5 1 1 255\n") + char(100));
  const std::string camera = R"("image": {"width": 16, "height": 12}, "camera": {"position": [0, 300, 900], "look_at": [0, 0, 0]})";
  auto terrain = [&](const std::string& keys) { return "{" + camera + ", " + keys + "}"; };
  auto volume = [&](const std::string& v, const std::string& more = "") {
    return "{" + camera + R"(, "sun": {}, "volumes": [)" + v + "]" + more + "}";
  };
  struct Case {
    std::string scene;
    std::vector<std::string> mustContain;
    bool reference;  // nebel reference refuses it too (it renders volumes only, without tables)
  } cases[] = {
      {terrain(R"("terrain": {"height_map": "huge.exr", "height_scale": 1})"),
       {"terrain.height_map: " + (dir / "huge.exr").string() + ": value 3e+38 at pixel (0, 0) x terrain.height_scale 1",
        "outside [-1e+07, 1e+07] m"},
       false},
      {terrain(R"("terrain": {"procedural": {"resolution": 17}}, "fog": {"thickness_map": "huge.exr"})"),
       {"fog.thickness_map: " + (dir / "huge.exr").string(), "outside [-1e+07, 1e+07] m"}, false},
      {terrain(R"("terrain": {"height_map": "one.pgm"}, "fog": {"procedural": {}})"),
       {"terrain.height_map: " + (dir / "one.pgm").string() + ": the map is 1x1 pixels; it needs at least 2x2"}, false},
      {volume(R"({"file": ")" + (kCorpus / "hostile-half-float-inf.vdb").string() + R"("})"),
       {"hostile-half-float-inf.vdb: grid 'density': +Inf in 4 active voxel(s) of a grid saved as half float"}, true},
      {volume(R"({"file": ")" + (kCorpus / "hostile-values-3e38.vdb").string() + R"(", "method": "pcp"})"),
       {"hostile-values-3e38.vdb: grid 'density': its largest value 3e+38 x density_scale 1", "at most 1e+38"}, true},
      {volume(R"({"procedural": {"size": 8}, "optics": "cloud", "absorption": 0.08, "density_scale": 1e12})"),
       {"volumes.0 (procedural cumulus): optics cloud: its largest extinction", "per metre; at most 1e+09"}, true},
      {volume(R"({"procedural": {"size": 8}, "emission": [[0, [0, 0, 0]], [1e39, [1, 1, 1]]]})"),
       {"volumes.0.emission: knot positions must be in [-1e+38, 1e+38], got 1e+39"}, true},
      // A half table's texels hold at most 65504: emission 1e9 saturated them (1.1e6 for 3.2e9). The
      // reference has no table.
      {volume(R"({"procedural": {"size": 8}, "emission": [[0, [0, 0, 0]], [1, [1e9, 1e9, 1e9]]]})",
              R"(, "quality": {"preint_precision": "half"})"),
       {"a procedural volume: quality.preint_precision \"half\": the table's radiance reaches", "beyond half's 65504"}, false},
  };
  const std::string o = " -o " + (dir / "o.exr").string();
  for (const Case& c : cases) {
    SCOPED_TRACE(c.mustContain.front());
    const std::string scene = write("s.json", c.scene).string();
    expectRefused(run("render " + scene + o + " --quiet"), c.mustContain);
    if (c.reference) expectRefused(run("reference " + scene + o), c.mustContain);
  }
}

#else

// Issue 14 item 8: memory must not grow with the frame count. The volume passes on lavapipe grew
// ~2.3 MB a frame and volume with quality.primitive tets (cells stayed flat; measured: 10 frames 192
// MB, 210 frames 662 MB): 2,000 frames of a small cloud at 8x6 must peak within 64 MiB (allocator and
// driver noise; the leak gives 4 GB) of 200 frames. Under a 4 GB address space (a normal run needs
// under 1), so a leak fails the run instead of taking the machine's memory.
TEST_F(Hostile, PeakMemoryIsFlatOverThousandsOfFrames) {
  for (const char* primitive : {"tets", "cells", "bricks"}) {
    SCOPED_TRACE(primitive);
    const fs::path c = write("c.json", cloudScene(1));
    auto peak = [&](int frames) {
      Measured r = run(fmt::format("render {} -o {} --quiet --width 8 --height 6 --frames {} --set quality.primitive=\"{}\"",
                                   c.string(), (dir / "o.exr").string(), frames, primitive),
                       "", 4000000);
      EXPECT_EQ(r.exitCode, 0) << r.output.substr(0, 4000);
      return r.peakRssBytes;
    };
    const double warm = peak(200), soak = peak(2000);
    std::fprintf(stderr, "%s: peak resident %.0f MB at 200 frames, %.0f MB at 2000\n", primitive, warm / 1e6, soak / 1e6);
    EXPECT_LT(soak - warm, 64.0 * (1 << 20));
  }
}

#endif
