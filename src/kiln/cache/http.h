#pragma once
// A small HTTP/1.1 client for the shared cache's remote level (cache/remote.h): GET, HEAD and PUT
// of whole bodies over plain TCP, one connection per request, every wait bounded. Enough for the
// HTTP cache protocol that Bazel speaks and bazel-remote, nginx's WebDAV module and the like
// serve; not a general client (no TLS, no redirects, no proxies).
#include <atomic>
#include <chrono>
#include <cstdint>
#include <functional>
#include <optional>
#include <stdexcept>
#include <string>

namespace kiln::cache {

// http://[USER[:PASSWORD]@]HOST[:PORT][/PREFIX]
struct Url {
  std::string host;           // a name, an IPv4 address or a bracketed IPv6 one's inside
  std::string port = "80";    // digits
  std::string prefix;         // "" or "/a/b": every path the cache asks for is under it
  std::string authorization;  // "Basic ..." where the URL names a user
  std::string shown;          // the URL as redact_url() shows it, for messages
};

// Whether `text` starts with a scheme ("http://", "https://", "s3://"): a URL, not a folder.
bool is_url(const std::string& text);
// `text` for messages: a URL's password (or a user alone, which may be a token) as ***.
std::string redact_url(const std::string& text);
// Throws BadUsage naming `spelled` (redacted: messages never show a password) where `text` is not such a URL,
// Unsupported for other schemes.
Url parse_url(const std::string& text, const std::string& spelled);

// A request that got no answer: no such host, connection refused, a timeout, a malformed reply.
struct HttpFailure : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// Thrown where the caller asked to stop (Python's Ctrl-C) mid-request: the bake stops too.
struct Stopped : std::runtime_error {
  Stopped() : std::runtime_error("stopped (interrupted)") {}
};

struct HttpTimeouts {
  std::chrono::milliseconds connect{3000};  // a dead server costs a bake at most this, once
  std::chrono::milliseconds io{60000};      // between any two pieces of one request or reply
  const std::atomic<bool>* stop = nullptr;  // where set and true: Stopped within 0.1 s
};

struct HttpRequest {
  std::string method;  // GET, HEAD or PUT
  std::string path;    // under the URL's prefix: "cas/..." or "ac/..."
  std::uint64_t body_bytes = 0;
  // Fills the buffer with the next piece of a PUT's body; returns its size (all of it in time).
  std::function<std::size_t(char*, std::size_t)> body;
};

struct HttpReply {
  int status = 0;
  std::optional<std::uint64_t> content_length;  // as the reply's header says (a HEAD's: the body it would send)
  std::string content_type;                     // lower case, "" where not said
};

// Sends `request` and returns the reply's status. A 200 reply's body is given to `on_body` in
// pieces (any other's is dropped). Throws HttpFailure where there is no whole reply.
HttpReply http_exchange(const Url& url, const HttpRequest& request,
                        const std::function<void(const char*, std::size_t)>& on_body = {},
                        const HttpTimeouts& timeouts = {});

}  // namespace kiln::cache
