// Bytes of crafted PNG files for tests: the chunk CRC (CRC-32, ISO 3309 / PNG spec 5.5, the
// reflected polynomial 0xedb88320, bit by bit) and big-endian 32-bit fields.
#pragma once

#include <cstdint>
#include <string>

namespace nebel::test {

inline uint32_t crc32(const std::string& bytes) {
  uint32_t crc = 0xffffffffu;
  for (unsigned char byte : bytes) {
    crc ^= byte;
    for (int k = 0; k < 8; ++k) crc = (crc >> 1) ^ (0xedb88320u & (0u - (crc & 1u)));
  }
  return ~crc;
}

inline std::string bigEndian32(uint32_t v) { return {char(v >> 24), char(v >> 16), char(v >> 8), char(v)}; }

}  // namespace nebel::test
