// Fog-volume grids from PVM volumes and cloud fields, and atomic OpenVDB writes (see vdb_write.h).
// Also the OpenVDB-free entry points importPvmToVdb (pvm.h) and writeCloudVdb (cloudgen.h).
//
// Grids are built leaf by leaf: the index box is cut into 8^3 blocks, each block is filled in parallel
// (TBB) into its own leaf node, non-zero voxels active, and the non-empty leaves are then added to the
// tree in block order, so the result does not depend on the thread schedule and no dense copy of the
// volume is ever held.
#include "volume/vdb_write.h"

#include "core/error.h"
#include "core/temp_files.h"

#include <openvdb/io/File.h>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <atomic>
#include <chrono>
#include <limits>
#include <mutex>
#include <unistd.h>

namespace nebel {
namespace {

namespace fs = std::filesystem;
using LeafT = openvdb::FloatTree::LeafNodeType;

void initOpenVdb() {
  static std::once_flag once;
  std::call_once(once, [] { openvdb::initialize(); });
}

struct FillStats {
  uint64_t active = 0;
  float minValue = 0.0f, maxValue = 0.0f;
};

// Fills `tree` with value(i, j, k) for 0 <= (i, j, k) < dims; zeros stay inactive background.
template <typename F>
FillStats fillTree(openvdb::FloatTree& tree, const glm::ivec3& dims, const F& value, Progress* progress = nullptr) {
  constexpr int D = int(LeafT::DIM);
  const int64_t bx = (dims.x + D - 1) / D, by = (dims.y + D - 1) / D, bz = (dims.z + D - 1) / D;
  FillStats stats;
  stats.minValue = std::numeric_limits<float>::max();
  stats.maxValue = 0.0f;
  openvdb::tree::ValueAccessor<openvdb::FloatTree> acc(tree);
  // One z layer of blocks at a time bounds the pointer table.
  std::vector<LeafT*> leaves(size_t(bx * by), nullptr);
  for (int64_t kb = 0; kb < bz; ++kb) {
    tbb::parallel_for(tbb::blocked_range<size_t>(0, leaves.size()), [&](const tbb::blocked_range<size_t>& r) {
      for (size_t b = r.begin(); b != r.end(); ++b) {
        const int i0 = int(int64_t(b) % bx) * D, j0 = int(int64_t(b) / bx) * D, k0 = int(kb) * D;
        auto leaf = std::make_unique<LeafT>(openvdb::Coord(i0, j0, k0), 0.0f, false);
        bool any = false;
        const int i1 = std::min(dims.x, i0 + D), j1 = std::min(dims.y, j0 + D), k1 = std::min(dims.z, k0 + D);
        for (int k = k0; k < k1; ++k)
          for (int j = j0; j < j1; ++j)
            for (int i = i0; i < i1; ++i) {
              const float v = value(i, j, k);
              if (v != 0.0f) {
                leaf->setValueOn(openvdb::Coord(i, j, k), v);
                any = true;
              }
            }
        leaves[b] = any ? leaf.release() : nullptr;
      }
    });
    for (LeafT*& leaf : leaves) {
      if (!leaf) continue;
      for (auto it = leaf->cbeginValueOn(); it; ++it) {
        stats.minValue = std::min(stats.minValue, *it);
        stats.maxValue = std::max(stats.maxValue, *it);
      }
      stats.active += leaf->onVoxelCount();
      acc.addLeaf(leaf);  // the tree owns it now
      leaf = nullptr;
    }
    if (progress) progress->advance(std::min<int64_t>(D, dims.z - kb * D));
  }
  if (stats.active == 0) stats.minValue = 0.0f;
  return stats;
}

openvdb::FloatGrid::Ptr newFogGrid(const std::string& name) {
  initOpenVdb();
  auto grid = openvdb::FloatGrid::create(0.0f);
  grid->setName(name);
  grid->setGridClass(openvdb::GRID_FOG_VOLUME);
  return grid;
}

}  // namespace

openvdb::FloatGrid::Ptr gridFromPvm(const DenseVolume& volume, const std::string& name) {
  NEBEL_CHECK(volume.raw.size() == volume.voxelCount(), "raw {} voxels {}", volume.raw.size(), volume.voxelCount());
  auto grid = newFogGrid(name);
  const float inv = float(1.0 / volume.maxPossible());
  const size_t nx = size_t(volume.dims.x), ny = size_t(volume.dims.y);
  fillTree(grid->tree(), volume.dims, [&](int i, int j, int k) {
    return float(volume.raw[size_t(i) + nx * (size_t(j) + ny * size_t(k))]) * inv;
  });
  const glm::dvec3 s = volume.scale;
  if (s.x == s.y && s.y == s.z) {
    grid->setTransform(openvdb::math::Transform::createLinearTransform(s.x));
  } else {
    openvdb::math::MapBase::Ptr map(new openvdb::math::ScaleMap(openvdb::Vec3d(s.x, s.y, s.z)));
    grid->setTransform(openvdb::math::Transform::Ptr(new openvdb::math::Transform(map)));
  }
  if (!volume.description.empty()) grid->insertMeta("pvm_description", openvdb::StringMetadata(volume.description));
  if (!volume.courtesy.empty()) grid->insertMeta("pvm_courtesy", openvdb::StringMetadata(volume.courtesy));
  if (!volume.parameter.empty()) grid->insertMeta("pvm_parameter", openvdb::StringMetadata(volume.parameter));
  if (!volume.comment.empty()) grid->insertMeta("pvm_comment", openvdb::StringMetadata(volume.comment));
  return grid;
}

openvdb::FloatGrid::Ptr gridFromCloud(const CloudField& field, const std::string& name, CloudResult* result,
                                      Progress* progress) {
  auto grid = newFogGrid(name);
  const CloudLayout& l = field.layout();
  const FillStats st = fillTree(grid->tree(), l.dims, [&](int i, int j, int k) { return field.densityAt(i, j, k); }, progress);
  const openvdb::CoordBBox bbox = grid->evalActiveVoxelBoundingBox();
  const int minJ = st.active > 0 ? bbox.min().y() : 0;
  // Voxel (i, j, k) at x = (i + 1/2) v - nx v / 2, y = (j - minJ) v, z likewise: the lowest active layer
  // is at y = 0 (it is layer 0 for every type by construction; the shift only guards that).
  const double v = l.voxelSize;
  auto xform = openvdb::math::Transform::createLinearTransform(v);
  xform->postTranslate(openvdb::Vec3d(0.5 * v - 0.5 * l.dims.x * v, -minJ * v, 0.5 * v - 0.5 * l.dims.z * v));
  grid->setTransform(xform);
  grid->insertMeta("cloud_type", openvdb::StringMetadata(std::string(enumName(field.spec().type))));
  grid->insertMeta("cloud_seed", openvdb::Int64Metadata(int64_t(field.spec().seed)));
  grid->insertMeta("cloud_size", openvdb::Int32Metadata(field.spec().size));
  if (result) {
    result->layout = l;
    result->activeVoxels = st.active;
    result->minValue = st.minValue;
    result->maxValue = st.maxValue;
    if (st.active > 0) {
      const openvdb::Vec3d lo = xform->indexToWorld(bbox.min()), hi = xform->indexToWorld(bbox.max());
      result->activeMin = glm::dvec3(lo.x(), lo.y(), lo.z());
      result->activeMax = glm::dvec3(hi.x(), hi.y(), hi.z());
    }
  }
  return grid;
}

void writeGridsAtomic(const openvdb::GridPtrVec& grids, const fs::path& out) {
  initOpenVdb();
  const std::string name = out.string();
  std::error_code ec;
  if (out.empty()) fail("output file name is empty");
  if (fs::is_directory(out, ec)) fail("{}: cannot write: is a directory", name);
  const fs::path parent = out.has_parent_path() ? out.parent_path() : fs::path(".");
  if (!fs::is_directory(parent, ec)) fail("{}: cannot write: folder {} does not exist", name, parent.string());
  static std::atomic<uint64_t> counter{0};
  fs::path tmp = out;
  tmp += fmt::format(".tmp-{}-{}", int64_t(::getpid()), counter.fetch_add(1));
  TrackedTemp tracked(tmp);
  try {
    openvdb::io::File file(tmp.string());
    file.write(grids);
    file.close();
  } catch (const std::exception& e) {
    fs::remove(tmp, ec);
    fail("{}: cannot write: {}", name, e.what());
  }
  injectSignalInWrite();
  fs::rename(tmp, out, ec);
  if (ec) {
    std::error_code ec2;
    fs::remove(tmp, ec2);
    fail("{}: cannot write: {}", name, ec.message());
  }
}

PvmImportResult importPvmToVdb(const fs::path& in, const fs::path& out, const std::string& grid) {
  if (grid.empty()) fail("--grid: the grid name must not be empty");
  PvmImportResult r;
  r.volume = readPvm(in);
  auto g = gridFromPvm(r.volume, grid);
  float maxValue = 0.0f;
  uint64_t active = 0;
  for (auto it = g->cbeginValueOn(); it; ++it) {
    maxValue = std::max(maxValue, *it);
    active += it.getVoxelCount();
  }
  r.activeVoxels = active;
  r.maxValue = maxValue;
  writeGridsAtomic({g}, out);
  return r;
}

CloudResult writeCloudVdb(const CloudSpec& spec, const fs::path& out, const std::string& grid, Progress* progress) {
  if (grid.empty()) fail("--grid: the grid name must not be empty");
  CloudResult r;
  const auto t0 = std::chrono::steady_clock::now();
  const CloudField field(spec);
  auto g = gridFromCloud(field, grid, &r, progress);
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  writeGridsAtomic({g}, out);
  return r;
}

}  // namespace nebel
