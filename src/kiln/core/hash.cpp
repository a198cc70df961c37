#include "kiln/core/hash.h"

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <vector>

#include "kiln/core/error.h"

namespace kiln {

void Fnv1a64::update(const void* data, std::size_t bytes) {
  const auto* p = static_cast<const unsigned char*>(data);
  for (std::size_t i = 0; i < bytes; ++i) {
    state_ ^= p[i];
    state_ *= 0x100000001b3ull;
  }
}

std::string Fnv1a64::hex() const {
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(state_));
  return buf;
}

std::string hash_hex(std::string_view s) {
  Fnv1a64 h;
  h.update(s);
  return h.hex();
}

std::string hash_file(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) {
    std::error_code ec;
    throw Error(ExitCode::IoError,
                "cannot read " + path +
                    (std::filesystem::exists(path, ec) ? ": permission denied or not a file" : ": no such file"));
  }
  Fnv1a64 h;
  std::vector<char> chunk(1 << 20);
  while (f) {
    f.read(chunk.data(), static_cast<std::streamsize>(chunk.size()));
    h.update(chunk.data(), static_cast<std::size_t>(f.gcount()));
  }
  return h.hex();
}

}  // namespace kiln
