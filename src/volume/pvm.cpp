// PVM reading (format in pvm.h) and libMini's DDS decoding.
//
// DDS, as libMini's ddsbase.cpp (DDS_decode, DDS_readbits, DDS_deinterleave) defines it:
//   - the bit stream is read MSB first from big-endian 32-bit words (equivalently: byte by byte, most
//     significant bit first); reading past the end yields zero bits;
//   - header: skip - 1 (2 bits, 1..4 = bytes interleaved), strip - 1 (16 bits, 1..65536 = row length);
//   - then runs: a 7-bit count (0 ends the stream), a 3-bit width code c (width = c ? c + 1 : 0), and
//     count values of `width` bits; each value v gives delta = v - 2^width / 2, and byte i is
//       b[i] = (b[i-1] + delta)                               if strip == 1 or i <= strip
//       b[i] = (b[i-1] + b[i-strip] - b[i-strip-1] + delta)   otherwise            (mod 256, b[-1] = 0)
//   - finally the bytes are re-interleaved with stride `skip`: the stream holds every skip-th byte
//     starting at 0, then every skip-th starting at 1, ...; "DDS v3d" does that over the whole
//     buffer, "DDS v3e" in blocks of skip x 2^24 bytes (the last one shorter).
#include "volume/pvm.h"

#include "core/error.h"

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>

namespace nebel {
namespace {

constexpr char kDdsV3d[] = "DDS v3d\n";
constexpr char kDdsV3e[] = "DDS v3e\n";
constexpr uint32_t kDdsInterleave = uint32_t(1) << 24;
constexpr uint64_t kMaxFileBytes = (uint64_t(1) << 33);  // 2^31 voxels x 2 bytes + header, generously

bool startsWith(const std::vector<uint8_t>& bytes, const char* magic) {
  const size_t n = std::strlen(magic);
  return bytes.size() >= n && std::memcmp(bytes.data(), magic, n) == 0;
}

std::vector<uint8_t> readWholeFile(const std::filesystem::path& file) {
  const std::string name = file.string();
  std::error_code ec;
  const auto status = std::filesystem::status(file, ec);
  if (ec || !std::filesystem::exists(status)) fail("{}: cannot open: no such file", name);
  if (std::filesystem::is_directory(status)) fail("{}: cannot open: is a directory", name);
  std::ifstream in(file, std::ios::binary);
  if (!in) fail("{}: cannot open: {}", name, std::strerror(errno));
  in.seekg(0, std::ios::end);
  const std::streamoff size = in.tellg();
  if (size < 0) fail("{}: cannot read", name);
  if (uint64_t(size) > kMaxFileBytes) fail("{}: file too large for a PVM volume ({} bytes)", name, int64_t(size));
  in.seekg(0, std::ios::beg);
  std::vector<uint8_t> bytes(static_cast<size_t>(size));
  if (size > 0 && !in.read(reinterpret_cast<char*>(bytes.data()), size)) fail("{}: read error", name);
  return bytes;
}

// Minimal bit reader: MSB first, zeros past the end.
class BitReader {
 public:
  BitReader(const uint8_t* data, size_t size) : data_(data), size_(size) {}
  uint32_t read(unsigned bits) {
    if (bits == 0) return 0;
    while (count_ <= 56) {
      const uint64_t byte = pos_ < size_ ? data_[pos_] : 0;
      ++pos_;
      buffer_ |= byte << (56 - count_);
      count_ += 8;
    }
    const uint32_t v = uint32_t(buffer_ >> (64 - bits));
    buffer_ <<= bits;
    count_ -= int(bits);
    return v;
  }

 private:
  const uint8_t* data_;
  size_t size_;
  size_t pos_ = 0;
  uint64_t buffer_ = 0;
  int count_ = 0;
};

// The stream order (all bytes of phase 0, then phase 1, ...) back to memory order, for one chunk.
void reinterleave(const uint8_t* src, uint8_t* dst, size_t len, size_t skip) {
  size_t p = 0;
  for (size_t i = 0; i < skip; ++i)
    for (size_t j = i; j < len; j += skip) dst[j] = src[p++];
}

// Header line reader over the bytes.
class HeaderReader {
 public:
  HeaderReader(const std::vector<uint8_t>& bytes, const std::string& name) : b_(bytes), name_(name) {}

  // Next line that is not a '#' comment, without the '\n'. `what` names the expected line.
  std::string line(const char* what) {
    for (;;) {
      if (pos_ >= b_.size()) fail("{}: bad PVM header: missing {} line (file ends)", name_, what);
      const size_t start = pos_;
      size_t end = start;
      while (end < b_.size() && b_[end] != '\n') {
        if (end - start > 1024) fail("{}: bad PVM header: {} line too long", name_, what);
        ++end;
      }
      if (end >= b_.size()) fail("{}: bad PVM header: {} line not terminated (file ends)", name_, what);
      pos_ = end + 1;
      std::string s(reinterpret_cast<const char*>(b_.data() + start), end - start);
      if (!s.empty() && s.back() == '\r') s.pop_back();
      if (!s.empty() && s[0] == '#') continue;
      return s;
    }
  }
  size_t pos() const { return pos_; }

