#include "kiln/cache/http.h"

#include <fcntl.h>
#include <netdb.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cstring>
#include <memory>
#include <utility>
#include <vector>

#include "kiln/core/descriptor.h"
#include "kiln/core/error.h"
#include "kiln/core/text.h"
#include "kiln/core/version.h"

namespace kiln::cache {

namespace {

std::string lower(std::string s) {
  for (char& c : s) c = char(std::tolower((unsigned char)c));
  return s;
}

std::string base64(const std::string& in) {
  static const char* digits = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  for (std::size_t i = 0; i < in.size(); i += 3) {
    const std::size_t n = std::min<std::size_t>(3, in.size() - i);
    std::uint32_t v = 0;
    for (std::size_t k = 0; k < 3; ++k) v = v << 8 | (k < n ? (unsigned char)in[i + k] : 0);
    for (std::size_t k = 0; k < 4; ++k) out += k <= n ? digits[(v >> (18 - 6 * k)) & 63] : '=';
  }
  return out;
}

// %XX escapes in a URL's user and password (RFC 3986); false where one is malformed.
bool percent_decode(const std::string& in, std::string& out) {
  out.clear();
  for (std::size_t i = 0; i < in.size(); ++i) {
    if (in[i] != '%') {
      out += in[i];
      continue;
    }
    if (i + 2 >= in.size() || !std::isxdigit((unsigned char)in[i + 1]) || !std::isxdigit((unsigned char)in[i + 2]))
      return false;
    out += char(std::stoi(in.substr(i + 1, 2), nullptr, 16));
    i += 2;
  }
  return true;
}

std::string where(const Url& url) { return concat(url.host, ":", url.port); }

// Connects to the URL's host, trying each of its addresses, all within the connect timeout (the
// name lookup itself is the system resolver's, with its own timeout: /etc/resolv.conf).
int connect_to(const Url& url, const HttpTimeouts& timeouts) {
  addrinfo hints{};
  hints.ai_family = AF_UNSPEC;
  hints.ai_socktype = SOCK_STREAM;
  addrinfo* found = nullptr;
  if (const int rc = ::getaddrinfo(url.host.c_str(), url.port.c_str(), &hints, &found); rc != 0)
    throw HttpFailure(concat("cannot find host ", url.host, ": ", ::gai_strerror(rc)));
  std::unique_ptr<addrinfo, decltype(&::freeaddrinfo)> addresses(found, &::freeaddrinfo);
  const auto deadline = std::chrono::steady_clock::now() + timeouts.connect;
  std::string why = "no address";
  for (const addrinfo* a = found; a; a = a->ai_next) {
    Descriptor fd(::socket(a->ai_family, a->ai_socktype | SOCK_CLOEXEC | SOCK_NONBLOCK, a->ai_protocol));
    if (fd.get() < 0) {
      why = std::strerror(errno);
      continue;
    }
    int rc = ::connect(fd.get(), a->ai_addr, a->ai_addrlen);
    int error = rc == 0 ? 0 : errno;
    while (error == EINPROGRESS || error == EINTR) {
      const auto left =
          std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now());
      if (left.count() <= 0) {
        error = ETIMEDOUT;
        break;
      }
      pollfd p{fd.get(), POLLOUT, 0};
      rc = ::poll(&p, 1, int(left.count()));
      if (rc < 0) {
        error = errno;  // EINTR: poll again, within what is left
        continue;
      }
      if (rc == 0) continue;  // the deadline, checked above
      socklen_t size = sizeof error;
      if (::getsockopt(fd.get(), SOL_SOCKET, SO_ERROR, &error, &size) != 0) error = errno;
    }
    if (error == 0) {
      ::fcntl(fd.get(), F_SETFL, ::fcntl(fd.get(), F_GETFL) & ~O_NONBLOCK);
      // Bounds each wait for the server (no progress for this long ends the request), not the
      // request: a large file on a slow link takes what it takes.
      const timeval io{long(timeouts.io.count() / 1000), long(timeouts.io.count() % 1000 * 1000)};
      ::setsockopt(fd.get(), SOL_SOCKET, SO_RCVTIMEO, &io, sizeof io);
      ::setsockopt(fd.get(), SOL_SOCKET, SO_SNDTIMEO, &io, sizeof io);
      const int one = 1;
      ::setsockopt(fd.get(), IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
      return fd.release();
    }
    why = error == ETIMEDOUT ? concat("no answer in ", timeouts.connect.count() / 1000.0, " s") : std::strerror(error);
  }
  throw HttpFailure(concat("cannot connect to ", where(url), ": ", why));
}

// Waits until `fd` is ready for `events`, in slices, so that a stop request (Python's Ctrl-C) is
// seen within 0.1 s even while the server is silent; false after the io timeout.
bool wait_ready(int fd, short events, const HttpTimeouts& timeouts) {
  const auto deadline = std::chrono::steady_clock::now() + timeouts.io;
  for (;;) {
    if (timeouts.stop && *timeouts.stop) throw Stopped();
    const auto left =
        std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now());
    if (left.count() <= 0) return false;
    pollfd p{fd, events, 0};
    const int rc = ::poll(&p, 1, int(std::min<long long>(left.count(), 100)));
    if (rc > 0) return true;  // ready, or an error that the next send or recv reports
    if (rc < 0 && errno != EINTR) return true;
  }
}

bool send_all(int fd, const char* data, std::size_t size, const HttpTimeouts& timeouts) {
  while (size > 0) {
    if (!wait_ready(fd, POLLOUT, timeouts)) return false;
    const ssize_t n = ::send(fd, data, size, MSG_NOSIGNAL | MSG_DONTWAIT);
    if (n < 0 && (errno == EINTR || errno == EAGAIN || errno == EWOULDBLOCK)) continue;
    if (n <= 0) return false;
    data += n;
    size -= std::size_t(n);
  }
  return true;
}

// A reply, read as it arrives.
class Reader {
 public:
  Reader(int fd, const Url& url, const HttpTimeouts& timeouts) : fd_(fd), url_(url), timeouts_(timeouts) {}

