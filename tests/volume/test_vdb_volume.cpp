// OpenVDB files: grid selection, bad files, value types, tiles, transforms, the value policy.
#include "core/error.h"
#include "tests/common/user_error.h"
#include "volume/vdb_mesh.h"
#include "volume/vdb_volume.h"

#include <gtest/gtest.h>
#include <glm/gtc/matrix_transform.hpp>
#include <openvdb/io/File.h>
#include <openvdb/openvdb.h>
#include <openvdb/tools/LevelSetSphere.h>

#include <cctype>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <random>
#include <string>

namespace nebel {
namespace {

namespace fs = std::filesystem;
using test::messageOf;

class VdbTest : public ::testing::Test {
 protected:
  void SetUp() override {
    openvdb::initialize();
    std::random_device rd;
    dir_ = fs::temp_directory_path() / ("nebel_test_volume_" + std::to_string(rd()) + "_" +
                                        ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::create_directories(dir_);
  }
  void TearDown() override {
    std::error_code ec;
    fs::remove_all(dir_, ec);
  }
  fs::path write(const std::string& name, const openvdb::GridPtrVec& grids) {
    const fs::path p = dir_ / name;
    openvdb::io::File f(p.string());
    f.write(grids);
    f.close();
    return p;
  }
  fs::path writeBytes(const std::string& name, const std::string& bytes) {
    const fs::path p = dir_ / name;
    std::ofstream(p, std::ios::binary).write(bytes.data(), std::streamsize(bytes.size()));
    return p;
  }
  static VolumeDesc desc(const fs::path& file, const std::string& grid = "density") {
    VolumeDesc d;
    d.file = file;
    d.grid = grid;
    return d;
  }
  fs::path dir_;
};

openvdb::FloatGrid::Ptr blob(const std::string& name = "density") {
  auto g = openvdb::FloatGrid::create(0.0f);
  g->setName(name);
  g->setGridClass(openvdb::GRID_FOG_VOLUME);
  auto acc = g->getAccessor();
  for (int z = -3; z <= 4; ++z)
    for (int y = 0; y <= 9; ++y)
      for (int x = 2; x <= 12; ++x) acc.setValue({x, y, z}, float(1 + x + 2 * y + 3 * z + 20) * 0.01f);
  return g;
}

openvdb::Vec3SGrid::Ptr velocity() {
  auto v = openvdb::Vec3SGrid::create();
  v->setName("velocity");
  v->tree().setValue({1, 2, 3}, openvdb::Vec3s(1, 2, 3));
  return v;
}

std::map<std::tuple<int, int, int>, float> valuesByIndex(const LatticeMesh& m) {
  std::map<std::tuple<int, int, int>, float> out;
  for (size_t v = 0; v < m.values.size(); ++v) {
    const glm::ivec3 p = m.vertexLattice[v] + m.indexMin;
    out[{p.x, p.y, p.z}] = m.values[v];
  }
  return out;
}

TEST_F(VdbTest, GridPickedByNameAndMissingGridListsGrids) {
  const fs::path p = write("cloud.vdb", {blob(), velocity()});
  const LatticeMesh mesh = loadVolumeMesh(desc(p));
  EXPECT_GT(mesh.cells.size(), 0u);
  const auto values = valuesByIndex(mesh);
  EXPECT_FLOAT_EQ(values.at({2, 0, -3}), float(1 + 2 + 0 - 9 + 20) * 0.01f);
  const std::string msg = messageOf([&] { loadVolumeMesh(desc(p, "densty")); });
  EXPECT_NE(msg.find(p.string()), std::string::npos) << msg;
  EXPECT_NE(msg.find("no grid named 'densty'; grids are: density (float), velocity (vec3s)"), std::string::npos) << msg;
}

TEST_F(VdbTest, BadFilesNameThePath) {
  const fs::path good = write("good.vdb", {blob(), velocity()});
  std::string bytes;
  {
    std::ifstream in(good, std::ios::binary);
    bytes.assign(std::istreambuf_iterator<char>(in), {});
  }
  std::vector<fs::path> bad = {dir_ / "missing.vdb", writeBytes("empty.vdb", ""),
                               writeBytes("garbage.vdb", std::string(5000, 'x') + "not a vdb"), dir_};
  for (size_t cut : {size_t(3), size_t(10), size_t(40), size_t(100), size_t(300), bytes.size() / 3, bytes.size() / 2,
                     bytes.size() - 100, bytes.size() - 1})
    bad.push_back(writeBytes("truncated_" + std::to_string(cut) + ".vdb", bytes.substr(0, cut)));
  // Garbage after a valid magic number and version.
  bad.push_back(writeBytes("scrambled.vdb", bytes.substr(0, 12) + std::string(400, '\xff')));
  for (const fs::path& p : bad) {
    const std::string m1 = messageOf([&] { describeVdbFile(p); });
    EXPECT_NE(m1.find(p.string()), std::string::npos) << p << ": " << m1;
    const std::string m2 = messageOf([&] { loadVolumeMesh(desc(p)); });
    EXPECT_NE(m2.find(p.string()), std::string::npos) << p << ": " << m2;
    EXPECT_LT(m2.size(), 400u) << m2;
  }
  EXPECT_NO_THROW(describeVdbFile(good));
}

TEST_F(VdbTest, VectorGridRejected) {
  const fs::path p = write("v.vdb", {blob(), velocity()});
  const std::string msg = messageOf([&] { loadVolumeMesh(desc(p, "velocity")); });
  EXPECT_NE(msg.find("'velocity'"), std::string::npos) << msg;
  EXPECT_NE(msg.find("vec3s"), std::string::npos) << msg;
}

TEST_F(VdbTest, DoubleGridWorks) {
  auto d = openvdb::DoubleGrid::create(0.0);
  d->setName("density");
  d->tree().setValue({5, 6, 7}, 0.25);
  d->tree().setValue({6, 6, 7}, 1e37);  // to float (beyond 1e38: an error, ScalarsBeyondTheFloatPathAreErrors)
  const LatticeMesh mesh = loadVolumeMesh(desc(write("d.vdb", {d})));
  const auto values = valuesByIndex(mesh);
  EXPECT_EQ(values.at({5, 6, 7}), 0.25f);
  EXPECT_EQ(values.at({6, 6, 7}), float(1e37));
  EXPECT_EQ(mesh.cells.size(), 12u);
}

TEST_F(VdbTest, ActiveTileEqualsVoxels) {
  auto tiled = openvdb::FloatGrid::create(0.0f);
  tiled->setName("density");
  tiled->fill(openvdb::CoordBBox({-8, 0, 8}, {7, 15, 15}), 0.5f, /*active=*/true);
  tiled->tree().setValue({3, 20, 9}, 2.0f);
  ASSERT_GT(tiled->tree().activeTileCount(), 0u);
  auto voxels = openvdb::FloatGrid::create(0.0f);
  voxels->setName("density");
  auto acc = voxels->getAccessor();
  for (int z = 8; z <= 15; ++z)
    for (int y = 0; y <= 15; ++y)
      for (int x = -8; x <= 7; ++x) acc.setValue({x, y, z}, 0.5f);
  acc.setValue({3, 20, 9}, 2.0f);
  ASSERT_EQ(voxels->tree().activeTileCount(), 0u);
  const LatticeMesh a = loadVolumeMesh(desc(write("tiled.vdb", {tiled})));
  const LatticeMesh b = loadVolumeMesh(desc(write("voxels.vdb", {voxels})));
  EXPECT_EQ(a.cells.size(), 17u * 17u * 9u + 8u);
  EXPECT_EQ(a.vertexLattice, b.vertexLattice);
  EXPECT_EQ(a.values, b.values);
  ASSERT_EQ(a.cells.size(), b.cells.size());
  for (size_t i = 0; i < a.cells.size(); ++i) EXPECT_EQ(a.cells[i].corners, b.cells[i].corners);
  EXPECT_EQ(a.indexMin, b.indexMin);
  // Same via the in-memory overload.
  EXPECT_EQ(buildLatticeMesh(*tiled).values, a.values);
}

// Step 9 (issue 14 items 4, 5): the grid budget (lattice_mesh.h) is checked on the active box, tiles
// included, before anything is voxelized: one active 4096^3 tile (7.9 GB before) and two voxels 1000
// apart (a 1002^3 box) are refused at once, naming the file and grid; two voxels 600 apart (a 602^3
// box, within 2^28 points) load as the 2 voxels they are.
TEST_F(VdbTest, GridBudgetIsCheckedBeforeVoxelizing) {
  auto tile = openvdb::FloatGrid::create(0.0f);
  tile->setName("density");
  tile->tree().addTile(3, openvdb::Coord(0, 0, 0), 1.0f, true);
  auto apart = openvdb::FloatGrid::create(0.0f);
  apart->setName("density");
  apart->tree().setValue({0, 0, 0}, 1.0f);
  apart->tree().setValue({1000, 1000, 1000}, 1.0f);
  auto wide = openvdb::FloatGrid::create(0.0f);  // thin but wide: beyond the per-axis limit only
  wide->setName("density");
  wide->tree().setValue({0, 0, 0}, 1.0f);
  wide->tree().setValue({3000, 0, 0}, 1.0f);
  for (auto [name, grid, dims] : {std::tuple{"tile.vdb", tile, "4098x4098x4098"}, std::tuple{"apart.vdb", apart, "1003x1003x1003"},
                                  std::tuple{"wide.vdb", wide, "3003x3x3"}}) {
    const fs::path p = write(name, {grid});
    const std::string msg = messageOf([&] { loadVolumeMesh(desc(p)); });
    EXPECT_NE(msg.find(p.string() + ": grid 'density': the grid spans " + dims), std::string::npos) << msg;
    EXPECT_NE(msg.find("at most 2048x2048x1024 and 256 M points in all (the grid budget"), std::string::npos) << msg;
  }
  auto near = openvdb::FloatGrid::create(0.0f);
  near->setName("density");
  near->tree().setValue({0, 0, 0}, 1.0f);
  near->tree().setValue({600, 600, 600}, 1.0f);
  const LatticeMesh m = loadVolumeMesh(desc(write("near.vdb", {near})));
  EXPECT_EQ(m.cells.size(), 16u);  // 8 cells around each voxel
  EXPECT_EQ(m.vertexDims, glm::ivec3(603));
  EXPECT_NO_THROW(checkGridBudget({2048, 2048, 64}, "x"));  // 256 M points exactly
  EXPECT_THROW(checkGridBudget({2048, 2048, 65}, "x"), UserError);
  EXPECT_THROW(checkGridBudget({2049, 2, 2}, "x"), UserError);
}

TEST_F(VdbTest, RotatedNonUniformTransformGivesWorldPositions) {
  auto g = blob();
  openvdb::math::Transform::Ptr xf = openvdb::math::Transform::createLinearTransform(1.0);
  xf->preScale(openvdb::Vec3d(0.5, 1.5, 3.0));
  xf->postRotate(0.6, openvdb::math::Z_AXIS);
  xf->postRotate(-0.3, openvdb::math::X_AXIS);
  xf->postTranslate(openvdb::Vec3d(10.0, -4.0, 2.0));
  g->setTransform(xf);
  VolumeDesc d = desc(write("rot.vdb", {g}));
  d.worldFromFile = glm::rotate(glm::translate(glm::dmat4(1.0), glm::dvec3(1.0, 2.0, 3.0)), 0.4, glm::dvec3(0.0, 1.0, 0.0));
  const LatticeMesh mesh = loadVolumeMesh(d);
  ASSERT_GT(mesh.vertexLattice.size(), 0u);
  for (uint32_t v = 0; v < mesh.vertexLattice.size(); v += 7) {
    const glm::ivec3 idx = mesh.vertexLattice[v] + mesh.indexMin;
    const openvdb::Vec3d w = xf->indexToWorld(openvdb::Vec3d(idx.x, idx.y, idx.z));
    const glm::dvec3 expected(d.worldFromFile * glm::dvec4(w.x(), w.y(), w.z(), 1.0));
    const glm::dvec3 got = mesh.vertexWorld(v);
    EXPECT_NEAR(glm::length(got - expected), 0.0, 1e-9);
  }
}

// Step 9: two grids of the name asked for are an error naming both (OpenVDB would read the first
// silently), and voxels outside [1e-6, 1e6] file units, or [1e-6, 1e9] m after the scene's
// transform, or more than 1e6 times longer on one axis than another, are rejected before any voxel
// is read (the reference's matrices turned singular, the GPU's floats overflowed).
TEST_F(VdbTest, DuplicateGridNamesAndVoxelsOutOfRangeAreErrors) {
  const fs::path twice = write("twice.vdb", {blob(), velocity(), blob()});
  std::string msg = messageOf([&] { loadVolumeMesh(desc(twice)); });
  EXPECT_NE(msg.find("2 grids are named 'density' (grids "), std::string::npos) << msg;  // OpenVDB orders them
  EXPECT_NE(msg.find(twice.string()), std::string::npos) << msg;
  const std::vector<GridSummary> grids = describeVdbFile(twice);  // `nebel info`: the second is not the first again
  ASSERT_EQ(grids.size(), 3u);
  int plain = 0, second = 0;
  for (const GridSummary& g : grids) {
    plain += g.name == "density";
    second += g.name.rfind("density (a second grid of this name", 0) == 0;
  }
  EXPECT_EQ(plain, 1);
  EXPECT_EQ(second, 1);
  struct Case {
    glm::dvec3 voxel;
    double worldScale;
    bool ok;
  } cases[] = {{{1e-7, 1, 1}, 1, false}, {{2e6, 1, 1}, 1, false}, {{1e-3, 1e-3, 1e2}, 1, true},
               {{1e-3, 1, 1e3}, 1, true},  {{1, 1, 1}, 1e-7, false}, {{1e3, 1e3, 1e3}, 1e7, false},
               {{1e-5, 1, 1}, 1, true},    {{1e-5, 1, 1e2}, 1, false}};
  for (const Case& c : cases) {
    auto g = blob();
    openvdb::math::Transform::Ptr xf = openvdb::math::Transform::createLinearTransform(1.0);
    xf->preScale(openvdb::Vec3d(c.voxel.x, c.voxel.y, c.voxel.z));
    g->setTransform(xf);
    VolumeDesc d = desc(write("v.vdb", {g}));
    d.worldFromFile = glm::scale(glm::dmat4(1.0), glm::dvec3(c.worldScale));
    msg = messageOf([&] { loadVolumeMesh(d); });
    if (c.ok) {
      EXPECT_EQ(msg, "<no UserError>") << c.voxel.x << " " << c.voxel.y << " " << c.voxel.z << " x " << c.worldScale;
    } else {
      EXPECT_NE(msg.find("a voxel spans"), std::string::npos) << c.voxel.x << " x " << c.worldScale << ": " << msg;
      EXPECT_NE(msg.find("v.vdb"), std::string::npos) << msg;
    }
  }
}

TEST_F(VdbTest, FrustumTransformRejected) {
  auto g = blob();
  g->setTransform(openvdb::math::Transform::createFrustumTransform(openvdb::BBoxd({0, 0, 0}, {20, 20, 20}), 0.5, 10.0, 1.0));
  const fs::path p = write("frustum.vdb", {g});
  const std::string msg = messageOf([&] { loadVolumeMesh(desc(p)); });
  EXPECT_NE(msg.find("frustum"), std::string::npos) << msg;
  EXPECT_NE(msg.find(p.string()), std::string::npos) << msg;
  EXPECT_EQ(describeVdbFile(p).at(0).transformType, "NonlinearFrustumMap");
}

TEST_F(VdbTest, ValuePolicyAndBackgroundAndScale) {
  auto g = openvdb::FloatGrid::create(7.0f);  // background is ignored: outside the active set is 0
  g->setName("density");
  auto acc = g->getAccessor();
  acc.setValue({0, 0, 0}, std::nanf(""));
  acc.setValue({2, 0, 0}, -1.0f);
  acc.setValue({4, 0, 0}, INFINITY);
  acc.setValue({6, 0, 0}, 2.0f);
  acc.setValue({8, 0, 0}, 3.0f);
  acc.setValue({10, 0, 0}, -INFINITY);
  acc.setValueOff({12, 0, 0}, 9.0f);  // inactive: 0
  VolumeDesc d = desc(write("policy.vdb", {g}));
  d.densityScale = 2.0;
  const LatticeMesh mesh = loadVolumeMesh(d);
  const auto v = valuesByIndex(mesh);
  EXPECT_EQ(v.count({0, 0, 0}), 0u);  // NaN -> 0: no cell needs it
  EXPECT_EQ(v.at({3, 0, 0}), 0.0f);   // a neighbour, background 7 ignored
  EXPECT_EQ(v.at({4, 0, 0}), 6.0f);   // +Inf -> largest finite (3) x scale
  EXPECT_EQ(v.at({6, 0, 0}), 4.0f);
  EXPECT_EQ(v.at({8, 0, 0}), 6.0f);
  EXPECT_EQ(v.count({10, 0, 0}), 0u);
  EXPECT_EQ(v.count({12, 0, 0}), 0u);
  EXPECT_FLOAT_EQ(mesh.maxValue(), 6.0f);
  for (float s : mesh.values) EXPECT_TRUE(std::isfinite(s) && s >= 0.0f);
  d.densityScale = -1.0;
  EXPECT_NE(messageOf([&] { loadVolumeMesh(d); }).find("density scale"), std::string::npos);
}

// Issue 14: +Inf stands for the largest finite value (above), but not where it cannot: a grid saved
// as half float (OpenVDB's setSaveFloatAsHalf) stores values above 65504 as +Inf, which the policy made
// the largest value that fitted (a silently wrong image), or 0 when every value overflowed (empty); a
// grid whose only values above 0 are +Inf rendered empty. Both are errors naming the file and grid.
TEST_F(VdbTest, InfinitiesWithoutAFiniteValueToStandForAreErrors) {
  auto grid = [](float big, float small) {
    auto g = openvdb::FloatGrid::create(0.0f);
    g->setName("density");
    g->tree().setValue({0, 0, 0}, big);
    g->tree().setValue({1, 0, 0}, small);
    return g;
  };
  auto half = grid(1e5f, 100.0f);
  half->setSaveFloatAsHalf(true);
  const fs::path h = write("half.vdb", {half});
  const auto summary = describeVdbFile(h).at(0);
  EXPECT_TRUE(std::isinf(summary.maxValue)) << "the file holds +Inf: " << summary.maxValue;
  EXPECT_NE(messageOf([&] { loadVolumeMesh(desc(h)); })
                .find(h.string() + ": grid 'density': +Inf in 1 active voxel(s) of a grid saved as half float: values "
                                   "above 65504 do not fit a half"),
            std::string::npos)
      << messageOf([&] { loadVolumeMesh(desc(h)); });
  // The same values as float, and as half within its range, load.
  EXPECT_FLOAT_EQ(loadVolumeMesh(desc(write("float.vdb", {grid(1e5f, 100.0f)}))).maxValue(), 1e5f);
  auto fits = grid(6e4f, 100.0f);
  fits->setSaveFloatAsHalf(true);
  EXPECT_NEAR(loadVolumeMesh(desc(write("fits.vdb", {fits}))).maxValue(), 6e4f, 32.0f);
  // Only +Inf above 0 (a NaN and a negative value beside it): nothing for it to stand for.
  const fs::path inf = write("inf.vdb", {grid(INFINITY, -1.0f)});
  EXPECT_NE(messageOf([&] { loadVolumeMesh(desc(inf)); })
                .find(inf.string() + ": grid 'density': +Inf in 1 active voxel(s) and no finite value above 0"),
            std::string::npos)
      << messageOf([&] { loadVolumeMesh(desc(inf)); });
}

// Issue 14: s = density_scale x value at most 1e38 (kMaxVolumeScalar), an error naming the file, the
// grid and the product: values of 3e38 made the GPU's pcp pixels +Inf (the float sums of two scalars
// overflow), and density_scale x value beyond float was clamped to FLT_MAX silently. On the bound, a
// volume loads (tests/gpu ExtremePixels.ScalarsNearTheBound renders it against the reference).
TEST_F(VdbTest, ScalarsBeyondTheFloatPathAreErrors) {
  auto grid = [](double value) {
    auto g = openvdb::DoubleGrid::create(0.0);
    g->setName("density");
    g->tree().setValue({0, 0, 0}, value);
    g->tree().setValue({1, 0, 0}, 0.5 * value);
    return g;
  };
  const fs::path huge = write("huge.vdb", {grid(3e38)});
  EXPECT_NE(messageOf([&] { loadVolumeMesh(desc(huge)); })
                .find(huge.string() + ": grid 'density': its largest value 3e+38 x density_scale 1 = 3e+38; s = "
                                      "density_scale x value must be at most 1e+38"),
            std::string::npos)
      << messageOf([&] { loadVolumeMesh(desc(huge)); });
  VolumeDesc scaled = desc(write("scaled.vdb", {grid(1e27)}));
  scaled.densityScale = 1e12;
  EXPECT_NE(messageOf([&] { loadVolumeMesh(scaled); }).find("1e+27 x density_scale 1e+12 = 1e+39"), std::string::npos);
  EXPECT_NE(messageOf([&] { loadVolumeMesh(desc(write("double.vdb", {grid(1e300)}))); }).find("= 1e+300"), std::string::npos);
  scaled.densityScale = 1e11;
  EXPECT_FLOAT_EQ(loadVolumeMesh(scaled).maxValue(), 1e38f);
}

TEST_F(VdbTest, LevelSetBecomesFog) {
  auto ls = openvdb::tools::createLevelSetSphere<openvdb::FloatGrid>(5.0f, openvdb::Vec3f(0.0f), 1.0f, 3.0f);
  ls->setName("density");
  ASSERT_EQ(ls->getGridClass(), openvdb::GRID_LEVEL_SET);
  const LatticeMesh mesh = loadVolumeMesh(desc(write("ls.vdb", {ls})));
  const auto v = valuesByIndex(mesh);
  EXPECT_FLOAT_EQ(v.at({0, 0, 0}), 1.0f);  // interior
  EXPECT_EQ(v.count({8, 0, 0}), 0u);       // well outside
  EXPECT_FLOAT_EQ(mesh.maxValue(), 1.0f);
  const auto s = describeVdbFile(dir_ / "ls.vdb");
  EXPECT_EQ(s.at(0).gridClass, "level set");
}

TEST_F(VdbTest, DescribeSummaries) {
  auto g = blob();
  g->setTransform(openvdb::math::Transform::createLinearTransform(0.25));
  const auto s = describeVdbFile(write("two.vdb", {g, velocity()}));
  ASSERT_EQ(s.size(), 2u);
  EXPECT_EQ(s[0].name, "density");
  EXPECT_EQ(s[0].valueType, "float");
  EXPECT_EQ(s[0].gridClass, "fog volume");
  EXPECT_EQ(s[0].activeVoxels, 11u * 10u * 8u);
  EXPECT_EQ(s[0].indexMin, glm::ivec3(2, 0, -3));
  EXPECT_EQ(s[0].indexMax, glm::ivec3(12, 9, 4));
  EXPECT_EQ(s[0].voxelSize, glm::dvec3(0.25));
  EXPECT_TRUE(s[0].hasValueRange);
  EXPECT_FLOAT_EQ(float(s[0].minValue), 0.14f);
  EXPECT_FLOAT_EQ(float(s[0].maxValue), 0.63f);
  EXPECT_EQ(s[0].transformType, "UniformScaleMap");
  EXPECT_EQ(s[1].name, "velocity");
  EXPECT_EQ(s[1].valueType, "vec3s");
  EXPECT_FALSE(s[1].hasValueRange);
  EXPECT_EQ(s[1].activeVoxels, 1u);
}

// The structure check walks every tree OpenVDB reads (metadata, transform, topology, buffers) and must
// end exactly at each grid's offsets: every grid kind, half floats, every compression, instances.
TEST_F(VdbTest, StructureCheckAcceptsEveryGridKindAndCompression) {
  auto fill = [](auto grid, auto value) {
    grid->tree().setValue({1, 2, 3}, value);
    grid->tree().setValue({40, -7, 9}, value);
    grid->tree().setValueOff({41, -7, 9}, value);
    grid->fill(openvdb::CoordBBox({-300, 0, 0}, {-150, 20, 20}), value, true);  // tiles and leaves
    return grid;
  };
  auto half = blob("half");
  half->setSaveFloatAsHalf(true);
  auto instance = openvdb::FloatGrid::create();
  instance->setTree(half->treePtr());
  instance->setName("instance");
  instance->setSaveFloatAsHalf(true);
  auto halfVec = fill(openvdb::Vec3DGrid::create(), openvdb::Vec3d(1, 2, 3));
  halfVec->setName("halfvec");
  halfVec->setSaveFloatAsHalf(true);
  auto frustum = blob("frustum");
  frustum->setTransform(openvdb::math::Transform::createFrustumTransform(openvdb::BBoxd({0, 0, 0}, {20, 20, 20}), 0.5, 10.0, 1.0));
  auto emptyGrid = openvdb::FloatGrid::create(2.0f);
  emptyGrid->setName("empty");
  openvdb::GridPtrVec grids = {blob(), half, instance, halfVec, frustum, emptyGrid,
                               fill(openvdb::DoubleGrid::create(), 2.0), fill(openvdb::Int32Grid::create(), 3),
                               fill(openvdb::Int64Grid::create(), int64_t(4)), fill(openvdb::Vec3SGrid::create(), openvdb::Vec3s(1)),
                               fill(openvdb::Vec3IGrid::create(), openvdb::Vec3i(1)), fill(openvdb::BoolGrid::create(), true),
                               fill(openvdb::MaskGrid::create(), true)};
  for (size_t i = 6; i < grids.size(); ++i) grids[i]->setName("g" + std::to_string(i));
  for (uint32_t compression : std::initializer_list<uint32_t>{openvdb::io::COMPRESS_NONE, openvdb::io::COMPRESS_ZIP, openvdb::io::COMPRESS_ACTIVE_MASK,
        openvdb::io::COMPRESS_BLOSC, openvdb::io::COMPRESS_ZIP | openvdb::io::COMPRESS_ACTIVE_MASK,
        openvdb::io::COMPRESS_BLOSC | openvdb::io::COMPRESS_ACTIVE_MASK}) {
    const fs::path p = dir_ / ("kinds-" + std::to_string(compression) + ".vdb");
    openvdb::io::File f(p.string());
    f.setCompression(compression);
    f.write(grids);
    f.close();
    std::vector<GridSummary> s;
    ASSERT_NO_THROW(s = describeVdbFile(p)) << messageOf([&] { describeVdbFile(p); });
    ASSERT_EQ(s.size(), grids.size());
    std::map<std::string, GridSummary> byName;  // OpenVDB lists grids by name, not in file order
    for (const GridSummary& g : s) byName[g.name] = g;
    for (const auto& g : grids) EXPECT_EQ(byName[g->getName()].activeVoxels, g->activeVoxelCount()) << g->getName();
    EXPECT_EQ(byName["half"].activeVoxels, 11u * 10u * 8u);
    EXPECT_EQ(byName["instance"].activeVoxels, 11u * 10u * 8u);
    EXPECT_EQ(loadVolumeMesh(desc(p, "half")).cells.size(), loadVolumeMesh(desc(p)).cells.size());
    EXPECT_EQ(loadVolumeMesh(desc(p, "instance")).cells.size(), loadVolumeMesh(desc(p)).cells.size());
    EXPECT_GT(loadVolumeMesh(desc(p, "g6")).cells.size(), 0u);
  }
}

// Every compressed chunk's size is bounded by the bytes left in its grid: a blosc chunk of a valid file
// made to claim 128 TB (the size field in front of each blosc header) is a clean error, as is one
// claiming a few bytes more than the grid holds, and an uncompressed chunk of the wrong size.
TEST_F(VdbTest, LyingChunkSizesAreErrors) {
  const fs::path good = dir_ / "blosc.vdb";
  {
    openvdb::io::File f(good.string());
    f.setCompression(openvdb::io::COMPRESS_BLOSC);
    f.write({blob()});
    f.close();
  }
  std::string bytes;
  {
    std::ifstream in(good, std::ios::binary);
    bytes.assign(std::istreambuf_iterator<char>(in), {});
  }
  std::vector<size_t> sizeFields;  // int64 n followed by a blosc header whose compressed size is n
  for (size_t p = 0; p + 8 + 16 <= bytes.size(); ++p) {
    int64_t n;
    uint32_t cbytes;
    std::memcpy(&n, bytes.data() + p, 8);
    std::memcpy(&cbytes, bytes.data() + p + 8 + 12, 4);
    if (n > 16 && bytes[p + 8] == 2 && int64_t(cbytes) == n) sizeFields.push_back(p);
  }
  ASSERT_GE(sizeFields.size(), 2u);
  const size_t last = sizeFields.back();
  for (int64_t lie : {int64_t(1) << 47, int64_t(bytes.size() - last - 8 + 1), int64_t(-3)}) {
    std::string bad = bytes;
    std::memcpy(bad.data() + last, &lie, 8);
    const fs::path p = writeBytes("lie" + std::to_string(lie) + ".vdb", bad);
    const std::string m = messageOf([&] { describeVdbFile(p); });
    EXPECT_NE(m.find(p.string()), std::string::npos) << m;
    EXPECT_NE(m.find("grid 'density': bad " + std::string(lie > 0 ? "compressed" : "uncompressed") + " chunk size"),
              std::string::npos) << m;
  }
  EXPECT_NO_THROW(describeVdbFile(good));
}

// OpenVDB reads a bool as a byte of the file and loads it as a bool, undefined behaviour for a byte
// other than 0 or 1 (tests/fuzz found a root tile's active flag of 128). Each kind of bool it reads
// (a bool metadata entry of the file and of a grid, a root tile's active flag, a bool tree's tile
// value), set to 128 in a valid file, is a clean error that says which.
TEST_F(VdbTest, BytesReadAsBoolsMustBeZeroOrOne) {
  auto density = blob();
  density->insertMeta("flag", openvdb::BoolMetadata(true));
  density->tree().addTile(3, openvdb::Coord(8192, 8192, 8192), 0.25f, false);  // a root tile
  auto mask = openvdb::BoolGrid::create(false);
  mask->setName("mask");
  mask->tree().addTile(3, openvdb::Coord(-4096, 4096, 8192), true, false);
  openvdb::MetaMap fileMeta;
  fileMeta.insertMeta("file_flag", openvdb::BoolMetadata(true));
  const fs::path good = dir_ / "bools.vdb";
  {
    openvdb::io::File f(good.string());
    f.write({density, mask}, fileMeta);
    f.close();
  }
  ASSERT_NO_THROW(describeVdbFile(good)) << messageOf([&] { describeVdbFile(good); });
  std::string bytes;
  {
    std::ifstream in(good, std::ios::binary);
    bytes.assign(std::istreambuf_iterator<char>(in), {});
  }
  auto le = [](std::initializer_list<int32_t> ints) {
    std::string out;
    for (int32_t i : ints) out.append(reinterpret_cast<const char*>(&i), 4);
    return out;
  };
  const float quarter = 0.25f;
  const std::string boolMeta = le({4}) + "bool" + le({1}) + "\x01";
  struct Case {
    std::string pattern;  // the bool is the pattern's last byte
    std::string what;
  };
  const Case cases[] = {
      {le({9}) + "file_flag" + boolMeta, "bool metadata 'file_flag'"},
      {le({4}) + "flag" + boolMeta, "bool metadata 'flag'"},
      {le({8192, 8192, 8192}) + std::string(reinterpret_cast<const char*>(&quarter), 4) + std::string(1, '\0'),
       "root tile active flag"},
      {le({-4096, 4096, 8192}) + "\x01", "root tile value"},
  };
  for (const Case& c : cases) {
    const size_t at = bytes.find(c.pattern);
    ASSERT_NE(at, std::string::npos) << c.what;
    ASSERT_EQ(bytes.find(c.pattern, at + 1), std::string::npos) << c.what;
    std::string bad = bytes;
    bad[at + c.pattern.size() - 1] = char(0x80);
    const fs::path p = writeBytes("bool128.vdb", bad);
    const std::string m = messageOf([&] {
      describeVdbFile(p);
      loadVolumeMesh(desc(p));
    });
    EXPECT_NE(m.find(p.string() + ": corrupt OpenVDB file"), std::string::npos) << c.what << ": " << m;
    EXPECT_NE(m.find(c.what + " (a byte other than 0 or 1)"), std::string::npos) << m;
  }
}

// OpenVDB reads the file's UUID with a formatted stream operator that skips whitespace, so a form feed
// inside it shifted every later read by one byte (tests/fuzz: 13 GB from a 7 KB file). Anything but
// the canonical 8-4-4-4-12 hex digits is refused; the canonical form in either case is read.
TEST_F(VdbTest, UuidMustBeCanonical) {
  const fs::path good = write("uuid.vdb", {blob()});
  std::string bytes;
  {
    std::ifstream in(good, std::ios::binary);
    bytes.assign(std::istreambuf_iterator<char>(in), {});
  }
  const size_t uuidAt = 8 + 4 + 4 + 4 + 1;  // magic, format version, library version, grid offsets flag
  ASSERT_EQ(bytes[uuidAt + 8], '-');
  for (const auto& [at, c] : std::initializer_list<std::pair<size_t, char>>{{20, '\x0c'}, {0, ' '}, {8, 'a'}, {35, 'g'}}) {
    std::string bad = bytes;
    bad[uuidAt + at] = c;
    const fs::path p = writeBytes("bad-uuid.vdb", bad);
    const std::string m = messageOf([&] { describeVdbFile(p); });
    EXPECT_NE(m.find(p.string() + ": corrupt OpenVDB file (bad file UUID"), std::string::npos) << m;
  }
  std::string upper = bytes;
  for (size_t i = 0; i < 36; ++i) upper[uuidAt + i] = char(std::toupper(static_cast<unsigned char>(upper[uuidAt + i])));
  const fs::path p = writeBytes("upper-uuid.vdb", upper);
  EXPECT_NO_THROW(loadVolumeMesh(desc(p))) << messageOf([&] { loadVolumeMesh(desc(p)); });
}

TEST(VdbShared, BlenderFluidFile) {
  const fs::path p = fs::path(NEBEL_SHARED_DATA) / "vdb" / "fluid_data_0190.vdb";
  if (!fs::exists(p)) GTEST_SKIP() << p << " not present";
  const auto s = describeVdbFile(p);
  std::vector<std::string> names;
  for (const auto& g : s) names.push_back(g.name);
  EXPECT_EQ(names, (std::vector<std::string>{"density", "flame", "shadow", "temperature", "velocity"}));
  VolumeDesc d;
  d.file = p;
  const LatticeMesh mesh = loadVolumeMesh(d);
  EXPECT_GT(mesh.cells.size(), 1000u);
  EXPECT_GT(mesh.maxValue(), 0.0f);
  EXPECT_NEAR(mesh.maxTetEdgeMetres(), std::sqrt(3.0) * s[0].voxelSize.x, 1e-9);
  glm::dvec3 lo, hi;
  mesh.worldBounds(lo, hi);
  EXPECT_TRUE(glm::all(glm::lessThan(lo, hi)));
}

}  // namespace
}  // namespace nebel

// Found by tests/fuzz (fuzz_vdb): a 40-byte file claiming format version 0 went to OpenVDB unchecked,
// whose metadata reader allocated 3.7 GB. Unknown versions are now a clean error naming the file.
TEST(VdbRegression, UnknownFormatVersionIsAnError) {
  std::filesystem::path file =
      std::filesystem::path(NEBEL_SOURCE_DIR) / "tests/fuzz/regressions/fuzz_vdb/oom-file-metadata-length";
  try {
    nebel::describeVdbFile(file);
    FAIL() << "no error";
  } catch (const nebel::UserError& e) {
    EXPECT_NE(std::string(e.what()).find("version 0"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find(file.string()), std::string::npos) << e.what();
  }
}

// Found by tests/fuzz (fuzz_vdb): one byte of a node mask flipped (8 more children), so OpenVDB read a
// blosc chunk size from the wrong place, claiming 128 TB, and allocated it before reading. The walk reads
// the tree as OpenVDB does, with every size bounded by the bytes left in the grid: here the extra
// children run past the grid's end.
TEST(VdbRegression, LyingCompressedChunkSizeIsAnError) {
  std::filesystem::path file =
      std::filesystem::path(NEBEL_SOURCE_DIR) / "tests/fuzz/regressions/fuzz_vdb/huge-alloc-blosc-size";
  for (int pass = 0; pass < 2; ++pass) {
    try {
      if (pass == 0) {
        nebel::describeVdbFile(file);
      } else {
        nebel::VolumeDesc d;
        d.file = file;
        (void)nebel::loadVolumeMesh(d);
      }
      FAIL() << "no error";
    } catch (const nebel::UserError& e) {
      const std::string m = e.what();
      EXPECT_NE(m.find(file.string()), std::string::npos) << m;
      EXPECT_NE(m.find("corrupt OpenVDB file: grid 'density' runs past its end"), std::string::npos) << m;
    }
  }
}

// Found by tests/fuzz (fuzz_vdb) after the walk above: one flipped bit in a blosc chunk's header flags;
// OpenVDB's decompression failed and it leaked the tree nodes read so far. The walk now decompresses
// every chunk itself, so OpenVDB only ever sees chunks that decompress to their size.
TEST(VdbRegression, UndecompressibleChunkIsAnError) {
  std::filesystem::path file =
      std::filesystem::path(NEBEL_SOURCE_DIR) / "tests/fuzz/regressions/fuzz_vdb/leak-undecompressible-blosc-chunk";
  try {
    nebel::describeVdbFile(file);
    FAIL() << "no error";
  } catch (const nebel::UserError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find(file.string()), std::string::npos) << m;
    EXPECT_NE(m.find("blosc chunk"), std::string::npos) << m;
  }
}

// Found by tests/fuzz (fuzz_vdb): a grid whose scale map is singular; OpenVDB's affine map threw
// openvdb::ArithmeticError (not a UserError) from loadVolumeMesh.
TEST(VdbRegression, SingularTransformIsAnError) {
  std::filesystem::path file = std::filesystem::path(NEBEL_SOURCE_DIR) / "tests/fuzz/regressions/fuzz_vdb/singular-transform";
  std::vector<std::string> grids{"density"};
  try {
    for (const auto& g : nebel::describeVdbFile(file)) grids.push_back(g.name);
  } catch (const nebel::UserError&) {
  }
  bool sawTransformError = false;
  for (const std::string& grid : grids) {
    nebel::VolumeDesc d;
    d.file = file;
    d.grid = grid;
    try {
      (void)nebel::loadVolumeMesh(d);
    } catch (const nebel::UserError& e) {
      const std::string m = e.what();
      EXPECT_NE(m.find(file.string()), std::string::npos) << m;
      sawTransformError = sawTransformError || m.find("not invertible") != std::string::npos;
    }
  }
  EXPECT_TRUE(sawTransformError);
}
