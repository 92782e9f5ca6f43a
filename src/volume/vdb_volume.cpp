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

#include <fmt/ranges.h>
#include <openvdb/io/File.h>
#include <openvdb/openvdb.h>
#include <openvdb/tools/Count.h>

#include <blosc.h>
#include <zlib.h>

#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <fstream>
#include <array>
#include <limits>
#include <map>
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

// Walks the VDB container (io/Archive.cc, io/GridDescriptor.cc, file format >= 222) and every grid's
// data as OpenVDB 10 reads it: metadata, transform, tree topology and leaf buffers. OpenVDB trusts every
// size it reads (a string length, a metadata count, a compressed chunk's size) and allocates it before
// reading, so each is bounded here by the bytes that are really there: the file's size, and inside a
// grid the grid's end offset. Trees of the layouts below are walked exactly (the walk must end at the
// grid's block and end offsets); grids of other types (point grids) are listed but their trees are
// never handed to OpenVDB (uncheckedGrids()).
class StructureCheck {
 public:
  StructureCheck(const std::filesystem::path& file, uint64_t size) : file_(file), size_(size), limit_(size) {}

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
    // OpenVDB parses the UUID with boost's formatted operator>>, which skips whitespace anywhere in it:
    // a form feed inside shifts every later read by a byte (tests/fuzz: a 7 KB file then asked for a
    // 1.9 GB descriptor name). Only the canonical form (8-4-4-4-12 hex digits) reads as 36 bytes.
    for (int i = 0; i < 36; ++i) {
      const bool dash = i == 8 || i == 13 || i == 18 || i == 23;
      if (dash ? uuid[i] != '-' : !std::isxdigit(static_cast<unsigned char>(uuid[i])))
        corrupt("file UUID (not 8-4-4-4-12 hex digits)");
    }
    checkMetaMap(nullptr);
    if (!hasGridOffsets)
      fail("{}: OpenVDB file written as a stream (no grid offsets); nebel reads only files written with offsets",
           file_.string());
    int32_t gridCount = 0;
    read(&gridCount, 4);
    if (gridCount < 0 || uint64_t(gridCount) > size_) corrupt("grid count");
    for (int32_t g = 0; g < gridCount; ++g) {
      const std::string name = readString();
      std::string type = readString();
      const std::string parent = readString();  // instance parent (file version >= 216)
      int64_t gridPos = 0, blockPos = 0, endPos = 0;
      read(&gridPos, 8);
      read(&blockPos, 8);
      read(&endPos, 8);
      const int64_t here = int64_t(pos_);
      // Instances (a tree shared with an earlier grid) have no block offset: OpenVDB writes 0.
      if (gridPos < here || (parent.empty() && blockPos < gridPos) || endPos < std::max(gridPos, blockPos))
        corrupt(fmt::format("grid '{}' descriptor", sanitize(name)));
      if (uint64_t(endPos) > size_)
        fail("{}: truncated OpenVDB file: grid '{}' ends at byte {} but the file has {} bytes", file_.string(),
             sanitize(name), endPos, size_);
      checkGrid(name, type, parent, uint64_t(gridPos), uint64_t(blockPos), uint64_t(endPos));
      seek(uint64_t(endPos));
    }
  }

  // Whether the tree of the grid named `name` was walked (false: a layout this walk does not know, an
  // instance of such a grid, or a name no descriptor has; such trees are listed from their metadata
  // only, never read). OpenVDB lists grids by name, not in file order, and a descriptor's unique name
  // may carry a suffix after "\x1e": every descriptor of that name must have been walked.
  std::map<std::string, bool> treeChecked() const {
    std::map<std::string, bool> out;
    for (const auto& [unique, checked] : checkedByName_) {
      const std::string name = unique.substr(0, unique.find('\x1e'));
      auto [it, inserted] = out.emplace(name, checked);
      if (!inserted) it->second = it->second && checked;
    }
    return out;
  }
  size_t gridCount() const { return checked_.size(); }

 private:
  struct Layout {
    size_t valueSize = 0;     // bytes of a root/internal value (bool for bool and mask trees)
    size_t halfSize = 0;      // bytes of a value saved as half (0: not a real type)
    enum { Values, Bool, Mask } leaf = Values;
    std::vector<int> log2;    // internal node levels, top down, then the leaf
  };

  [[noreturn]] void notVdb() { fail("{}: not an OpenVDB file (no VDB magic number)", file_.string()); }
  [[noreturn]] void truncated() {
    if (!grid_.empty())
      fail("{}: corrupt OpenVDB file: grid '{}' runs past its end (byte {}) while reading {}", file_.string(),
           sanitize(grid_), limit_, what_);
    fail("{}: truncated OpenVDB file (ends inside the header at byte {})", file_.string(), size_);
  }
  [[noreturn]] void corrupt(const std::string& what) {
    if (!grid_.empty())
      fail("{}: corrupt OpenVDB file: grid '{}': bad {} at byte {}", file_.string(), sanitize(grid_), what, pos_);
    fail("{}: corrupt OpenVDB file (bad {})", file_.string(), what);
  }

  uint64_t left() const { return limit_ - pos_; }
  void read(void* p, uint64_t n) {
    if (n > left()) truncated();
    in_.read(static_cast<char*>(p), std::streamsize(n));
    if (uint64_t(in_.gcount()) != n) truncated();
    pos_ += n;
  }
  void skip(uint64_t n) {
    if (n > left()) truncated();
    in_.seekg(std::streamoff(n), std::ios::cur);
    pos_ += n;
  }
  void seek(uint64_t at) {
    in_.clear();
    in_.seekg(std::streamoff(at));
    pos_ = at;
  }
  template <class T>
  T get() {
    T v{};
    read(&v, sizeof(T));
    return v;
  }
  std::string readString() {
    const uint32_t len = get<uint32_t>();
    if (len > left()) truncated();
    std::string s(len, '\0');
    read(s.data(), len);
    return s;
  }
  void skipString() { skip(get<uint32_t>()); }

  // OpenVDB reads a bool as the byte in the file and loads it as a bool, which is undefined behaviour
  // unless the byte is 0 or 1 (tests/fuzz found a root tile whose active flag was 128): every byte that
  // it reads into a bool is checked here.
  static bool allBools(const unsigned char* p, uint64_t n) {
    for (uint64_t i = 0; i < n; ++i)
      if (p[i] > 1) return false;
    return true;
  }
  void checkBools(uint64_t n, const std::string& what) {
    const uint64_t at = pos_;
    bool_buf_.resize(size_t(n));
    read(bool_buf_.data(), n);
    if (!allBools(bool_buf_.data(), n)) {
      pos_ = at;  // the message names the first byte of the run
      corrupt(fmt::format("{} (a byte other than 0 or 1)", what));
    }
  }
  // The values of a bool or mask tree are bools; other trees' values are skipped.
  bool boolValues() const { return layout_.leaf != Layout::Values; }
  void skipValues(uint64_t bytes, const std::string& what) {
    if (boolValues()) checkBools(bytes, what);
    else skip(bytes);
  }

  // MetaMap::readMeta: each entry is read by its type's reader, which for fixed-size types reads the
  // type's size whatever the entry's byte count says, so those must agree. Reports the grid's
  // is_saved_as_half_float entry (the last one wins, as in OpenVDB).
  void checkMetaMap(int* halfFlag) {
    what_ = "metadata";
    const uint32_t count = get<uint32_t>();
    if (count > left()) corrupt("metadata count");
    for (uint32_t i = 0; i < count; ++i) {
      const std::string name = readString();
      const std::string type = readString();
      const uint32_t bytes = get<uint32_t>();
      if (bytes > left()) truncated();
      const uint64_t start = pos_;
      int boolValue = -1;  // a bool entry's value (checked to be 0 or 1)
      if (type == "__delayedload") {
        checkDelayedLoad(bytes);
      } else if (type != "string" && openvdb::Metadata::isRegisteredType(type)) {
        const uint32_t expected = openvdb::Metadata::createMetadata(type)->size();
        if (bytes != expected) corrupt(fmt::format("size {} of {} metadata '{}'", bytes, sanitize(type), sanitize(name)));
        if (type == "bool") {
          checkBools(1, fmt::format("bool metadata '{}'", sanitize(name)));
          boolValue = bool_buf_[0];
        }
      }
      if (halfFlag && name == openvdb::GridBase::META_SAVE_HALF_FLOAT) {
        if (boolValue < 0) corrupt("is_saved_as_half_float metadata");
        *halfFlag = boolValue;
      }
      seek(start);
      skip(bytes);
    }
  }

  // io::DelayedLoadMetadata::readValue: a leaf count and two optionally blosc-compressed arrays (one
  // byte and 8 bytes a leaf) whose sizes it allocates from the counts and the blosc headers.
  void checkDelayedLoad(uint32_t bytes) {
    if (bytes == 0) return;
    const uint64_t end = pos_ + bytes;
    const uint32_t count = get<uint32_t>();
    // A leaf takes at least 128 bytes of a file (its mask in the topology and again with its values).
    if (count > size_ / 128 + 1) corrupt("delayed-load metadata count");
    auto array = [&](uint32_t n, uint64_t elemBytes) {
      if (n == 0) {
        skip(count * elemBytes);
      } else {
        checkBloscHeader(n, count * elemBytes);
        skip(n - 16);
      }
    };
    array(get<uint32_t>(), 1);
    const uint32_t second = get<uint32_t>();
    if (second != std::numeric_limits<uint32_t>::max()) array(second, 8);
    if (pos_ > end) corrupt("delayed-load metadata size");
  }

  // A blosc buffer of `bytes` bytes that must decompress to `expected` bytes: blosc trusts its header.
  static constexpr uint32_t kBloscPad = 128;
  static uint32_t bloscBytes(const unsigned char* h) {
    return uint32_t(h[4]) | uint32_t(h[5]) << 8 | uint32_t(h[6]) << 16 | uint32_t(h[7]) << 24;
  }
  void checkBloscHeader(const unsigned char* h, uint64_t bytes, uint64_t expected) {
    if (bytes < 16) corrupt(fmt::format("blosc chunk of {} bytes (shorter than its header)", bytes));
    const uint32_t nbytes = uint32_t(h[4]) | uint32_t(h[5]) << 8 | uint32_t(h[6]) << 16 | uint32_t(h[7]) << 24;
    const uint32_t cbytes = uint32_t(h[12]) | uint32_t(h[13]) << 8 | uint32_t(h[14]) << 16 | uint32_t(h[15]) << 24;
    // OpenVDB pads buffers under 128 bytes to 128 before blosc compresses them (a blosc 1.5 bug).
    if (cbytes > bytes || (nbytes != expected && !(expected < kBloscPad && nbytes == kBloscPad)))
      corrupt(fmt::format("blosc chunk header ({} bytes claiming {} compressed, {} uncompressed; {} expected)", bytes,
                          cbytes, nbytes, expected));
  }
  void checkBloscHeader(uint64_t bytes, uint64_t expected) {
    unsigned char h[16] = {};
    if (bytes >= 16) read(h, 16);
    checkBloscHeader(h, bytes, expected);
  }

  static bool parseLayout(std::string type, Layout& out) {
    static const std::pair<const char*, std::pair<size_t, size_t>> kValues[] = {
        {"float", {4, 2}},  {"double", {8, 2}}, {"int32", {4, 0}},  {"int64", {8, 0}}, {"vec3i", {12, 0}},
        {"vec3s", {12, 6}}, {"vec3d", {24, 6}}, {"bool", {1, 0}},   {"mask", {1, 0}}};
    if (type.rfind("Tree_", 0) != 0) return false;
    type = type.substr(5);
    const size_t us = type.find('_');
    if (us == std::string::npos) return false;
    const std::string value = type.substr(0, us);
    bool known = false;
    for (const auto& [name, sizes] : kValues)
      if (value == name) {
        out.valueSize = sizes.first;
        out.halfSize = sizes.second;
        known = true;
      }
    if (!known) return false;
    out.leaf = value == "bool" ? Layout::Bool : value == "mask" ? Layout::Mask : Layout::Values;
    std::string dims = type.substr(us);
    while (!dims.empty()) {
      if (dims.size() < 2 || dims[0] != '_' || dims[1] < '1' || dims[1] > '9') return false;
      out.log2.push_back(dims[1] - '0');
      dims = dims.substr(2);
    }
    return out.log2.size() >= 2 && out.log2.size() <= 4;
  }

  void checkGrid(const std::string& name, std::string type, const std::string& parent, uint64_t gridPos,
                 uint64_t blockPos, uint64_t endPos) {
    grid_ = name.empty() ? std::string("(unnamed)") : name;
    seek(gridPos);
    limit_ = endPos;
    static const std::string kHalf = "_HalfFloat";
    bool half = false;
    if (type.size() > kHalf.size() && type.compare(type.size() - kHalf.size(), kHalf.size(), kHalf) == 0) {
      half = true;
      type.resize(type.size() - kHalf.size());
    }
    what_ = "the compression flags";
    compression_ = get<uint32_t>();
    int halfMeta = -1;
    checkMetaMap(&halfMeta);
    // The descriptor's half-float flag and the grid's metadata must agree (OpenVDB writes both).
    if (half ? halfMeta != 1 : halfMeta == 1) corrupt("half-float flag (type name and metadata disagree)");
    what_ = "the transform";
    checkMap(0);
    Layout layout;
    bool checked = true;
    if (!parent.empty()) {
      if (pos_ != endPos) corrupt(fmt::format("instance grid end (data ends at byte {}, the grid at {})", pos_, endPos));
      const auto p = checkedByName_.find(parent);
      checked = p != checkedByName_.end() && p->second;  // OpenVDB reads the parent's tree for it
    } else if (!parseLayout(type, layout)) {
      checked = false;
    } else {
      what_ = "the tree topology";
      layout_ = layout;
      half_ = half && layout.halfSize > 0;
      leafActive_.clear();
      (void)get<int32_t>();  // buffer count
      skipValues(layout.valueSize, "background");
      const uint32_t tiles = get<uint32_t>(), children = get<uint32_t>();
      if (uint64_t(tiles) * (13 + layout.valueSize) > left()) truncated();
      for (uint32_t t = 0; t < tiles; ++t) {  // origin, value, active flag (a bool in every tree)
        skip(12);
        skipValues(layout.valueSize, "root tile value");
        checkBools(1, "root tile active flag");
      }
      int childLog2 = 0;
      for (int l : layout.log2) childLog2 += l;
      std::array<int32_t, 3> prev{};
      for (uint32_t c = 0; c < children; ++c) {
        std::array<int32_t, 3> key;
        read(key.data(), 12);
        // OpenVDB keeps the root's children in a map by origin and reads their buffers in its order:
        // children must be aligned and strictly increasing, as OpenVDB writes them.
        for (int32_t k : key)
          if ((k & ((1 << childLog2) - 1)) != 0) corrupt("root child origin");
        if (c > 0 && !(prev < key)) corrupt("root child order");
        prev = key;
        topology(0);
      }
      if (pos_ != blockPos)
        corrupt(fmt::format("block offset (the topology ends at byte {}, the descriptor says {})", pos_, blockPos));
      what_ = "the leaf buffers";
      const uint64_t maskBytes = (uint64_t(1) << (3 * layout.log2.back())) / 8;
      std::vector<unsigned char> mask(maskBytes);
      for (uint32_t active : leafActive_) {
        read(mask.data(), maskBytes);
        if (layout.leaf == Layout::Values) {
          if (popcount(mask) != active) corrupt("leaf value mask (differs from the topology's)");
          values(uint64_t(1) << (3 * layout.log2.back()), active, maskBytes);
        } else {
          skip(12);  // origin
          if (layout.leaf == Layout::Bool) skip(maskBytes);
        }
      }
      if (pos_ != endPos) corrupt(fmt::format("end offset (the buffers end at byte {}, the descriptor says {})", pos_, endPos));
    }
    checked_.push_back(checked);
    auto [it, inserted] = checkedByName_.emplace(name, checked);
    if (!inserted) it->second = it->second && checked;
    limit_ = size_;
    grid_.clear();
  }

  // math::Transform::read and the map types' readers.
  void checkMap(int depth) {
    const std::string type = readString();
    if (type == "AffineMap" || type == "UnitaryMap") skip(128);
    else if (type == "ScaleMap" || type == "UniformScaleMap") skip(120);
    else if (type == "ScaleTranslateMap" || type == "UniformScaleTranslateMap") skip(144);
    else if (type == "TranslationMap") skip(24);
    else if (type == "NonlinearFrustumMap" && depth == 0) {
      skip(48 + 16);  // bbox, taper, depth
      checkMap(depth + 1);
    } else
      corrupt(fmt::format("transform map type '{}'", sanitize(type)));
  }

  static uint32_t popcount(const std::vector<unsigned char>& bytes) {
    uint32_t n = 0;
    for (unsigned char b : bytes) n += uint32_t(__builtin_popcount(b));
    return n;
  }

  // InternalNode::readTopology at `level` (children are internal nodes or leaves).
  void topology(size_t level) {
    const int log2 = layout_.log2[level];
    const uint64_t bits = uint64_t(1) << (3 * log2), maskBytes = bits / 8;
    std::vector<unsigned char> childMask(maskBytes), valueMask(maskBytes);
    read(childMask.data(), maskBytes);
    read(valueMask.data(), maskBytes);
    values(bits, popcount(valueMask), maskBytes);
    const bool leaves = level + 2 == layout_.log2.size();
    const uint64_t leafMaskBytes = (uint64_t(1) << (3 * layout_.log2.back())) / 8;
    std::vector<unsigned char> leafMask(leafMaskBytes);
    for (uint64_t i = 0; i < bits; ++i) {
      if (!(childMask[i / 8] & (1u << (i % 8)))) continue;
      if (leaves) {
        read(leafMask.data(), leafMaskBytes);
        leafActive_.push_back(popcount(leafMask));
      } else {
        topology(level + 1);
      }
    }
  }

  // io::readCompressedValues: a flag byte, inactive values, a selection mask, then the values (all,
  // or only the active ones with mask compression), plain or as one zip or blosc chunk.
  void values(uint64_t count, uint64_t active, uint64_t maskBytes) {
    int8_t meta = 0;
    read(&meta, 1);
    const size_t vs = layout_.valueSize;
    if (meta == 2 || meta == 4 || meta == 5) skipValues(meta == 5 ? 2 * vs : vs, "inactive value");
    if (meta == 3 || meta == 4 || meta == 5) skip(maskBytes);
    const uint64_t n = (compression_ & openvdb::io::COMPRESS_ACTIVE_MASK) && meta != 6 ? active : count;
    if (half_ && n == 0) return;  // HalfReader reads nothing for no values
    const uint64_t bytes = n * (half_ ? layout_.halfSize : vs);
    if (!(compression_ & (openvdb::io::COMPRESS_BLOSC | openvdb::io::COMPRESS_ZIP))) {
      skipValues(bytes, "node values");
      return;
    }
    const int64_t chunk = get<int64_t>();
    if (chunk <= 0) {
      if (chunk == std::numeric_limits<int64_t>::min() || uint64_t(-chunk) != bytes)
        corrupt(fmt::format("uncompressed chunk size {} ({} expected)", chunk, bytes));
      skipValues(bytes, "node values");
    } else {
      if (uint64_t(chunk) > left())
        corrupt(fmt::format("compressed chunk size {} ({} bytes left in the grid)", chunk, left()));
      // Decompressed here too: OpenVDB leaks the nodes it has read when a chunk fails to decompress
      // (found by tests/fuzz), so a chunk that reaches it must decompress to exactly its size.
      in_buf_.resize(size_t(chunk));
      read(in_buf_.data(), uint64_t(chunk));
      out_buf_.resize(size_t(std::max<uint64_t>(bytes, kBloscPad)));
      if (compression_ & openvdb::io::COMPRESS_BLOSC) {
        checkBloscHeader(in_buf_.data(), uint64_t(chunk), bytes);
        const uint32_t n = bloscBytes(in_buf_.data());  // bytes, or 128 for a padded small buffer
        if (blosc_decompress_ctx(in_buf_.data(), out_buf_.data(), n, 1) != int64_t(n))
          corrupt(fmt::format("blosc chunk (does not decompress to {} bytes)", n));
      } else {
        uLongf unzipped = uLongf(bytes);
        if (uncompress(out_buf_.data(), &unzipped, in_buf_.data(), uLong(chunk)) != Z_OK || unzipped != bytes)
          corrupt(fmt::format("zip chunk (does not decompress to {} bytes)", bytes));
      }
      if (boolValues() && !allBools(out_buf_.data(), bytes)) corrupt("node values (a byte other than 0 or 1)");
    }
  }

  std::filesystem::path file_;
  uint64_t size_;
  uint64_t limit_;  // the file's size, or while walking a grid its end offset
  uint64_t pos_ = 0;
  std::ifstream in_;
  std::string grid_, what_;
  uint32_t compression_ = 0;
  Layout layout_;
  bool half_ = false;
  std::vector<uint32_t> leafActive_;  // active voxels per leaf, in file order
  std::vector<unsigned char> in_buf_, out_buf_;  // one compressed chunk and its decompressed bytes
  std::vector<unsigned char> bool_buf_;          // bytes read as bools
  std::vector<bool> checked_;
  std::map<std::string, bool> checkedByName_;
};