  // The next line without its CRLF (or bare LF, which RFC 9112 lets a reader accept); throws at
  // the end of the stream.
  std::string line() {
    for (;;) {
      if (const auto eol = buffer_.find('\n', start_); eol != std::string::npos) {
        std::string l = buffer_.substr(start_, eol - start_);
        if (!l.empty() && l.back() == '\r') l.pop_back();
        start_ = eol + 1;
        return l;
      }
      if (buffer_.size() - start_ > 65536) throw HttpFailure(concat(where(url_), " sent a header line over 64 KiB"));
      if (!fill()) throw HttpFailure(concat(where(url_), " closed the connection mid-reply"));
    }
  }
  // Up to `most` bytes of what follows, or none at the end of the stream.
  std::size_t some(std::uint64_t most, const std::function<void(const char*, std::size_t)>& to) {
    if (start_ == buffer_.size() && !fill()) return 0;
    const std::size_t n = std::size_t(std::min<std::uint64_t>(most, buffer_.size() - start_));
    if (to) to(buffer_.data() + start_, n);
    start_ += n;
    return n;
  }
  void exactly(std::uint64_t bytes, const std::function<void(const char*, std::size_t)>& to) {
    while (bytes > 0) {
      const std::size_t n = some(bytes, to);
      if (n == 0) throw HttpFailure(concat(where(url_), " closed the connection mid-reply"));
      bytes -= n;
    }
  }

 private:
  bool fill() {
    if (start_ > 0) buffer_.erase(0, std::exchange(start_, 0));
    char chunk[65536];
    for (;;) {
      if (!wait_ready(fd_, POLLIN, timeouts_)) throw HttpFailure(concat(where(url_), " stopped answering (a timeout)"));
      const ssize_t n = ::recv(fd_, chunk, sizeof chunk, MSG_DONTWAIT);
      if (n < 0 && (errno == EINTR || errno == EAGAIN || errno == EWOULDBLOCK)) continue;
      if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK))
        throw HttpFailure(concat(where(url_), " stopped answering (a timeout)"));
      if (n < 0) throw HttpFailure(concat("reading from ", where(url_), ": ", std::strerror(errno)));
      buffer_.append(chunk, std::size_t(n));
      return n > 0;
    }
  }

  int fd_;
  const Url& url_;
  const HttpTimeouts& timeouts_;
  std::string buffer_;
  std::size_t start_ = 0;
};

// A Content-Length (decimal) or a chunk size (hex): digits alone, as RFC 9112 writes them.
std::uint64_t parse_size(const std::string& text, int base, const Url& url, const char* what) {
  const std::string t = trim(text);
  const bool digits = !t.empty() && t.size() <= 15 && std::all_of(t.begin(), t.end(), [base](char c) {
    return base == 16 ? std::isxdigit((unsigned char)c) != 0 : std::isdigit((unsigned char)c) != 0;
  });
  if (!digits) throw HttpFailure(concat(where(url), " sent a malformed ", what, " '", text.substr(0, 40), "'"));
  return std::stoull(t, nullptr, base);
}

}  // namespace

bool is_url(const std::string& text) {
  const auto scheme = text.find("://");
  return scheme != std::string::npos && scheme > 0 && std::isalpha((unsigned char)text[0]) &&
         std::all_of(text.begin(), text.begin() + long(scheme),
                     [](char c) { return std::isalnum((unsigned char)c) || c == '+' || c == '-' || c == '.'; });
}

