// OpenVDB files: validation, grid summaries, loading a grid into a LatticeMesh.
//
// OpenVDB itself does not notice every bad file: a header cut short reads as a file with no grids,
// a grid cut by a few bytes may load silently, and delayed loading memory-maps the file (a truncated
// file can then fault on access). So files are opened without delayed loading, and before OpenVDB
// sees them we walk the container structure ourselves (header, file metadata, grid descriptors with
// their end offsets) and reject anything that ends early or points past the end of the file.
#include "volume/vdb_volume.h"

#include "core/error.h"
#include "volume/vdb_mesh.h"

#include <openvdb/io/File.h>
#include <openvdb/openvdb.h>
#include <openvdb/tools/Count.h>

#include <cerrno>
#include <cstring>
#include <fstream>
#include <memory>
#include <mutex>

namespace nebel {
namespace {

void initOpenVdb() {
  static std::once_flag once;
  std::call_once(once, [] { openvdb::initialize(); });
}

// OpenVDB messages can carry garbage read from a broken file: printable ASCII only, spaces collapsed,
// at most 200 characters.
std::string sanitize(const std::string& text) {
  std::string out;
  for (char c : text) {
    const unsigned char u = static_cast<unsigned char>(c);
    const char k = (u >= 32 && u < 127) ? c : (u == '\n' || u == '\t' || u == '\r') ? ' ' : '?';
    if (k == ' ' && (out.empty() || out.back() == ' ')) continue;
    out.push_back(k);
    if (out.size() >= 200) {
      out += "...";
      break;
    }
  }
  while (!out.empty() && out.back() == ' ') out.pop_back();
  return out;
}

// Walks the VDB container (io/Archive.cc, io/GridDescriptor.cc, file format >= 222).
class StructureCheck {
 public:
  StructureCheck(const std::filesystem::path& file, uint64_t size) : file_(file), size_(size) {}

  void run() {
    in_.open(file_, std::ios::binary);
    if (!in_) fail("{}: cannot open: {}", file_.string(), std::strerror(errno));
    int64_t magic = 0;
    if (size_ < 8) notVdb();
    read(&magic, 8);
    if (magic != int64_t(openvdb::OPENVDB_MAGIC)) notVdb();
    uint32_t version = 0, major = 0, minor = 0;
    read(&version, 4);
    // Layouts this walk does not know are refused, not handed to OpenVDB unchecked: its readers trust
    // the sizes they read (tests/fuzz found a 40-byte file of version 0 that allocated 3.7 GB).
    if (version < openvdb::OPENVDB_FILE_VERSION_NODE_MASK_COMPRESSION)
      fail("{}: OpenVDB file format version {} is older than nebel reads ({}, OpenVDB 1.0)", file_.string(), version,
           int(openvdb::OPENVDB_FILE_VERSION_NODE_MASK_COMPRESSION));
    if (version > openvdb::OPENVDB_FILE_VERSION)
      fail("{}: OpenVDB file format version {} is newer than this OpenVDB ({}) reads", file_.string(), version,
           int(openvdb::OPENVDB_FILE_VERSION));
    read(&major, 4);
    read(&minor, 4);
    char hasGridOffsets = 0;
    read(&hasGridOffsets, 1);
    char uuid[36];
    read(uuid, 36);
    uint32_t metaCount = 0;
    read(&metaCount, 4);
    if (metaCount > size_) corrupt("file metadata count");
    for (uint32_t i = 0; i < metaCount; ++i) {
      skipString();
      skipString();
      uint32_t bytes = 0;
      read(&bytes, 4);
      skip(bytes);
    }
    if (!hasGridOffsets) return;
    int32_t gridCount = 0;
    read(&gridCount, 4);
    if (gridCount < 0 || uint64_t(gridCount) > size_) corrupt("grid count");
    for (int32_t g = 0; g < gridCount; ++g) {
      const std::string name = readString();
      skipString();  // type
      skipString();  // instance parent (file version >= 216)
      int64_t gridPos = 0, blockPos = 0, endPos = 0;
      read(&gridPos, 8);
      read(&blockPos, 8);
      read(&endPos, 8);
      const int64_t here = int64_t(in_.tellg());
      if (gridPos < here || blockPos < gridPos || endPos < blockPos)
        corrupt(fmt::format("grid '{}' descriptor", sanitize(name)));
      if (uint64_t(endPos) > size_)
        fail("{}: truncated OpenVDB file: grid '{}' ends at byte {} but the file has {} bytes", file_.string(),
             sanitize(name), endPos, size_);
      in_.seekg(endPos);
      pos_ = uint64_t(endPos);
    }
  }

 private:
  [[noreturn]] void notVdb() { fail("{}: not an OpenVDB file (no VDB magic number)", file_.string()); }
  [[noreturn]] void truncated() { fail("{}: truncated OpenVDB file (ends inside the header at byte {})", file_.string(), size_); }
  [[noreturn]] void corrupt(const std::string& what) { fail("{}: corrupt OpenVDB file (bad {})", file_.string(), what); }

  void read(void* p, uint64_t n) {
    if (pos_ + n > size_) truncated();
    in_.read(static_cast<char*>(p), std::streamsize(n));
    if (uint64_t(in_.gcount()) != n) truncated();
    pos_ += n;
  }
  void skip(uint64_t n) {
    if (pos_ + n > size_) truncated();
    in_.seekg(std::streamoff(n), std::ios::cur);
    pos_ += n;
  }
  std::string readString() {
    uint32_t len = 0;
    read(&len, 4);
    if (pos_ + len > size_) truncated();
    std::string s(len, '\0');
    read(s.data(), len);
    return s;
  }
  void skipString() {
    uint32_t len = 0;
    read(&len, 4);
    skip(len);
  }

