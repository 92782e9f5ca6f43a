// Step 9, outputs and the inputs they must never destroy, through the nebel binary: every output is
// checked against every other and against every file the scene reads before any work; a series is
// checked whole before its first frame; an error or a signal leaves nothing half-written. Also the
// step-9 rows of the bad-input checklist (tests/cli/test_cli.cpp, BadInputChecklist): each case exits
// 1 with a message naming the key or file and leaves nothing behind.
#include "core/image_io.h"
#include "run_nebel.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <set>

namespace fs = std::filesystem;
using nebel::test::Result;

namespace {

Result run(const std::string& args, const std::string& env = "") { return nebel::test::runNebel(args, env); }
using nebel::test::readBytes;

// A 2x2x2 8-bit PVM (Röttger's format): the smallest volume file.
std::string tinyPvm(int value) { return "PVM\n2 2 2\n1\n" + std::string(8, char(value)); }

class Outputs : public nebel::test::TempFolderTest {
 protected:
  Outputs() : TempFolderTest("nebel-outputs") {}
  fs::path write(const std::string& name, const std::string& bytes) {
    fs::path p = dir / name;
    std::ofstream(p, std::ios::binary) << bytes;
    return p;
  }
  std::set<std::string> files() const {
    std::set<std::string> out;
    for (auto& e : fs::recursive_directory_iterator(dir)) out.insert(fs::relative(e.path(), dir).string());
    return out;
  }
  std::string p(const std::string& name) const { return (dir / name).string(); }
};

}  // namespace

// Every way an output can land on an input or on another output (after ./ and symbolic links are
// resolved): exit 1 before any work, a message naming both, every input byte-identical, no file added.
TEST_F(Outputs, NoOutputOverwritesAnInputOrAnotherOutput) {
  nebel::writePng8(dir / "map.png", 4, 4, std::vector<uint8_t>(16, 90), 1);
  nebel::writePng8(dir / "fog.png", 4, 4, std::vector<uint8_t>(16, 30), 1);
  write("v.pvm", tinyPvm(200));
  write("s.json", R"({"image": {"width": 8, "height": 8}, "terrain": {"height_map": "map.png", "size": [100, 100]},
                      "fog": {"thickness_map": "fog.png"}, "volumes": [{"file": "v.pvm"}]})");
  fs::create_symlink(dir / "map.png", dir / "link.png");
  const std::string scene = p("s.json");
  struct Case {
    std::string args, mustContain;
  } cases[] = {
      {"render " + scene + " -o " + p("map.png"), "would overwrite terrain.height_map"},
      {"render " + scene + " -o " + p("link.png"), "would overwrite terrain.height_map"},
      {"render " + scene + " -o " + p("fog.png"), "would overwrite fog.thickness_map"},
      {"render " + scene + " -o " + p("o.png") + " --stats " + scene, "would overwrite the scene file"},
      {"render " + scene + " -o " + p("o.png") + " --stats " + p("v.pvm"), "would overwrite volumes.0.file"},
      {"render " + scene + " -o " + p("col.png") + " --stats " + (dir / "." / "col.png").string(), "the same file as -o"},
      {"reference " + scene + " -o " + p("map.png"), "would overwrite terrain.height_map"},
      {"bench " + scene + " --csv " + p("s.json"), "--csv"},
      {"view " + scene + " --camera-out " + scene, "--camera-out " + scene + ": would overwrite the scene file"},
      {"view " + scene + " --screenshot " + p("fog.png"), "would overwrite fog.thickness_map"},
      {"import " + p("v.pvm") + " -o " + p("v.pvm"), "the output must be an OpenVDB file (.vdb)"},
      {"import " + p("v.pvm") + " -o " + p("x.txt"), "-o " + p("x.txt") + ": the output must be an OpenVDB file"},
      {"mkcloud --size 8 -o " + p("x.txt"), "(.vdb)"},
  };
  fs::create_symlink(dir / "v.pvm", dir / "v.vdb");
  const std::set<std::string> before = files();
  const std::string map = readBytes(dir / "map.png"), fog = readBytes(dir / "fog.png"), json = readBytes(dir / "s.json");
  for (const Case& c : cases) {
    Result r = run(c.args);
    EXPECT_EQ(r.exitCode, 1) << c.args << "\n" << r.output;
    EXPECT_NE(r.output.find(c.mustContain), std::string::npos) << c.args << "\n" << r.output;
    EXPECT_EQ(files(), before) << c.args;
  }
  Result link = run("import " + p("v.pvm") + " -o " + p("v.vdb"));  // v.vdb links to the input
  EXPECT_EQ(link.exitCode, 1) << link.output;
  EXPECT_NE(link.output.find("would overwrite the input"), std::string::npos) << link.output;
  EXPECT_EQ(readBytes(dir / "map.png"), map);
  EXPECT_EQ(readBytes(dir / "fog.png"), fog);
  EXPECT_EQ(readBytes(dir / "s.json"), json);
  EXPECT_EQ(readBytes(dir / "v.pvm"), tinyPvm(200));
  EXPECT_EQ(files(), before);
}