std::string redact_url(const std::string& text) {
  const std::size_t at = text.rfind('@');
  if (at == std::string::npos) return text;
  // The user information starts after "://", else (a URL mistyped) after a leading "//" or
  // "SCHEME:/", else at the start ("u:pw@host:80", "u:p/w@host").
  std::size_t start = 0;
  if (const std::size_t scheme = text.find("://"); scheme != std::string::npos && scheme < at) {
    start = scheme + 3;
  } else if (text.rfind("//", 0) == 0) {
    start = 2;
  } else if (const std::size_t colon = text.find(":/");
             colon != std::string::npos && colon < at && colon > 0 && std::isalpha((unsigned char)text[0]) &&
             std::all_of(text.begin(), text.begin() + long(colon),
                         [](char c) { return std::isalnum((unsigned char)c) || c == '+' || c == '-' || c == '.'; })) {
    start = text.find_first_not_of('/', colon + 1);
  }
  const std::string userinfo = text.substr(start, at - start);
  const std::size_t colon = userinfo.find(':');
  if (colon == std::string::npos && !is_url(text)) return text;  // a folder with an '@' in its name
  // user:*** where there is a password; a user alone may be a token, and is hidden whole.
  return concat(text.substr(0, start), colon == std::string::npos ? "***" : userinfo.substr(0, colon) + ":***",
                text.substr(at));
}

Url parse_url(const std::string& text, const std::string& spelled) {
  auto bad = [&](const std::string& why) {
    return Error(ExitCode::BadUsage, concat(spelled, ": ", why, " (expected http://HOST[:PORT][/PREFIX])"));
  };
  const std::string scheme = lower(text.substr(0, text.find("://")));
  if (scheme != "http")
    throw Error(ExitCode::Unsupported,
                concat(spelled, ": kiln's remote cache speaks plain http:// only (", scheme, ":// is not supported)",
                       scheme == "https" ? "; for TLS, put a proxy such as stunnel or nginx in front of the server"
                                         : "; bazel-remote and nginx serve http://"));
  std::string rest = text.substr(scheme.size() + 3);
  if (rest.find_first_of("?#") != std::string::npos) throw bad("a query or fragment is not allowed");
  Url url;
  const auto slash = rest.find('/');
  std::string authority = rest.substr(0, slash);
  url.prefix = slash == std::string::npos ? "" : rest.substr(slash);
  while (!url.prefix.empty() && url.prefix.back() == '/') url.prefix.pop_back();
  // The prefix goes into the request line as it is: RFC 3986's path characters only.
  if (const auto bad_char = url.prefix.find_first_not_of(
          "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789-._~%!$&'()*+,;=:@/");
      bad_char != std::string::npos)
    throw bad(concat("a character in its prefix that a URL cannot hold as it is (byte ",
                     int((unsigned char)url.prefix[bad_char]), "); percent-encode it"));
  for (std::size_t p = url.prefix.find('%'); p != std::string::npos; p = url.prefix.find('%', p + 1))
    if (p + 2 >= url.prefix.size() || !std::isxdigit((unsigned char)url.prefix[p + 1]) ||
        !std::isxdigit((unsigned char)url.prefix[p + 2]))
      throw bad("a '%' in its prefix that is not a %XX escape");
  if (authority.find('@') == std::string::npos && url.prefix.find('@') != std::string::npos)
    throw bad(
        "an '@' after the host's '/': percent-encode '/', '?', '#' and '@' in a user or password (%2F, %3F, "
        "%23, %40)");
  if (const auto at = authority.rfind('@'); at != std::string::npos) {
    const std::string userinfo = authority.substr(0, at);
    authority = authority.substr(at + 1);
    const auto colon = userinfo.find(':');
    std::string user, password;
    if (!percent_decode(userinfo.substr(0, colon), user) ||
        (colon != std::string::npos && !percent_decode(userinfo.substr(colon + 1), password)))
      throw bad("a malformed %XX escape in its user or password");
    if (user.empty() && password.empty()) throw bad("an empty user name before '@'");
    url.authorization = "Basic " + base64(user + ":" + password);
  }
  std::string port;
  if (!authority.empty() && authority.front() == '[') {  // [IPv6]:PORT
    const auto close = authority.find(']');
    if (close == std::string::npos) throw bad("an unclosed '[' in its host");
    url.host = authority.substr(1, close - 1);
    const std::string after = authority.substr(close + 1);
    if (!after.empty() && after.front() != ':') throw bad("text after ']' in its host");
    if (!after.empty()) port = after.substr(1);
  } else {
    const auto colon = authority.rfind(':');
    url.host = authority.substr(0, colon);
    if (colon != std::string::npos) port = authority.substr(colon + 1);
  }
  if (url.host.empty()) throw bad("no host");
  const bool ipv6 = !authority.empty() && authority.front() == '[';
  if (url.host.find_first_not_of(ipv6 ? "0123456789abcdefABCDEF:."
                                      : "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789.-") !=
      std::string::npos)
    throw bad(concat("'", url.host.substr(0, 60), "' is not a host name or address"));
  if (!port.empty()) {
    if (port.size() > 5 ||
        !std::all_of(port.begin(), port.end(), [](char c) { return std::isdigit((unsigned char)c); }) ||
        std::stoi(port) < 1 || std::stoi(port) > 65535)
      throw bad(concat("port '", port, "' is not a number from 1 to 65535"));
    url.port = port;
  }
  url.shown = redact_url(concat("http://", rest.substr(0, slash), url.prefix));
  return url;
}

