// Procedural clouds: determinism, value range, base at y = 0, extents, per-type density levels, the
// written file.
#include "core/error.h"
#include "tests/common/user_error.h"
#include "volume/cloudgen.h"
#include "volume/procedural_volume.h"
#include "volume/vdb_volume.h"
#include "volume/vdb_write.h"

#include <gtest/gtest.h>
#include <openvdb/io/File.h>
#include <openvdb/openvdb.h>

#include <filesystem>
#include <map>
#include <string>
#include <unistd.h>

namespace nebel {
namespace {

namespace fs = std::filesystem;

struct Stats {
  uint64_t active = 0;
  float minV = 1e30f, maxV = -1e30f;
  openvdb::Vec3d lo{1e30}, hi{-1e30};  // world bbox of active voxel centres
};

Stats stats(const openvdb::FloatGrid& g) {
  Stats s;
  for (auto it = g.cbeginValueOn(); it; ++it) {
    EXPECT_TRUE(it.isVoxelValue());
    ++s.active;
    s.minV = std::min(s.minV, *it);
    s.maxV = std::max(s.maxV, *it);
    const openvdb::Vec3d w = g.indexToWorld(it.getCoord());
    s.lo = openvdb::math::minComponent(s.lo, w);
    s.hi = openvdb::math::maxComponent(s.hi, w);
  }
  return s;
}

openvdb::FloatGrid::Ptr make(CloudType type, uint64_t seed, int size) {
  openvdb::initialize();
  CloudSpec spec;
  spec.type = type;
  spec.seed = seed;
  spec.size = size;
  return gridFromCloud(CloudField(spec), "density");
}

// Same active set and same values.
bool identical(const openvdb::FloatGrid& a, const openvdb::FloatGrid& b) {
  if (a.activeVoxelCount() != b.activeVoxelCount()) return false;
  auto acc = b.getConstAccessor();
  for (auto it = a.cbeginValueOn(); it; ++it) {
    float v = 0.0f;
    if (!acc.probeValue(it.getCoord(), v) || v != *it) return false;
  }
  return true;
}

class CloudTypeTest : public ::testing::TestWithParam<CloudType> {};

TEST_P(CloudTypeTest, DeterministicPerSeed) {
  const CloudType t = GetParam();
  auto a = make(t, 7, 40), b = make(t, 7, 40), c = make(t, 8, 40);
  EXPECT_TRUE(identical(*a, *b));
  EXPECT_FALSE(identical(*a, *c));
}

TEST_P(CloudTypeTest, ShapeRangeBaseAndExtent) {
  const CloudType t = GetParam();
  const int size = 64;
  CloudSpec spec;
  spec.type = t;
  spec.size = size;
  spec.seed = 3;
  const CloudLayout l = cloudLayout(spec);
  auto g = make(t, 3, size);
  const Stats s = stats(*g);
  const uint64_t total = uint64_t(l.dims.x) * uint64_t(l.dims.y) * uint64_t(l.dims.z);
  SCOPED_TRACE(std::string(enumName(t)));
  EXPECT_EQ(g->getGridClass(), openvdb::GRID_FOG_VOLUME);
  EXPECT_GT(s.active, total / 100) << "nearly empty";
  EXPECT_LT(s.active, total) << "full box";
  EXPECT_GT(s.minV, 0.0f);
  EXPECT_LE(s.maxV, 1.0f);
  const double v = l.voxelSize;
  EXPECT_DOUBLE_EQ(g->voxelSize().x(), v);
  EXPECT_NEAR(s.lo.y(), 0.0, v) << "base not at y = 0";
  // Extent: within the documented box (plus a voxel) and filling a good part of it.
  const glm::dvec3 e = cloudExtentMetres(t);
  EXPECT_GE(s.lo.x(), -0.5 * e.x - v);
  EXPECT_LE(s.hi.x(), 0.5 * e.x + v);
  EXPECT_GE(s.lo.z(), -0.5 * e.z - v);
  EXPECT_LE(s.hi.z(), 0.5 * e.z + v);
  EXPECT_LE(s.hi.y(), e.y + v);
  EXPECT_GT(s.hi.x() - s.lo.x(), 0.5 * e.x);
  EXPECT_GT(s.hi.z() - s.lo.z(), 0.5 * e.z);
  EXPECT_GT(s.hi.y() - s.lo.y(), 0.5 * e.y);
  // The longest axis has `size` voxels.
  EXPECT_EQ(std::max({l.dims.x, l.dims.y, l.dims.z}), size);
  // Density levels per type.
  switch (t) {
    case CloudType::Cirrus: EXPECT_LE(s.maxV, 0.15f); break;
    case CloudType::Stratus: EXPECT_LE(s.maxV, 0.45f); EXPECT_GE(s.maxV, 0.15f); break;
    case CloudType::Cumulus: EXPECT_GE(s.maxV, 0.7f); break;
    case CloudType::Cumulonimbus: EXPECT_GE(s.maxV, 0.8f); break;
  }
}

INSTANTIATE_TEST_SUITE_P(AllTypes, CloudTypeTest,
                         ::testing::Values(CloudType::Cumulus, CloudType::Stratus, CloudType::Cirrus,
                                           CloudType::Cumulonimbus),
                         [](const auto& info) { return std::string(enumName(info.param)); });

TEST(CloudGen, Layouts) {
  CloudSpec spec;
  spec.size = 256;
  spec.type = CloudType::Cumulus;
  EXPECT_EQ(cloudLayout(spec).dims, glm::ivec3(256, 171, 256));
  spec.type = CloudType::Stratus;
  EXPECT_EQ(cloudLayout(spec).dims, glm::ivec3(256, 26, 256));
  spec.type = CloudType::Cirrus;
  EXPECT_EQ(cloudLayout(spec).dims, glm::ivec3(256, 13, 128));
  spec.type = CloudType::Cumulonimbus;
  EXPECT_EQ(cloudLayout(spec).dims, glm::ivec3(205, 256, 205));
}

TEST(CloudGen, BadOptions) {
  EXPECT_THROW(parseCloudType("nimbus"), UserError);
  try {
    parseCloudType("nimbus");
  } catch (const UserError& e) {
    EXPECT_NE(std::string(e.what()).find("cumulonimbus"), std::string::npos) << e.what();
  }
  for (const char* name : {"cumulus", "stratus", "cirrus", "cumulonimbus"})
    EXPECT_EQ(enumName(parseCloudType(name)), name);
  CloudSpec spec;
  spec.size = 2;
  EXPECT_THROW(cloudLayout(spec), UserError);
  spec.size = 5000;
  EXPECT_THROW(cloudLayout(spec), UserError);
}

TEST(CloudGen, WritesFile) {
  const fs::path dir = fs::temp_directory_path() / ("nebel_test_cloud_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  CloudSpec spec;
  spec.type = CloudType::Cumulus;
  spec.size = 32;
  const fs::path out = dir / "c.vdb";
  const CloudResult r = writeCloudVdb(spec, out);
  EXPECT_GT(r.activeVoxels, 0u);
  const auto summary = describeVdbFile(out);
  ASSERT_EQ(summary.size(), 1u);
  EXPECT_EQ(summary[0].name, "density");
  EXPECT_EQ(summary[0].gridClass, "fog volume");
  EXPECT_EQ(summary[0].activeVoxels, r.activeVoxels);
  EXPECT_LE(summary[0].maxValue, 1.0);
  EXPECT_NEAR(r.activeMin.y, 0.0, 1e-9);
  VolumeDesc desc;
  desc.file = out;
  EXPECT_NO_THROW(loadVolumeMesh(desc));
  // Bad destination: UserError naming it, nothing written.
  EXPECT_THROW(writeCloudVdb(spec, dir / "missing" / "c.vdb"), UserError);
  size_t entries = 0;
  for ([[maybe_unused]] const auto& e : fs::directory_iterator(dir)) ++entries;
  EXPECT_EQ(entries, 1u);
  std::error_code ec;
  fs::remove_all(dir, ec);
}

// Issue 14: a cloud's largest extinction, absorption x the largest density (density_scale x value),
// at most 1e9 per metre like an emissive volume's absorption, checked once the volume is loaded and
// named by its index: density_scale 1e12 gave 7e10 per metre (the reference's image broke into
// speckles, and float's squares of it overflow beyond 1e19). An emissive volume's extinction is its
// absorption's values, bounded at parse, whatever density_scale.
TEST(CloudGen, SceneCloudExtinctionIsBounded) {
  VolumeDesc d;
  d.procedural.enabled = true;
  d.procedural.size = 8;
  d.optics = VolumeOptics::Cloud;
  d.cloudExtinction = 0.08;
  const float densest = loadSceneVolume(d, 0).maxValue();
  EXPECT_GT(densest, 0.5f);
  d.densityScale = 1e12;
  const std::string m = test::messageOf([&] { loadSceneVolume(d, 3); });
  EXPECT_NE(m.find(fmt::format("volumes.3 (procedural cumulus): optics cloud: its largest extinction, absorption 0.08 x the "
                               "largest density {:g} (density_scale 1e+12 x value), is {:g} per metre; at most 1e+09",
                               1e12f * densest, 0.08 * double(1e12f * densest))),
            std::string::npos)
      << m;
  d.densityScale = 0.99e9 / 0.08 / densest;
  EXPECT_NO_THROW(loadSceneVolume(d, 3));
  d.densityScale = 1e12;
  d.optics = VolumeOptics::Emissive;
  EXPECT_NO_THROW(loadSceneVolume(d, 3));
}

}  // namespace
}  // namespace nebel