// Output errors are found before rendering: with the first device allocation made to fail
// (NEBEL_FAIL_ALLOCATION_AT=1), the message is still the output's, so no device work came first; and
// no image is left beside a stats file that could not be written.
TEST_F(Outputs, OutputErrorsComeBeforeAnyWorkAndLeaveNothing) {
  write("s.json", R"({"image": {"width": 8, "height": 8}, "sky": {}})");
  fs::create_directory(dir / "folder.png");
  fs::create_directory(dir / "stats");
  const std::string scene = p("s.json");
  struct Case {
    std::string args, mustContain;
  } cases[] = {
      {"-o " + p("o.png") + " --stats " + p("nodir/s.json"), "--stats " + p("nodir/s.json") + ": no such folder"},
      {"-o " + p("o.png") + " --stats " + p("stats"), "--stats " + p("stats") + ": is a folder, not a file"},
      {"-o " + p("folder.png"), "-o " + p("folder.png") + ": is a folder, not a file"},
      {"-o " + p("nodir/o.png"), "no such folder"},
      {"-o " + p("o.png") + " --stats /proc/nebel-s.json", "--stats /proc/nebel-s.json: cannot create a file in /proc"},
      {"-o " + p("o.png") + " --orbit nan", "--orbit"},
      {"-o " + p("o.png") + " --orbit inf", "--orbit inf"},
  };
  const std::set<std::string> before = files();
  for (const Case& c : cases) {
    Result r = run("render " + scene + " " + c.args + " --quiet", "NEBEL_FAIL_ALLOCATION_AT=1");
    EXPECT_EQ(r.exitCode, 1) << c.args << "\n" << r.output;
    EXPECT_NE(r.output.find(c.mustContain), std::string::npos) << c.args << "\n" << r.output;
    EXPECT_EQ(files(), before) << c.args;
  }
  // The same scene without the fault renders: the cases failed for their outputs only.
  Result ok = run("render " + scene + " -o " + p("o.png") + " --stats " + p("stats/s.json") + " --quiet");
  EXPECT_EQ(ok.exitCode, 0) << ok.output;
  EXPECT_TRUE(fs::exists(dir / "o.png") && fs::exists(dir / "stats/s.json"));
}

// A signal while the outputs are written (the hook raises it once a temporary is complete): the
// process dies of it, exit 128 + signal, and neither a temporary, a staged file nor an output is left.
TEST_F(Outputs, SignalsLeaveNoTemporary) {
  write("s.json", R"({"image": {"width": 8, "height": 8}, "sky": {}})");
  const std::set<std::string> before = files();
  for (const char* sig : {"TERM", "INT"})
    for (const char* out : {"o.exr", "o.png"}) {
      Result r = run("render " + p("s.json") + " -o " + p(out) + " --stats " + p("st.json") + " --quiet",
                     std::string("NEBEL_INJECT_SIGNAL_IN_WRITE=") + sig);
      EXPECT_EQ(r.exitCode, 128 + (std::string(sig) == "TERM" ? 15 : 2)) << sig << " " << out << "\n" << r.output;
      EXPECT_EQ(files(), before) << sig << " " << out;
    }
  Result m = run("mkcloud --size 8 --quiet -o " + p("c.vdb"), "NEBEL_INJECT_SIGNAL_IN_WRITE=TERM");
  EXPECT_EQ(m.exitCode, 128 + 15) << m.output;
  EXPECT_EQ(files(), before);
}