  std::filesystem::path file_;
  uint64_t size_;
  uint64_t pos_ = 0;
  std::ifstream in_;
};

struct OpenFile {
  std::unique_ptr<openvdb::io::File> file;
  openvdb::GridPtrVecPtr grids;  // metadata and transforms only
};

OpenFile openVdb(const std::filesystem::path& path) {
  const std::string name = path.string();
  std::error_code ec;
  const auto status = std::filesystem::status(path, ec);
  if (ec || !std::filesystem::exists(status)) fail("{}: no such file", name);
  if (std::filesystem::is_directory(status)) fail("{}: is a directory, not an OpenVDB file", name);
  const uint64_t size = std::filesystem::file_size(path, ec);
  if (ec) fail("{}: cannot read: {}", name, ec.message());
  if (size == 0) fail("{}: empty file, not an OpenVDB file", name);
  StructureCheck(path, size).run();

  initOpenVdb();
  OpenFile out;
  try {
    out.file = std::make_unique<openvdb::io::File>(name);
    out.file->open(/*delayLoad=*/false);
    out.grids = out.file->readAllGridMetadata();
  } catch (const std::exception& e) {
    fail("{}: cannot read OpenVDB file: {}", name, sanitize(e.what()));
  }
  if (!out.grids || out.grids->empty()) fail("{}: OpenVDB file holds no grids (truncated?)", name);
  return out;
}

openvdb::GridBase::Ptr readGrid(OpenFile& f, const std::filesystem::path& path, const std::string& gridName) {
  try {
    return f.file->readGrid(gridName);
  } catch (const std::exception& e) {
    fail("{}: cannot read grid '{}': {}", path.string(), gridName, sanitize(e.what()));
  }
}

template <class GridT>
bool valueRange(const openvdb::GridBase& base, double& lo, double& hi) {
  const auto* grid = dynamic_cast<const GridT*>(&base);
  if (!grid) return false;
  const auto mm = openvdb::tools::minMax(grid->tree());
  lo = double(mm.min());
  hi = double(mm.max());
  return true;
}

}  // namespace

std::vector<GridSummary> describeVdbFile(const std::filesystem::path& file) {
  OpenFile f = openVdb(file);
  std::vector<GridSummary> out;
  for (const openvdb::GridBase::Ptr& meta : *f.grids) {
    const openvdb::GridBase::Ptr grid = readGrid(f, file, meta->getName());
    GridSummary s;
    s.name = grid->getName();
    s.valueType = grid->valueType();
    s.gridClass = openvdb::GridBase::gridClassToString(grid->getGridClass());
    s.activeVoxels = grid->activeVoxelCount();
    if (s.activeVoxels > 0) {
      const openvdb::CoordBBox bb = grid->evalActiveVoxelBoundingBox();
      s.indexMin = glm::ivec3(bb.min().x(), bb.min().y(), bb.min().z());
      s.indexMax = glm::ivec3(bb.max().x(), bb.max().y(), bb.max().z());
      s.hasValueRange = valueRange<openvdb::FloatGrid>(*grid, s.minValue, s.maxValue) ||
                        valueRange<openvdb::DoubleGrid>(*grid, s.minValue, s.maxValue) ||
                        valueRange<openvdb::Int32Grid>(*grid, s.minValue, s.maxValue) ||
                        valueRange<openvdb::Int64Grid>(*grid, s.minValue, s.maxValue);
    }
    const openvdb::Vec3d vs = grid->voxelSize();
    s.voxelSize = glm::dvec3(vs.x(), vs.y(), vs.z());
    s.transformType = grid->transform().mapType();
    out.push_back(std::move(s));
  }
  return out;
}

LatticeMesh loadVolumeMesh(const VolumeDesc& desc) {
  const std::string name = desc.file.string();
  OpenFile f = openVdb(desc.file);
  openvdb::GridBase::Ptr meta;
  for (const openvdb::GridBase::Ptr& g : *f.grids)
    if (g->getName() == desc.grid) {
      meta = g;
      break;
    }
  if (!meta) {
    std::string list;
    for (const openvdb::GridBase::Ptr& g : *f.grids)
      list += fmt::format("{}{} ({})", list.empty() ? "" : ", ", sanitize(g->getName()), g->valueType());
    fail("{}: no grid named '{}'; grids are: {}", name, desc.grid, list);
  }
  const std::string what = fmt::format("{}: grid '{}'", name, desc.grid);
  if (!meta->isType<openvdb::FloatGrid>() && !meta->isType<openvdb::DoubleGrid>())
    fail("{} holds {} values; only scalar float or double grids can be rendered", what, meta->valueType());
  (void)worldFromIndexOf(meta->transform(), what);  // reject frustum transforms before reading voxels
  const openvdb::GridBase::Ptr grid = readGrid(f, desc.file, desc.grid);
  if (auto fg = openvdb::gridPtrCast<openvdb::FloatGrid>(grid))
    return detail::consumeGrid(*fg, desc.densityScale, desc.worldFromFile, what);
  if (auto dg = openvdb::gridPtrCast<openvdb::DoubleGrid>(grid))
    return detail::consumeGrid(*dg, desc.densityScale, desc.worldFromFile, what);
  fail("{} holds {} values; only scalar float or double grids can be rendered", what, grid->valueType());
}

}  // namespace nebel
