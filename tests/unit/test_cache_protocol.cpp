// The remote cache's formats, against the protocols' own descriptions: protobuf's wire format (an
// ActionResult of files, byte by byte, with the varint example of the protobuf documentation: 300
// is AC 02), URLs as RFC 3986 and Bazel's docs write them, and sizes.
#include <gtest/gtest.h>

#include "kiln/cache/http.h"
#include "kiln/cache/remote.h"
#include "kiln/core/error.h"
#include "kiln/core/text.h"

namespace {

using kiln::cache::Digest;

const std::string kEmptySha = "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855";  // SHA-256 of ""

TEST(ActionResult, IsWrittenByteForByteAsTheWireFormatSays) {
  // ActionResult{output_files: [OutputFile{path: "0.exr", digest: Digest{hash, size_bytes: 300}}]}
  const std::string digest = std::string("\x0a\x40", 2) + kEmptySha + "\x10\xac\x02";  // 1: hash (64 bytes), 2: 300
  const std::string output_file = std::string("\x0a\x05", 2) + "0.exr" + "\x12" + char(digest.size()) + digest;
  const std::string expected = "\x12" + std::string(1, char(output_file.size())) + output_file;
  EXPECT_EQ(kiln::cache::encode_action_result({{kEmptySha, 300}}, {"0.exr"}), expected);
}

TEST(ActionResult, ReadsBackInOrderAndSkipsFieldsItDoesNotUse) {
  const std::string other(64, 'a');
  std::string m = kiln::cache::encode_action_result({{kEmptySha, 300}, {other, 1ull << 40}}, {"0.exr", "1.png"});
  m += std::string("\x20\x07", 2);                    // exit_code = 7 (field 4, a varint): not kiln's, skipped
  m += std::string("\x31", 1) + std::string(8, 'x');  // an unknown 64-bit field 6: skipped
  const std::vector<Digest> files = kiln::cache::decode_action_result(m);
  ASSERT_EQ(files.size(), 2u);
  EXPECT_EQ(files[0].sha256, kEmptySha);
  EXPECT_EQ(files[0].bytes, 300u);
  EXPECT_EQ(files[1].sha256, other);
  EXPECT_EQ(files[1].bytes, 1ull << 40);
}

TEST(ActionResult, AMalformedOrForeignMessageIsNoEntry) {
  const std::string m = kiln::cache::encode_action_result({{kEmptySha, 300}}, {"0.exr"});
  for (std::size_t cut = 1; cut < m.size(); ++cut)  // cut short anywhere
    EXPECT_TRUE(kiln::cache::decode_action_result(m.substr(0, cut)).empty()) << cut;
  EXPECT_TRUE(kiln::cache::decode_action_result("kiln-cache 1\n").empty());  // text, not protobuf
  // A digest that is not SHA-256 (an MD5's 32 digits, upper case): not one kiln can fetch and check.
  EXPECT_TRUE(
      kiln::cache::decode_action_result(kiln::cache::encode_action_result({{std::string(32, 'a'), 1}}, {"x"})).empty());
  EXPECT_TRUE(
      kiln::cache::decode_action_result(kiln::cache::encode_action_result({{std::string(64, 'A'), 1}}, {"x"})).empty());
}

TEST(CacheUrl, PartsAsRfc3986NamesThem) {
  auto u = kiln::cache::parse_url("http://cache.example:9090/team/kiln/", "--cache");
  EXPECT_EQ(u.host, "cache.example");
  EXPECT_EQ(u.port, "9090");
  EXPECT_EQ(u.prefix, "/team/kiln");  // no trailing slash: paths are PREFIX/cas/...
  EXPECT_EQ(u.authorization, "");
  u = kiln::cache::parse_url("HTTP://[::1]/x", "--cache");
  EXPECT_EQ(u.host, "::1");
  EXPECT_EQ(u.port, "80");
  // RFC 7617's example: Aladdin / open sesame is QWxhZGRpbjpvcGVuIHNlc2FtZQ==; %20 is a space.
  u = kiln::cache::parse_url("http://Aladdin:open%20sesame@host:8080", "--cache");
  EXPECT_EQ(u.authorization, "Basic QWxhZGRpbjpvcGVuIHNlc2FtZQ==");
  EXPECT_EQ(u.prefix, "");
  EXPECT_EQ(u.shown, "http://Aladdin:***@host:8080");  // the password never in a message
}

TEST(CacheUrl, SchemesAreTold) {
  EXPECT_TRUE(kiln::cache::is_url("http://h"));
  EXPECT_TRUE(kiln::cache::is_url("grpc+tls://h"));
  EXPECT_FALSE(kiln::cache::is_url("some/folder"));
  EXPECT_FALSE(kiln::cache::is_url("./x://y"));  // a folder whose name has "://" in it
  try {
    kiln::cache::parse_url("grpc://h:9092", "--cache grpc://h:9092");
    FAIL();
  } catch (const kiln::Error& e) {
    EXPECT_EQ(e.code(), kiln::ExitCode::Unsupported);
  }
}

TEST(Sizes, UnderOneByteIsRefusedNotUnbounded) {
  EXPECT_EQ(kiln::parse_bytes("--x", "0.5KiB"), 512u);
  EXPECT_EQ(kiln::parse_bytes("--x", "1"), 1u);
  EXPECT_EQ(kiln::parse_bytes("--x", "2GiB"), 2ull << 30);
  for (const char* bad : {"0.5", "0", "-1", "1e30", "lots"})
    EXPECT_THROW(kiln::parse_bytes("--x", bad), kiln::Error) << bad;
}

}  // namespace