// A time series is checked whole before its first frame: a missing middle step, a --stats without
// {frame}, names that collide across steps or outputs; two series of different lengths write one
// image per step of the longer.
TEST_F(Outputs, SeriesAreCheckedWholeBeforeTheFirstFrame) {
  for (int f = 1; f <= 3; ++f) write("a" + std::to_string(f) + ".pvm", tinyPvm(50 * f));
  for (int f = 1; f <= 2; ++f) write("b" + std::to_string(f) + ".pvm", tinyPvm(60 * f));
  const std::string volumes = R"("camera": {"position": [0.5, 0.5, 3], "look_at": [0.5, 0.5, 0.5]},
      "volumes": [{"file": "b{frame}.pvm", "series": {"first": 1, "last": 2}, "emission": [[0, [0, 0, 0]], [1, [1, 1, 1]]]},
                  {"file": "a{frame}.pvm", "series": {"first": 1, "last": 3}, "emission": [[0, [0, 0, 0]], [1, [1, 1, 1]]]}])";
  write("s.json", R"({"image": {"width": 8, "height": 8}, )" + volumes + "}");
  const std::string scene = p("s.json");
  struct Case {
    std::string args, mustContain;
  } cases[] = {
      {"-o " + p("c_{frame}.png") + " --stats " + p("c.json"), "--stats " + p("c.json") + ": the scene is a time series"},
      {"-o " + p("c_{frame}.png") + " --stats " + p("c_{frame:d}.png"), "the same file as -o (series frame 1)"},
      {"-o " + p("c_{frame:.0}.png"), "-o"},
      {"-o " + p("c_{frame}.png") + " --set volumes.1.file=\"a{frame:02}.pvm\"",
       "volumes.1.file (series frame 1): " + p("a01.pvm") + ": no such file"},
  };
  const std::set<std::string> inputs = files();
  for (const Case& c : cases) {
    Result r = run("render " + scene + " " + c.args + " --quiet");
    EXPECT_EQ(r.exitCode, 1) << c.args << "\n" << r.output;
    EXPECT_NE(r.output.find(c.mustContain), std::string::npos) << c.args << "\n" << r.output;
    EXPECT_EQ(files(), inputs) << c.args;
  }
  fs::rename(dir / "a2.pvm", dir / "a2.moved");
  Result missing = run("render " + scene + " -o " + p("c_{frame}.png") + " --quiet");
  EXPECT_EQ(missing.exitCode, 1) << missing.output;
  EXPECT_NE(missing.output.find("volumes.1.file (series frame 2): " + p("a2.pvm") + ": no such file"), std::string::npos)
      << missing.output;
  fs::rename(dir / "a2.moved", dir / "a2.pvm");
  EXPECT_EQ(files(), inputs) << "nothing was written for steps 1..3";
  Result r = run("render " + scene + " -o " + p("c_{frame}.exr") + " --stats " + p("c_{frame}.json") + " --quiet");
  ASSERT_EQ(r.exitCode, 0) << r.output;
  std::set<std::string> expected = inputs;
  for (const char* f : {"c_1.exr", "c_2.exr", "c_3.exr", "c_1.json", "c_2.json", "c_3.json"}) expected.insert(f);
  EXPECT_EQ(files(), expected);
  // Step 3 holds a3 and b2 (the shorter series keeps its last file): not step 2's image again.
  EXPECT_NE(readBytes(dir / "c_3.exr"), readBytes(dir / "c_2.exr"));
}

