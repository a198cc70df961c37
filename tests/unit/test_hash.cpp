// Recipe and input hashes: XXH3-128 against xxHash's published sanity vector, and a file hashed in
// 4 MiB reads against the same bytes hashed at once (a chunk boundary that dropped or repeated a
// byte would change the digest).
#include <gtest/gtest.h>

#include <fstream>
#include <random>
#include <string>

#include "kiln/core/hash.h"
#include "support/test_support.h"

TEST(Hash, Xxh3_128OfTheEmptyInputIsThePublishedValue) {
  // xxHash's tests/sanity_test_vectors.h: XXH3_128bits(len 0, seed 0) = {low 0x6001C324468D497F,
  // high 0x99AA06D3014798D8}; kiln writes the high half first.
  EXPECT_EQ(kiln::hash_hex(""), "99aa06d3014798d86001c324468d497f");
}

TEST(Hash, AFileReadInChunksHashesAsItsBytesDoAtOnce) {
  const auto dir = kiln::test::fresh_dir("hash");
  std::mt19937 rng(7);
  std::string bytes(std::size_t(9) << 20 | 12345, '\0');  // over two 4 MiB reads and a ragged tail
  for (auto& c : bytes) c = static_cast<char>(rng());
  std::ofstream(dir / "f.bin", std::ios::binary) << bytes;
  EXPECT_EQ(kiln::hash_file((dir / "f.bin").string()), kiln::hash_hex(bytes));
  bytes[std::size_t(4) << 20] ^= 1;  // one bit at a chunk boundary
  EXPECT_NE(kiln::hash_file((dir / "f.bin").string()), kiln::hash_hex(bytes));
  EXPECT_EQ(kiln::hash_hex("abc").size(), 32u);
}
