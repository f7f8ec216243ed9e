// 64-bit FNV-1a of a text, as 16 lower-case hex digits: the job hash of a run folder and the
// plant hash of a gain file. Not cryptographic: it identifies content, it does not protect it.
// Thread safety: pure function.
#pragma once

#include <cstdint>
#include <cstdio>
#include <string>
#include <string_view>

namespace common {

inline std::string fnv1a64_hex(std::string_view text) {
  std::uint64_t h = 14695981039346656037ull;  // FNV-1a 64 offset basis
  for (unsigned char c : text) {
    h ^= c;
    h *= 1099511628211ull;  // FNV prime
  }
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(h));
  return buf;
}

}  // namespace common