 private:
  const std::vector<uint8_t>& b_;
  const std::string& name_;
  size_t pos_ = 0;
};

std::vector<std::string> tokens(const std::string& s) {
  std::vector<std::string> out;
  size_t i = 0;
  while (i < s.size()) {
    while (i < s.size() && (s[i] == ' ' || s[i] == '\t')) ++i;
    size_t j = i;
    while (j < s.size() && s[j] != ' ' && s[j] != '\t') ++j;
    if (j > i) out.push_back(s.substr(i, j - i));
    i = j;
  }
  return out;
}

// Printable form of a header line for messages.
std::string show(const std::string& s) {
  std::string out;
  for (char c : s) {
    out.push_back((unsigned char)c >= 32 && (unsigned char)c < 127 ? c : '?');
    if (out.size() >= 60) {
      out += "...";
      break;
    }
  }
  return out;
}

bool parseInt(const std::string& t, int64_t& v) {
  const char* first = t.data();
  const char* last = t.data() + t.size();
  auto [p, ec] = std::from_chars(first, last, v);
  return ec == std::errc() && p == last;
}

bool parseDouble(const std::string& t, double& v) {
  const char* first = t.data();
  const char* last = t.data() + t.size();
  auto [p, ec] = std::from_chars(first, last, v);
  return ec == std::errc() && p == last;
}

}  // namespace

std::vector<uint8_t> decodeDds(const std::vector<uint8_t>& chunk, uint32_t interleaveBlock, const std::string& name,
                               uint64_t maxBytes) {
  BitReader bits(chunk.data(), chunk.size());
  const size_t skip = bits.read(2) + 1;
  const size_t strip = bits.read(16) + 1;
  std::vector<uint8_t> out;
  out.reserve(std::min<size_t>(chunk.size() * 4, size_t(1) << 26));
  int act = 0;
  for (;;) {
    const uint32_t run = bits.read(7);
    if (run == 0) break;
    const uint32_t code = bits.read(3);
    const unsigned width = code >= 1 ? code + 1 : 0;
    const int half = (1 << width) / 2;
    if (out.size() + run > maxBytes)
      fail("{}: corrupt DDS stream: decodes to more than {} bytes", name, maxBytes);
    for (uint32_t r = 0; r < run; ++r) {
      const size_t i = out.size();
      int delta = int(bits.read(width)) - half;
      if (strip == 1 || i <= strip) act += delta;
      else act += int(out[i - strip]) - int(out[i - strip - 1]) + delta;
      act &= 255;
      out.push_back(uint8_t(act));
    }
  }
  if (out.empty()) fail("{}: corrupt DDS stream: decodes to nothing", name);
  if (skip > 1) {
    std::vector<uint8_t> tmp(out.size());
    const size_t bytes = out.size();
    if (interleaveBlock == 0) {
      reinterleave(out.data(), tmp.data(), bytes, skip);
    } else {
      const size_t chunkLen = skip * size_t(interleaveBlock);
      for (size_t k = 0; k < bytes; k += chunkLen)
        reinterleave(out.data() + k, tmp.data() + k, std::min(chunkLen, bytes - k), skip);
    }
    out.swap(tmp);
  }
  return out;
}

DenseVolume parsePvm(const std::vector<uint8_t>& bytes, const std::string& name) {
  DenseVolume vol;
  if (startsWith(bytes, "PVM\n")) vol.version = 1;
  else if (startsWith(bytes, "PVM2\n")) vol.version = 2;
  else if (startsWith(bytes, "PVM3\n")) vol.version = 3;
  else if (bytes.empty()) fail("{}: not a PVM file (empty)", name);
  else fail("{}: not a PVM file (no 'PVM', 'PVM2' or 'PVM3' header line)", name);

  HeaderReader hdr(bytes, name);
  hdr.line("magic");

  const std::string dimLine = hdr.line("dimensions");
  const auto dt = tokens(dimLine);
  int64_t d[3] = {0, 0, 0};
  if (dt.size() != 3 || !parseInt(dt[0], d[0]) || !parseInt(dt[1], d[1]) || !parseInt(dt[2], d[2]))
    fail("{}: bad PVM header: expected 'W H D', got '{}'", name, show(dimLine));
  for (int a = 0; a < 3; ++a) {
    if (d[a] <= 0) fail("{}: bad PVM dimensions {} x {} x {}: every size must be at least 1", name, d[0], d[1], d[2]);
    if (uint64_t(d[a]) > kPvmMaxVoxels)
      fail("{}: bad PVM dimensions {} x {} x {}: more than 2^31 voxels", name, d[0], d[1], d[2]);
  }
  // Stepwise so nothing overflows: each factor is <= 2^31.
  const uint64_t xy = uint64_t(d[0]) * uint64_t(d[1]);
  if (xy > kPvmMaxVoxels || xy * uint64_t(d[2]) > kPvmMaxVoxels || d[0] > std::numeric_limits<int>::max() ||
      d[1] > std::numeric_limits<int>::max() || d[2] > std::numeric_limits<int>::max())
    fail("{}: bad PVM dimensions {} x {} x {}: more than 2^31 voxels", name, d[0], d[1], d[2]);
  vol.dims = glm::ivec3(int(d[0]), int(d[1]), int(d[2]));

  if (vol.version >= 2) {
    const std::string scaleLine = hdr.line("voxel scale");
    const auto st = tokens(scaleLine);
    double s[3] = {0, 0, 0};
    if (st.size() != 3 || !parseDouble(st[0], s[0]) || !parseDouble(st[1], s[1]) || !parseDouble(st[2], s[2]))
      fail("{}: bad PVM header: expected voxel scales 'sx sy sz', got '{}'", name, show(scaleLine));
    // The range every volume's voxel must lie in (checkVoxelMap, vdb_volume.h): beyond it the
    // reference's matrices turn singular and the GPU's floats overflow.
    for (int a = 0; a < 3; ++a)
      if (!(s[a] >= 1e-6 && s[a] <= 1e6))
        fail("{}: bad PVM voxel scales {} {} {}: each must be > 0 and in [1e-6, 1e6]", name, s[0], s[1], s[2]);
    vol.scale = glm::dvec3(s[0], s[1], s[2]);
  }

  const std::string compLine = hdr.line("components");
  const auto ct = tokens(compLine);
  int64_t comp = 0;
  if (ct.size() != 1 || !parseInt(ct[0], comp))
    fail("{}: bad PVM header: expected the number of components, got '{}'", name, show(compLine));
  if (comp == 3 || comp == 4)
    fail("{}: PVM with {} components ({}) is not supported: only scalar volumes, 1 (8-bit) or 2 (16-bit)", name, comp,
         comp == 3 ? "RGB" : "RGBA");
  if (comp != 1 && comp != 2)
    fail("{}: bad PVM components {}: expected 1 (8-bit) or 2 (16-bit big-endian)", name, comp);
  vol.bytesPerVoxel = int(comp);

  const uint64_t voxels = vol.voxelCount();
  const uint64_t need = voxels * uint64_t(comp);
  const size_t start = hdr.pos();
  const uint64_t have = bytes.size() - start;
  if (have < need)
    fail("{}: PVM data cut short: {} x {} x {} x {} bytes = {} bytes needed, {} present", name, d[0], d[1], d[2], comp,
         need, have);

  size_t end = start + size_t(need);
  if (vol.version == 3) {
    std::string* strings[4] = {&vol.description, &vol.courtesy, &vol.parameter, &vol.comment};
    static const char* names[4] = {"description", "courtesy", "parameter", "comment"};
    for (int i = 0; i < 4; ++i) {
      const auto nul = std::find(bytes.begin() + std::ptrdiff_t(end), bytes.end(), uint8_t(0));
      if (nul == bytes.end())
        fail("{}: PVM3 {} string after the data is missing or not NUL-terminated", name, names[i]);
      strings[i]->assign(bytes.begin() + std::ptrdiff_t(end), nul);
      end = size_t(nul - bytes.begin()) + 1;
    }
  }
  if (end != bytes.size())
    fail("{}: {} unexpected bytes after the PVM {}", name, bytes.size() - end,
         vol.version == 3 ? "strings" : "data");

  vol.raw.resize(size_t(voxels));
  const uint8_t* p = bytes.data() + start;
  if (comp == 1) {
    for (size_t i = 0; i < vol.raw.size(); ++i) vol.raw[i] = p[i];
  } else {
    for (size_t i = 0; i < vol.raw.size(); ++i) vol.raw[i] = uint16_t((uint16_t(p[2 * i]) << 8) | p[2 * i + 1]);
  }
  return vol;
}

DenseVolume readPvm(const std::filesystem::path& file) {
  const std::string name = file.string();
  std::vector<uint8_t> bytes = readWholeFile(file);
  if (startsWith(bytes, kDdsV3d) || startsWith(bytes, kDdsV3e)) {
    const uint32_t block = startsWith(bytes, kDdsV3e) ? kDdsInterleave : 0;
    const std::vector<uint8_t> chunk(bytes.begin() + 8, bytes.end());
    bytes.clear();
    bytes.shrink_to_fit();
    std::vector<uint8_t> decoded = decodeDds(chunk, block, name, kMaxFileBytes);
    if (!startsWith(decoded, "PVM"))
      fail("{}: DDS-compressed file does not hold a PVM volume", name);
    DenseVolume vol = parsePvm(decoded, name);
    vol.ddsCompressed = true;
    return vol;
  }
  return parsePvm(bytes, name);
}

}  // namespace nebel
