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

// SHA-256 (OpenSSL), as 64 hex digits: the names of a shared cache's files, which Bazel's remote
// caches (and their servers) use; slower than XXH3, so recipes keep XXH3.
class Sha256 {
 public:
  Sha256();
  ~Sha256();
  Sha256(const Sha256&) = delete;
  Sha256& operator=(const Sha256&) = delete;

  void update(const void* data, std::size_t bytes);
  void update(std::string_view s) { update(s.data(), s.size()); }
  std::string hex();  // of everything so far; ends the hash

 private:
  struct State;
  std::unique_ptr<State> state_;
};

std::string sha256_hex(std::string_view s);

// The hash of a file's content (exit 2 if it cannot be read).
std::string hash_file(const std::string& path);

}  // namespace kiln