struct OpenFile {
  std::unique_ptr<openvdb::io::File> file;
  openvdb::GridPtrVecPtr grids;  // metadata and transforms only
  std::map<std::string, bool> treeChecked;  // by grid name: its tree may be read (StructureCheck walked it)
  bool mayRead(const std::string& grid) const {
    const auto it = treeChecked.find(grid);
    return it != treeChecked.end() && it->second;
  }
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
  initOpenVdb();  // the walk asks OpenVDB's metadata registry
  StructureCheck check(path, size);
  check.run();
  OpenFile out;
  out.treeChecked = check.treeChecked();
  try {
    out.file = std::make_unique<openvdb::io::File>(name);
    out.file->open(/*delayLoad=*/false);
    out.grids = out.file->readAllGridMetadata();
  } catch (const std::exception& e) {
    fail("{}: cannot read OpenVDB file: {}", name, sanitize(e.what()));
  }
  if (!out.grids || out.grids->empty()) fail("{}: OpenVDB file holds no grids (truncated?)", name);
  if (out.grids->size() != check.gridCount())
    fail("{}: corrupt OpenVDB file ({} grids listed, {} found)", name, check.gridCount(), out.grids->size());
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
  for (size_t i = 0; i < f.grids->size(); ++i) {
    const openvdb::GridBase::Ptr& meta = (*f.grids)[i];
    GridSummary s;
    bool repeated = false;  // OpenVDB reads grids by name, so a second grid of a name would show the first
    for (size_t j = 0; j < i; ++j) repeated = repeated || (*f.grids)[j]->getName() == meta->getName();
    if (!f.mayRead(meta->getName()) || repeated) {
      // A tree layout the structure check does not walk (point grids), or a repeated name: the
      // statistics OpenVDB wrote.
      s.name = repeated ? meta->getName() + " (a second grid of this name: from its metadata; render refuses the name)"
                        : meta->getName();
      s.valueType = meta->valueType();
      s.gridClass = openvdb::GridBase::gridClassToString(meta->getGridClass());
      if (auto n = meta->getMetadata<openvdb::Int64Metadata>(openvdb::GridBase::META_FILE_VOXEL_COUNT))
        s.activeVoxels = uint64_t(std::max<int64_t>(0, n->value()));
      auto lo = meta->getMetadata<openvdb::Vec3IMetadata>(openvdb::GridBase::META_FILE_BBOX_MIN);
      auto hi = meta->getMetadata<openvdb::Vec3IMetadata>(openvdb::GridBase::META_FILE_BBOX_MAX);
      if (s.activeVoxels > 0 && lo && hi) {
        s.indexMin = glm::ivec3(lo->value().x(), lo->value().y(), lo->value().z());
        s.indexMax = glm::ivec3(hi->value().x(), hi->value().y(), hi->value().z());
      }
      const openvdb::Vec3d vs = meta->voxelSize();
      s.voxelSize = glm::dvec3(vs.x(), vs.y(), vs.z());
      s.transformType = meta->transform().mapType();
      out.push_back(std::move(s));
      continue;
    }
    const openvdb::GridBase::Ptr grid = readGrid(f, file, meta->getName());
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

void checkVoxelMap(const glm::dmat4& fileFromIndex, const glm::dmat4& worldFromFile, const std::string& what) {
  auto check = [&](const glm::dmat4& m, double lo, double hi, const char* space) {
    bool finite = true;
    for (int c = 0; c < 4; ++c)
      for (int r = 0; r < 3; ++r) finite = finite && std::isfinite(m[c][r]);
    const glm::dvec3 sv = finite ? scaleFactors(m) : glm::dvec3(0.0);
    if (!finite || !(sv.x >= lo && sv.z <= hi) || sv.z > 1e6 * sv.x)
      fail("{}: a voxel spans {:.3g}..{:.3g} {}; it must span [{:g}, {:g}] on every axis, the longest at most 1e6 times "
           "the shortest",
           what, sv.x, sv.z, space, lo, hi);
  };
  check(fileFromIndex, 1e-6, 1e6, "file units (the grid's voxel size)");
  check(worldFromFile * fileFromIndex, 1e-6, 1e9, "metres in the world (voxel size x volumes.N.transform)");
}

LatticeMesh loadVolumeMesh(const VolumeDesc& desc) {
  const std::string name = desc.file.string();
  OpenFile f = openVdb(desc.file);
  openvdb::GridBase::Ptr meta;
  bool checked = false;
  std::vector<size_t> named;  // OpenVDB reads the first grid of a name: two are ambiguous, an error
  for (size_t i = 0; i < f.grids->size(); ++i)
    if ((*f.grids)[i]->getName() == desc.grid) {
      named.push_back(i + 1);
      if (meta) continue;
      meta = (*f.grids)[i];
      checked = f.mayRead(meta->getName());
    }
  if (named.size() > 1)
    fail("{}: {} grids are named '{}' (grids {} of {}); the file must name the grid to render uniquely", name,
         named.size(), sanitize(desc.grid), fmt::join(named, ", "), f.grids->size());
  if (!meta) {
    std::string list;
    for (const openvdb::GridBase::Ptr& g : *f.grids)
      list += fmt::format("{}{} ({})", list.empty() ? "" : ", ", sanitize(g->getName()), g->valueType());
    fail("{}: no grid named '{}'; grids are: {}", name, desc.grid, list);
  }
  const std::string what = fmt::format("{}: grid '{}'", name, desc.grid);
  if (!meta->isType<openvdb::FloatGrid>() && !meta->isType<openvdb::DoubleGrid>())
    fail("{} holds {} values; only scalar float or double grids can be rendered", what, meta->valueType());
  // Frustum transforms and voxels out of range are rejected before reading voxels.
  checkVoxelMap(worldFromIndexOf(meta->transform(), what), desc.worldFromFile, what);
  if (!checked) fail("{}: tree of type {} cannot be checked before reading", what, meta->type());
  const openvdb::GridBase::Ptr grid = readGrid(f, desc.file, desc.grid);
  if (auto fg = openvdb::gridPtrCast<openvdb::FloatGrid>(grid))
    return detail::consumeGrid(*fg, desc.densityScale, desc.worldFromFile, what);
  if (auto dg = openvdb::gridPtrCast<openvdb::DoubleGrid>(grid))
    return detail::consumeGrid(*dg, desc.densityScale, desc.worldFromFile, what);
  fail("{} holds {} values; only scalar float or double grids can be rendered", what, grid->valueType());
}

}  // namespace nebel
