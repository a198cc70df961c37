#pragma once
// The shared cache's HTTP client (cache/remote.h), on libcurl: GET, HEAD and PUT of whole bodies
// over http:// or https://, connections kept and shared between the threads of a bake, every wait
// bounded, a stop request seen within 0.1 s. kiln's part is the URL's checks (a mistyped URL is
// said as such, and no message shows a password) and what a reply means to the cache.
#include <atomic>
#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>

namespace kiln::cache {

// http[s]://[USER[:PASSWORD]@]HOST[:PORT][/PREFIX]
struct Url {
  std::string base;            // "http://HOST:PORT/PREFIX", without the user: requests are under it
  std::string user, password;  // decoded (%XX), for Basic authentication; "" where not given
  std::string shown;           // the URL as redact_url() shows it, for messages
  bool tls = false;            // https://
};

// Whether `text` starts with a scheme ("http://", "https://", "s3://"): a URL, not a folder.
bool is_url(const std::string& text);
// `text` for messages: a URL's password (or a user alone, which may be a token) as ***.
std::string redact_url(const std::string& text);
// Throws BadUsage naming `spelled` (redacted: messages never show a password) where `text` is not
// such a URL, Unsupported for schemes other than http and https.
Url parse_url(const std::string& text, const std::string& spelled);

// A request that got no answer: no such host, connection refused, a timeout, TLS refused.
struct HttpFailure : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// Thrown where the caller asked to stop (Ctrl-C) mid-request: the bake stops too.
struct Stopped : std::runtime_error {
  Stopped() : std::runtime_error("stopped (interrupted)") {}
};

struct HttpOptions {
  // The longest wait for the server: to connect, and between any two pieces of a reply or a body
  // (a large file on a slow link takes what it takes, as long as it moves).
  std::chrono::milliseconds timeout{10000};
  std::string ca_file;                      // certificates to trust for https:// ("": the system's)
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
  // The server answered, then the transfer broke (a body cut short, a connection reset): `status`
  // is what it answered, and `broken` says how it broke.
  std::string broken;
};

class HttpClient {
 public:
  HttpClient(Url url, HttpOptions options);
  ~HttpClient();
  HttpClient(const HttpClient&) = delete;
  HttpClient& operator=(const HttpClient&) = delete;

  const Url& url() const { return url_; }
  const HttpOptions& options() const { return options_; }
  // Sends `request` and returns the reply. A 2xx reply's body is given to `on_body` in pieces (any
  // other's is dropped); what on_body throws ends the request and is thrown on. Throws HttpFailure
  // where the server gave no answer, Stopped where the caller asked. Safe to call from several
  // threads at once: they share connections.
  HttpReply exchange(const HttpRequest& request,
                     const std::function<void(const char*, std::size_t)>& on_body = {}) const;

 private:
  struct Shared;  // the connection cache, name lookups and TLS sessions the requests share
  Url url_;
  HttpOptions options_;
  std::unique_ptr<Shared> shared_;
};

}  // namespace kiln::cache