// The step-9 rows of the bad-input checklist: inputs that used to abort, render a wrong image or name
// the wrong thing. Each: exit 1, the message names the key or file (and the range), no file left.
TEST_F(Outputs, BadInputChecklistStep9) {
  write("tiny.pvm", "PVM2\n2 2 2\n1e-300 1e-300 1e-300\n1\n" + std::string(8, char(100)));
  write("flat.pvm", "PVM2\n2 2 2\n1 1 1e-5\n1\n" + std::string(8, char(100)));  // in range; not after a transform
  write("ok.pvm", tinyPvm(100));
  fs::create_directory(dir / "dir.json");
  nebel::ImageRGBA nan{4, 4, std::vector<float>(64, 0.5f)};
  nan.pixels[4 * 5] = std::nanf("");
  nebel::writeExr(dir / "nan.exr", nan);
  const std::string longName(300, 'n');
  auto volume = [](const std::string& keys, const std::string& file = "ok.pvm") {
    return R"({"image": {"width": 8, "height": 8}, "camera": {"position": [0, 0, 30], "look_at": [0, 0, 0]},
               "volumes": [{"file": ")" + file + R"(", "emission": [[0, [0, 0, 0]], [1, [1, 1, 1]]])" + keys + "}]}";
  };
  struct Case {
    std::string command, scene, args, mustContain;
  } cases[] = {
      // ill-conditioned transforms and voxel sizes (used to abort in `reference`)
      {"reference", volume(R"(, "transform": {"scale": 1e300})"), "", "volumes.0.transform.scale: components must be in [1e-06, 1e+06]"},
      {"render", volume(R"(, "transform": {"scale": 1e30})"), "", "volumes.0.transform.scale"},
      {"reference", volume(R"(, "transform": [[1e200,0,0,0],[0,1e200,0,0],[0,0,1e-300,0],[0,0,0,1]])"), "", "volumes.0.transform"},
      {"reference", volume("", "tiny.pvm"), "", "tiny.pvm: bad PVM voxel scales 1e-300 1e-300 1e-300: each must be > 0 and in [1e-6, 1e6]"},
      {"render", volume(R"(, "transform": {"scale": 0.01})", "flat.pvm"), "", "flat.pvm: a voxel spans 1e-07..0.01 metres in the world"},
      {"reference", volume(R"(, "transform": {"scale": [1e5, 1, 1]})", "flat.pvm"), "", "flat.pvm: a voxel spans"},
      // values the float GPU path cannot hold
      {"reference", "{}", "--set camera.position=[1.7e308,0,0]", "camera.position: coordinates must be in"},
      {"render", "{}", "--set camera.position=[1e300,0,0]", "camera.position: coordinates must be in"},
      {"render", "{}", "--set camera.far=1e12", "camera.far"},
      {"render", "{}", "--set image.background=[1e31,0,0]", "image.background: components must be in [0, "},
      {"render", R"({"terrain": {"procedural": {"resolution": 17}, "size": [1e300, 1e300]}})", "", "terrain.size"},
      {"render", R"({"volumes": [{"file": "ok.pvm", "emission": [[0, [0, 0, 0]], [1, [1e20, 1e20, 1e20]]]}]})", "", "volumes.0.emission"},
      // messages that named the wrong thing
      {"render", "{}", "--set a.b.c.d=1", "--set a.b.c.d=1: unknown key 'a'"},
      {"render", volume(""), "--set volumes.0.file='\"" + longName + ".vdb\"'", "volumes.0.file: a file or folder name is 304 bytes"},
      {"info " + p("dir.json"), "", "", p("dir.json") + ": is a directory"},
      {"render", R"({"terrain": {"procedural": {"resolution": 17}}, "fog": {"thickness_map": "nan.exr"}})", "",
       "nan.exr: non-finite value (NaN or infinity) at pixel (1, 1)"},
      {"import " + p("tiny.pvm") + " -o " + p("t.vdb"), "", "", "tiny.pvm: bad PVM voxel scales"},
      {"mkcloud --seed -1 -o " + p("c.vdb"), "", "", "--seed: must be an integer in [0, 2147483647], got -1"},
      {"mkcloud --seed 99999999999999999999 -o " + p("c.vdb"), "", "", "--seed"},
      {"mkcloud --seed 2147483648 -o " + p("c.vdb"), "", "", "--seed"},
      {"mkcloud --size 4 -o " + p("c.vdb"), "", "", "--size"},
  };
  const std::set<std::string> before = files();
  for (const Case& c : cases) {
    std::string args = c.command;
    if (!c.scene.empty()) {
      write("s.json", c.scene);
      args += " " + p("s.json") + " -o " + p("o.exr");
    }
    args += " " + c.args;
    Result r = run(args);
    const std::string label = args + " " + c.scene.substr(0, 200);
    EXPECT_EQ(r.exitCode, 1) << label << "\n" << r.output;
    EXPECT_NE(r.output.find(c.mustContain), std::string::npos) << label << "\n" << r.output;
    EXPECT_EQ(r.output.find("internal error"), std::string::npos) << label << "\n" << r.output;
    std::set<std::string> now = files();
    now.erase("s.json");
    std::set<std::string> was = before;
    was.erase("s.json");
    EXPECT_EQ(now, was) << label << ": a file was left behind";
  }
}
