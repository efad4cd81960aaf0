// A content hash that names a file's bytes: the same bytes give the same
// name in every run and on every machine (std::hash promises neither).  The
// studio names a model by it, so keys placed on a model are still known as
// its keys after a restart, and as another model's when the bytes differ.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>

namespace posemap {

// 16 hex digits: FNV-1a, 64 bits.  Not for security (a model file is the
// user's own), only to tell files apart.
inline std::string content_hash(std::string_view bytes) {
  std::uint64_t h = 14695981039346656037ull;
  for (unsigned char c : bytes) {
    h ^= c;
    h *= 1099511628211ull;
  }
  static constexpr char kHex[] = "0123456789abcdef";
  std::string out(16, '0');
  for (int i = 15; i >= 0; --i, h >>= 4) out[static_cast<std::size_t>(i)] = kHex[h & 15];
  return out;
}

}  // namespace posemap
