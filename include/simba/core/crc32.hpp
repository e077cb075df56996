// CRC-32 (ISO-HDLC: polynomial 0x04C11DB7 reflected, initial value and final xor 0xFFFFFFFF), the
// checksum of zlib, gzip and PNG. Checkpoints use it to detect corrupted files.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>

namespace simba {

namespace detail {

// kCrc32Tables[k][b] is the CRC of byte b followed by k zero bytes, so eight input bytes can be
// folded in with eight independent table look-ups (slicing-by-8) instead of eight dependent ones.
using Crc32Tables = std::array<std::array<std::uint32_t, 256>, 8>;

constexpr Crc32Tables make_crc32_tables() {
  Crc32Tables t{};
  for (std::uint32_t b = 0; b < 256; ++b) {
    std::uint32_t c = b;
    for (int bit = 0; bit < 8; ++bit) c = (c & 1u) ? (c >> 1) ^ 0xEDB88320u : c >> 1;
    t[0][b] = c;
  }
  for (std::size_t k = 1; k < 8; ++k)
    for (std::size_t b = 0; b < 256; ++b) t[k][b] = (t[k - 1][b] >> 8) ^ t[0][t[k - 1][b] & 0xFFu];
  return t;
}

inline constexpr Crc32Tables kCrc32Tables = make_crc32_tables();

}  // namespace detail

// CRC-32 of `size` bytes at `data`. `previous` is the CRC of the bytes before them, so a checksum
// can be computed in pieces: crc32(b, nb, crc32(a, na)) == crc32 of a followed by b.
inline std::uint32_t crc32(const void* data, std::size_t size, std::uint32_t previous = 0) {
  const auto& t = detail::kCrc32Tables;
  const auto* p = static_cast<const unsigned char*>(data);
  std::uint32_t c = ~previous;
  for (; size >= 8; size -= 8, p += 8) {
    // Bytes are combined explicitly, so the result does not depend on the host's byte order.
    const std::uint32_t lo = c ^ (std::uint32_t{p[0]} | std::uint32_t{p[1]} << 8 |
                                  std::uint32_t{p[2]} << 16 | std::uint32_t{p[3]} << 24);
    c = t[7][lo & 0xFFu] ^ t[6][(lo >> 8) & 0xFFu] ^ t[5][(lo >> 16) & 0xFFu] ^ t[4][lo >> 24] ^
        t[3][p[4]] ^ t[2][p[5]] ^ t[1][p[6]] ^ t[0][p[7]];
  }
  for (; size > 0; --size, ++p) c = (c >> 8) ^ t[0][(c ^ *p) & 0xFFu];
  return ~c;
}

}  // namespace simba
