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

// FIPS 180-2's examples (appendix B): the names of a shared cache's files must be SHA-256's.
TEST(Hash, Sha256OfThePublishedExamples) {
  EXPECT_EQ(kiln::sha256_hex(""), "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
  EXPECT_EQ(kiln::sha256_hex("abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  EXPECT_EQ(kiln::sha256_hex("abcdbcdecdefdefgefghfghighijhijkijkljklmklmnlmnomnopnopq"),
            "248d6a61d20638b8e5c026930c3e6039a33ce45964ff2167f6ecedd419db06c1");
  kiln::Sha256 million;  // a million 'a's, fed in pieces
  const std::string chunk(1000, 'a');
  for (int i = 0; i < 1000; ++i) million.update(chunk);
  EXPECT_EQ(million.hex(), "cdc76e5c9914fb9281a1c7e284d73e67f1809a48a497200e046d39ccc7112cd0");
}
