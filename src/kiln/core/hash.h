#pragma once
// Content hashes for recipes and input files: 64-bit FNV-1a, written as 16 hex digits.
// Not cryptographic; it identifies a recipe, it does not defend against a forger.
#include <cstdint>
#include <string>
#include <string_view>

namespace kiln {

class Fnv1a64 {
 public:
  void update(const void* data, std::size_t bytes);
  void update(std::string_view s) { update(s.data(), s.size()); }
  std::uint64_t value() const { return state_; }
  std::string hex() const;

 private:
  std::uint64_t state_ = 0xcbf29ce484222325ull;
};

std::string hash_hex(std::string_view s);

// The hash of a file's content (exit 2 if it cannot be read).
std::string hash_file(const std::string& path);

}  // namespace kiln
