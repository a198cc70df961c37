#pragma once
// Content hashes for recipes and input files: XXH3-128 (xxHash), written as 32 hex digits. It
// runs at memory bandwidth, and at 128 bits two different recipes never meet by chance. Not
// cryptographic: it identifies a recipe, it does not defend against a forger.
#include <cstddef>
#include <memory>
#include <string>
#include <string_view>

namespace kiln {

// The name recipes give the hash, beside each input file's digest.
inline constexpr std::string_view kHashName = "xxh3-128";

class Hasher {
 public:
  Hasher();
  ~Hasher();
  Hasher(const Hasher&) = delete;
  Hasher& operator=(const Hasher&) = delete;

  void update(const void* data, std::size_t bytes);
  void update(std::string_view s) { update(s.data(), s.size()); }
  std::string hex() const;  // of everything so far; 32 lower-case hex digits

 private:
  struct State;
  std::unique_ptr<State> state_;
};

std::string hash_hex(std::string_view s);

// The hash of a file's content (exit 2 if it cannot be read).
std::string hash_file(const std::string& path);

}  // namespace kiln
