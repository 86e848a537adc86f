#pragma once
// CRC-32 (IEEE 802.3, reflected, the one of zlib.crc32 and of PNG), for shard and model integrity.
// It guards against truncated or half-copied files, not against tampering.

#include <cstddef>
#include <cstdint>

namespace stride::lmtr {

// Continue a running CRC: crc32(b, n2, crc32(a, n1)) == crc32(a ++ b).
std::uint32_t crc32(const void* data, std::size_t size, std::uint32_t previous = 0);

}  // namespace stride::lmtr