HttpReply http_exchange(const Url& url, const HttpRequest& request,
                        const std::function<void(const char*, std::size_t)>& on_body, const HttpTimeouts& timeouts) {
  Descriptor socket(connect_to(url, timeouts));
  const bool ipv6 = url.host.find(':') != std::string::npos;
  std::string head = concat(request.method, " ", url.prefix, "/", request.path, " HTTP/1.1\r\nHost: ", ipv6 ? "[" : "",
                            url.host, ipv6 ? "]" : "", url.port == "80" ? "" : ":" + url.port, "\r\nUser-Agent: kiln/",
                            kVersion, "\r\nConnection: close\r\n");
  if (!url.authorization.empty()) head += concat("Authorization: ", url.authorization, "\r\n");
  if (request.method == "PUT")
    head += concat("Content-Type: application/octet-stream\r\nContent-Length: ", request.body_bytes, "\r\n");
  head += "\r\n";
  // A server may answer before it has read the body (401, 413) and close: its answer is read all
  // the same.
  bool sent = send_all(socket.get(), head.data(), head.size(), timeouts);
  std::vector<char> piece(request.body_bytes > 0 ? std::size_t(1) << 20 : 0);
  for (std::uint64_t left = request.body_bytes; sent && left > 0;) {
    const std::size_t n = request.body(piece.data(), std::size_t(std::min<std::uint64_t>(left, piece.size())));
    if (n == 0) throw HttpFailure(concat("the body of PUT ", request.path, " ended early"));
    sent = send_all(socket.get(), piece.data(), n, timeouts);
    left -= n;
  }
  const int send_errno = errno;
  Reader reply(socket.get(), url, timeouts);
  int status = 0;
  std::uint64_t length = 0;
  bool has_length = false, chunked = false;
  std::string content_type;
  try {
    do {  // past any 1xx interim replies, each with headers of its own
      const std::string status_line = reply.line();
      // "HTTP/1.1 200 OK": a version, a space, three digits, then a space or nothing.
      const bool well_formed = status_line.size() >= 12 && status_line.rfind("HTTP/1.", 0) == 0 &&
                               status_line[8] == ' ' && (status_line.size() == 12 || status_line[12] == ' ') &&
                               std::all_of(status_line.begin() + 9, status_line.begin() + 12,
                                           [](char c) { return std::isdigit((unsigned char)c); });
      if (!well_formed)
        throw HttpFailure(concat(where(url), " sent no HTTP reply ('", status_line.substr(0, 40), "')"));
      status = std::stoi(status_line.substr(9, 3));
      length = 0, has_length = false, chunked = false, content_type.clear();
      for (std::string line = reply.line(); !line.empty(); line = reply.line()) {
        const auto colon = line.find(':');
        if (colon == std::string::npos) continue;
        const std::string name = lower(trim(line.substr(0, colon))), value = trim(line.substr(colon + 1));
        if (name == "content-length") length = parse_size(value, 10, url, "Content-Length"), has_length = true;
        if (name == "transfer-encoding") chunked = lower(value).find("chunked") != std::string::npos;
        if (name == "content-type") content_type = lower(value);
      }
    } while (status >= 100 && status < 200);
  } catch (const HttpFailure& e) {
    if (!sent) throw HttpFailure(concat("sending to ", where(url), ": ", std::strerror(send_errno)));
    throw;
  }
  HttpReply got{status, has_length ? std::optional<std::uint64_t>(length) : std::nullopt, content_type};
  if (status != 200 || request.method == "HEAD") return got;  // Connection: close drops the rest
  if (chunked) {
    for (;;) {
      const std::string size_line = reply.line();
      const std::uint64_t size = parse_size(size_line.substr(0, size_line.find(';')), 16, url, "chunk size");
      if (size == 0) break;
      reply.exactly(size, on_body);
      if (!reply.line().empty()) throw HttpFailure(concat(where(url), " sent a chunk longer than its size"));
    }
  } else if (has_length) {
    reply.exactly(length, on_body);
  } else {
    while (reply.some(std::uint64_t(-1), on_body) > 0) {
    }
  }
  return got;
}

}  // namespace kiln::cache
