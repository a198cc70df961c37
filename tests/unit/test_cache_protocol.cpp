// The remote cache's formats, against the protocols' own descriptions: protobuf's wire format (an
// ActionResult of files, byte by byte, with the varint example of the protobuf documentation: 300
// is AC 02), URLs as RFC 3986 and Bazel's docs write them, and sizes.
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <chrono>
#include <thread>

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
  EXPECT_EQ(u.base, "http://cache.example:9090/team/kiln");  // no trailing slash: paths are PREFIX/cas/...
  EXPECT_EQ(u.user, "");
  EXPECT_FALSE(u.tls);
  u = kiln::cache::parse_url("HTTP://[::1]/x", "--cache");
  EXPECT_EQ(u.base, "http://[::1]:80/x");
  u = kiln::cache::parse_url("https://cache.example/x", "--cache");
  EXPECT_EQ(u.base, "https://cache.example:443/x");
  EXPECT_TRUE(u.tls);
  // RFC 7617's example, Aladdin / open sesame; %20 is a space (libcurl sends it as Basic QWxhZGRpbjpvcGVuIHNlc2FtZQ==).
  u = kiln::cache::parse_url("http://Aladdin:open%20sesame@host:8080", "--cache");
  EXPECT_EQ(u.user, "Aladdin");
  EXPECT_EQ(u.password, "open sesame");
  EXPECT_EQ(u.base, "http://host:8080");
  EXPECT_EQ(u.shown, "http://Aladdin:***@host:8080");         // the password never in a message
  u = kiln::cache::parse_url("http://:tok@host", "--cache");  // a token as the password, no user
  EXPECT_EQ(u.user, "");
  EXPECT_EQ(u.password, "tok");
  EXPECT_EQ(kiln::cache::redact_url("http://tok@host/p"), "http://***@host/p");  // a user alone may be a token
  EXPECT_EQ(kiln::cache::redact_url("http://u:a/b@host/p"), "http://u:***@host/p");
  EXPECT_EQ(kiln::cache::redact_url("some/folder@2"), "some/folder@2");
  EXPECT_EQ(kiln::cache::redact_url("http://u:pw@host/cache@v2"), "http://u:***@host/cache@v2");  // the host's '@'
  EXPECT_EQ(kiln::cache::redact_url("http://ci:s3/cret@host/p"), "http://ci:***@host/p");
  EXPECT_EQ(kiln::cache::redact_url("http://host/a@b"), "http://host/a@b");
  EXPECT_EQ(kiln::cache::redact_url("http:/u:pw@h/k"), "http:/u:***@h/k");  // mistyped URLs too
  EXPECT_EQ(kiln::cache::redact_url("u:pw@h:80/k"), "u:***@h:80/k");
  EXPECT_EQ(kiln::cache::redact_url("u:p/w@h/k"), "u:***@h/k");
  EXPECT_EQ(kiln::cache::redact_url("//u:pw@h/k"), "//u:***@h/k");
  EXPECT_EQ(kiln::cache::redact_url("ftp:/u:p/w@h/k"), "ftp:/u:***@h/k");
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

// One GET against a server that reads the request and sends `reply` as it is, then closes: the
// status and body the client returns (no answer as status -1 and its message; an answer that broke
// off as its status and "broken: ...").
std::pair<int, std::string> get_with_reply(const std::string& reply) {
  const int listener = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  socklen_t size = sizeof a;
  if (::bind(listener, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0 || ::listen(listener, 1) != 0 ||
      ::getsockname(listener, reinterpret_cast<sockaddr*>(&a), &size) != 0)
    return {-2, "no socket"};
  std::thread server([&] {
    const int fd = ::accept(listener, nullptr, nullptr);
    std::string request;
    char c;
    while (request.find("\r\n\r\n") == std::string::npos && ::recv(fd, &c, 1, 0) == 1) request += c;
    [[maybe_unused]] const ssize_t n = ::send(fd, reply.data(), reply.size(), MSG_NOSIGNAL);
    ::close(fd);
  });
  const kiln::cache::HttpClient client(
      kiln::cache::parse_url("http://127.0.0.1:" + std::to_string(ntohs(a.sin_port)) + "/p", "--cache"),
      {.timeout = std::chrono::milliseconds(5000)});
  std::pair<int, std::string> got;
  try {
    const auto r = client.exchange({.method = "GET", .path = "cas/x"},
                                   [&](const char* d, std::size_t n) { got.second.append(d, n); });
    got.first = r.status;
    if (!r.broken.empty()) got.second = "broken";
  } catch (const kiln::cache::HttpFailure& e) {
    got = {-1, e.what()};
  }
  server.join();
  ::close(listener);
  return got;
}

// Replies as RFC 9112 allows them, and as it does not: libcurl parses them, and kiln tells an
// answer from an answer that broke off (a body cut short: the entry's miss, not the server's end).
TEST(Http, RepliesAsTheRfcWritesThem) {
  using R = std::pair<int, std::string>;
  EXPECT_EQ(get_with_reply("HTTP/1.1 200 OK\r\nContent-Length: 5\r\n\r\nhello"), (R{200, "hello"}));
  EXPECT_EQ(get_with_reply("HTTP/1.1 100 Continue\r\nContent-Length: 99\r\n\r\n"
                           "HTTP/1.1 200 OK\r\nTransfer-Encoding: chunked\r\n\r\n3\r\nabc\r\n2;x=y\r\nde\r\n0\r\n\r\n"),
            (R{200, "abcde"}));  // an interim reply's headers are its own; chunk extensions are skipped
  EXPECT_EQ(get_with_reply("HTTP/1.0 200 OK\nContent-Length: 2\n\nhi"), (R{200, "hi"}));  // bare LF lines
  EXPECT_EQ(get_with_reply("HTTP/1.0 200\r\n\r\nto the end"), (R{200, "to the end"}));    // no length: until closed
  EXPECT_EQ(get_with_reply("HTTP/1.1 404 Not Found\r\nContent-Length: 9\r\n\r\nnot found"), (R{404, ""}));
}

TEST(Http, MalformedRepliesAreFailuresNotGuesses) {
  for (const char* reply : {"HTTP/1.1 2000 OK\r\n\r\n", "HTTP/1.1 20x OK\r\n\r\n", "SSH-2.0-OpenSSH\r\n\r\n",
                            "HTTP/1.1 200 OK\r\nContent-Length: -1\r\n\r\n", ""})
    EXPECT_EQ(get_with_reply(reply).first, -1) << reply;
  // Answered 200, then cut short (bazel-remote's answer to a blob whose stored copy fails its
  // check): the status, and that it broke.
  EXPECT_EQ(get_with_reply("HTTP/1.1 200 OK\r\nContent-Length: 10\r\n\r\nshort"),
            (std::pair<int, std::string>{200, "broken"}));
  // Malformed mid-body: no answer, or one that broke; never a body taken as whole.
  for (const char* reply : {"HTTP/1.1 200 OK\r\nTransfer-Encoding: chunked\r\n\r\n3\r\nabcd\r\n0\r\n\r\n",
                            "HTTP/1.1 200 OK\r\nTransfer-Encoding: chunked\r\n\r\n0x3\r\nabc\r\n0\r\n\r\n"}) {
    const auto got = get_with_reply(reply);
    EXPECT_TRUE(got.first == -1 || (got.first == 200 && got.second == "broken")) << reply << ": " << got.second;
  }
}

TEST(Sizes, UnderOneByteIsRefusedNotUnbounded) {
  EXPECT_EQ(kiln::parse_bytes("--x", "0.5KiB"), 512u);
  EXPECT_EQ(kiln::parse_bytes("--x", "1"), 1u);
  EXPECT_EQ(kiln::parse_bytes("--x", "2GiB"), 2ull << 30);
  EXPECT_EQ(kiln::parse_bytes("--x", "1.5GiB"), 3ull << 29);
  EXPECT_EQ(kiln::parse_bytes("--x", "1TiB"), 1ull << 40);
  for (const char* bad :
       {"0.5", "1.5", "1.5B", "0", "-1", "1e30", "1e3", "0x10", "0x1p3", "inf", "1.", ".5M", "10GIB", "lots"})
    EXPECT_THROW(kiln::parse_bytes("--x", bad), kiln::Error) << bad;
}

}  // namespace
