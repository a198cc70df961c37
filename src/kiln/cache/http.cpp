#include "kiln/cache/http.h"

#include <curl/curl.h>

#include <algorithm>
#include <array>
#include <cctype>
#include <cstring>
#include <exception>
#include <mutex>
#include <utility>

#include "kiln/core/error.h"
#include "kiln/core/text.h"
#include "kiln/core/version.h"

namespace kiln::cache {

namespace {

std::string lower(std::string s) {
  for (char& c : s) c = char(std::tolower((unsigned char)c));
  return s;
}

// Whether every '%' in `text` starts a %XX escape (RFC 3986).
bool escapes_whole(const std::string& text) {
  for (std::size_t p = text.find('%'); p != std::string::npos; p = text.find('%', p + 1))
    if (p + 2 >= text.size() || !std::isxdigit((unsigned char)text[p + 1]) ||
        !std::isxdigit((unsigned char)text[p + 2]))
      return false;
  return true;
}

void global_init() {
  static std::once_flag once;
  std::call_once(once, [] {
    if (curl_global_init(CURL_GLOBAL_DEFAULT) != CURLE_OK)
      throw Error(ExitCode::DeviceFailure, "libcurl could not be initialised");
  });
}

// A part of a URL as libcurl parses it (decoded where asked), or "".
std::string url_part(CURLU* u, CURLUPart part, unsigned flags = 0) {
  char* text = nullptr;
  if (curl_url_get(u, part, &text, flags) != CURLUE_OK || !text) return "";
  std::string out = text;
  curl_free(text);
  return out;
}

}  // namespace

bool is_url(const std::string& text) {
  const auto scheme = text.find("://");
  return scheme != std::string::npos && scheme > 0 && std::isalpha((unsigned char)text[0]) &&
         std::all_of(text.begin(), text.begin() + long(scheme),
                     [](char c) { return std::isalnum((unsigned char)c) || c == '+' || c == '-' || c == '.'; });
}

std::string redact_url(const std::string& text) {
  if (text.find('@') == std::string::npos) return text;
  // The user information starts after "://", else (a URL mistyped) after a leading "//" or
  // "SCHEME:/", else at the start ("u:pw@host:80", "u:p/w@host").
  std::size_t start = 0;
  if (const std::size_t scheme = text.find("://"); scheme != std::string::npos) {
    start = scheme + 3;
  } else if (text.rfind("//", 0) == 0) {
    start = 2;
  } else if (const std::size_t colon = text.find(":/");
             colon != std::string::npos && colon > 0 && std::isalpha((unsigned char)text[0]) &&
             std::all_of(text.begin(), text.begin() + long(colon),
                         [](char c) { return std::isalnum((unsigned char)c) || c == '+' || c == '-' || c == '.'; })) {
    start = text.find_first_not_of('/', colon + 1);
  }
  // It ends at the last '@' before the host's end ("u:pw@host/cache@v2" keeps its prefix), else
  // at the last '@' of all: a password with a '/' in it ("u:s3/cret@host") is hidden too.
  // (rfind from npos, where there is no '/', looks at the whole text.)
  const std::size_t slash = text.find('/', start);
  std::size_t at = text.rfind('@', slash);
  const bool in_host = at != std::string::npos && at >= start;
  if (!in_host) at = text.rfind('@');
  if (at == std::string::npos || at < start) return text;
  const std::string userinfo = text.substr(start, at - start);
  const std::size_t colon = userinfo.find(':');
  // A folder with an '@' in its name; a path's '@' ("http://host/a@b") past a host without one.
  if (colon == std::string::npos && (!is_url(text) || !in_host)) return text;
  // user:*** where there is a password; a user alone may be a token, and is hidden whole.
  return concat(text.substr(0, start), colon == std::string::npos ? "***" : userinfo.substr(0, colon) + ":***",
                text.substr(at));
}

Url parse_url(const std::string& text, const std::string& spelled) {
  auto bad = [&](const std::string& why) {
    return Error(ExitCode::BadUsage, concat(spelled, ": ", why, " (expected http[s]://HOST[:PORT][/PREFIX])"));
  };
  const std::string scheme = lower(text.substr(0, text.find("://")));
  if (scheme != "http" && scheme != "https")
    throw Error(ExitCode::Unsupported, concat(spelled, ": kiln's remote cache speaks http:// and https:// (", scheme,
                                              ":// is not supported; bazel-remote and nginx serve both)"));
  // kiln's own checks first, each saying what is wrong in the words of the mistake; libcurl then
  // takes the URL apart.
  const std::string rest = text.substr(scheme.size() + 3);
  if (rest.find_first_of("?#") != std::string::npos) throw bad("a query or fragment is not allowed");
  const auto slash = rest.find('/');
  std::string authority = rest.substr(0, slash);
  std::string prefix = slash == std::string::npos ? "" : rest.substr(slash);
  while (!prefix.empty() && prefix.back() == '/') prefix.pop_back();
  // The prefix goes into the request line as it is: RFC 3986's path characters only.
  if (const auto bad_char =
          prefix.find_first_not_of("ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789-._~%!$&'()*+,;=:@/");
      bad_char != std::string::npos)
    throw bad(concat("a character in its prefix that a URL cannot hold as it is (byte ",
                     int((unsigned char)prefix[bad_char]), "); percent-encode it"));
  if (!escapes_whole(prefix)) throw bad("a '%' in its prefix that is not a %XX escape");
  if (authority.find('@') == std::string::npos && prefix.find('@') != std::string::npos)
    throw bad(
        "an '@' after the host's '/': percent-encode '/', '?', '#' and '@' in a user or password (%2F, %3F, "
        "%23, %40)");
  if (const auto at = authority.rfind('@'); at != std::string::npos) {
    const std::string userinfo = authority.substr(0, at);
    if (!escapes_whole(userinfo)) throw bad("a malformed %XX escape in its user or password");
    if (userinfo.empty() || userinfo == ":") throw bad("an empty user name before '@'");
    authority = authority.substr(at + 1);
  }
  std::string host = authority, port;
  const bool ipv6 = !authority.empty() && authority.front() == '[';
  if (ipv6) {  // [IPv6]:PORT
    const auto close = authority.find(']');
    if (close == std::string::npos) throw bad("an unclosed '[' in its host");
    host = authority.substr(1, close - 1);
    const std::string after = authority.substr(close + 1);
    if (!after.empty() && after.front() != ':') throw bad("text after ']' in its host");
    if (!after.empty()) port = after.substr(1);
  } else if (const auto colon = authority.rfind(':'); colon != std::string::npos) {
    host = authority.substr(0, colon);
    port = authority.substr(colon + 1);
  }
  if (host.empty()) throw bad("no host");
  if (host.find_first_not_of(ipv6 ? "0123456789abcdefABCDEF:."
                                  : "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789.-") !=
      std::string::npos)
    throw bad(concat("'", host.substr(0, 60), "' is not a host name or address"));
  if (!port.empty() && (port.size() > 5 ||
                        !std::all_of(port.begin(), port.end(), [](char c) { return std::isdigit((unsigned char)c); }) ||
                        std::stoi(port) < 1 || std::stoi(port) > 65535))
    throw bad(concat("port '", port, "' is not a number from 1 to 65535"));

  global_init();
  std::unique_ptr<CURLU, decltype(&curl_url_cleanup)> u(curl_url(), &curl_url_cleanup);
  if (!u) throw std::bad_alloc();
  if (const CURLUcode rc = curl_url_set(u.get(), CURLUPART_URL, text.c_str(), 0); rc != CURLUE_OK)
    throw bad(curl_url_strerror(rc));
  Url url;
  url.tls = scheme == "https";
  url.user = url_part(u.get(), CURLUPART_USER, CURLU_URLDECODE);
  url.password = url_part(u.get(), CURLUPART_PASSWORD, CURLU_URLDECODE);
  url.base = concat(scheme, "://", url_part(u.get(), CURLUPART_HOST), ":",
                    url_part(u.get(), CURLUPART_PORT, CURLU_DEFAULT_PORT), prefix);
  url.shown = redact_url(concat(scheme, "://", rest.substr(0, slash), prefix));
  return url;
}

// What the requests of one client share, under a lock per kind of data (libcurl's share interface).
struct HttpClient::Shared {
  CURLSH* share = nullptr;
  std::array<std::mutex, CURL_LOCK_DATA_LAST> locks;
  Shared() {
    global_init();
    share = curl_share_init();
    if (!share) throw std::bad_alloc();
    curl_share_setopt(
        share, CURLSHOPT_LOCKFUNC, +[](CURL*, curl_lock_data data, curl_lock_access, void* self) {
          static_cast<Shared*>(self)->locks[data].lock();
        });
    curl_share_setopt(
        share, CURLSHOPT_UNLOCKFUNC,
        +[](CURL*, curl_lock_data data, void* self) { static_cast<Shared*>(self)->locks[data].unlock(); });
    curl_share_setopt(share, CURLSHOPT_USERDATA, this);
    for (curl_lock_data d : {CURL_LOCK_DATA_CONNECT, CURL_LOCK_DATA_DNS, CURL_LOCK_DATA_SSL_SESSION})
      curl_share_setopt(share, CURLSHOPT_SHARE, d);
  }
  ~Shared() { curl_share_cleanup(share); }
};

HttpClient::HttpClient(Url url, HttpOptions options)
    : url_(std::move(url)), options_(std::move(options)), shared_(std::make_unique<Shared>()) {}

HttpClient::~HttpClient() = default;

namespace {

// "HOST:PORT" of a base URL ("http://HOST:PORT/PREFIX"), for messages.
std::string url_part_of(const std::string& base) {
  const auto start = base.find("://") + 3;
  return base.substr(start, base.find('/', start) - start);
}

// One transfer's state, which libcurl's callbacks (C functions) reach through their user pointer.
struct Transfer {
  CURL* easy = nullptr;
  const HttpRequest* request = nullptr;
  const std::function<void(const char*, std::size_t)>* on_body = nullptr;
  std::exception_ptr thrown;  // what a callback threw, thrown on once libcurl has returned
  curl_off_t moved = 0;       // bytes up and down so far
  std::chrono::steady_clock::time_point last_move = std::chrono::steady_clock::now();
  bool stalled = false, stopped = false;
  const HttpOptions* options = nullptr;
};

std::size_t on_write(char* data, std::size_t, std::size_t n, void* user) {
  auto* t = static_cast<Transfer*>(user);
  long status = 0;
  curl_easy_getinfo(t->easy, CURLINFO_RESPONSE_CODE, &status);
  if (status / 100 != 2 || !*t->on_body) return n;  // an error's body is dropped
  try {
    (*t->on_body)(data, n);
    return n;
  } catch (...) {
    t->thrown = std::current_exception();
    return CURL_WRITEFUNC_ERROR;
  }
}

std::size_t on_read(char* to, std::size_t, std::size_t n, void* user) {
  auto* t = static_cast<Transfer*>(user);
  try {
    return t->request->body(to, n);
  } catch (...) {
    t->thrown = std::current_exception();
    return CURL_READFUNC_ABORT;
  }
}

// Called often during a transfer: bounds each wait for the server, and sees a stop request.
int on_progress(void* user, curl_off_t, curl_off_t down, curl_off_t, curl_off_t up) {
  auto* t = static_cast<Transfer*>(user);
  const auto now = std::chrono::steady_clock::now();
  if (down + up != t->moved) t->moved = down + up, t->last_move = now;
  if (t->options->stop && *t->options->stop) return t->stopped = true, 1;
  curl_off_t ready = 0;  // connected (TLS too): the connect timeout bounds what comes before
  curl_easy_getinfo(t->easy, CURLINFO_PRETRANSFER_TIME_T, &ready);
  if (ready == 0) t->last_move = now;
  if (now - t->last_move > t->options->timeout) return t->stalled = true, 1;
  return 0;
}

}  // namespace

HttpReply HttpClient::exchange(const HttpRequest& request,
                               const std::function<void(const char*, std::size_t)>& on_body) const {
  std::unique_ptr<CURL, decltype(&curl_easy_cleanup)> easy(curl_easy_init(), &curl_easy_cleanup);
  std::unique_ptr<CURLM, decltype(&curl_multi_cleanup)> multi(curl_multi_init(), &curl_multi_cleanup);
  if (!easy || !multi) throw std::bad_alloc();
  // The shared pool keeps a connection for each lookup running at once: a multi handle's default
  // is 4 per handle added, which closes the others when 8 lookups run, to be opened again.
  curl_multi_setopt(multi.get(), CURLMOPT_MAXCONNECTS, 16L);
  Transfer t;
  t.easy = easy.get();
  t.request = &request;
  t.on_body = &on_body;
  t.options = &options_;
  CURL* e = easy.get();
  const std::string target = concat(url_.base, "/", request.path);
  char error[CURL_ERROR_SIZE] = {};
  std::unique_ptr<curl_slist, decltype(&curl_slist_free_all)> headers(nullptr, &curl_slist_free_all);
  // A PUT's body goes at once: Expect: 100-continue would wait a second on servers that never say 100.
  headers.reset(curl_slist_append(nullptr, "Expect:"));
  curl_easy_setopt(e, CURLOPT_SHARE, shared_->share);
  curl_easy_setopt(e, CURLOPT_URL, target.c_str());
  curl_easy_setopt(e, CURLOPT_PROTOCOLS_STR, "http,https");
  curl_easy_setopt(e, CURLOPT_HTTP_VERSION, long(CURL_HTTP_VERSION_1_1));
  curl_easy_setopt(e, CURLOPT_NOSIGNAL, 1L);
  curl_easy_setopt(e, CURLOPT_ERRORBUFFER, error);
  curl_easy_setopt(e, CURLOPT_USERAGENT, concat("kiln/", kVersion).c_str());
  curl_easy_setopt(e, CURLOPT_HTTPHEADER, headers.get());
  curl_easy_setopt(e, CURLOPT_CONNECTTIMEOUT_MS, long(options_.timeout.count()));
  if (!url_.user.empty() || !url_.password.empty()) {
    curl_easy_setopt(e, CURLOPT_HTTPAUTH, long(CURLAUTH_BASIC));
    curl_easy_setopt(e, CURLOPT_USERNAME, url_.user.c_str());
    curl_easy_setopt(e, CURLOPT_PASSWORD, url_.password.c_str());
  }
  if (!options_.ca_file.empty()) curl_easy_setopt(e, CURLOPT_CAINFO, options_.ca_file.c_str());
  curl_easy_setopt(e, CURLOPT_WRITEFUNCTION, on_write);
  curl_easy_setopt(e, CURLOPT_WRITEDATA, &t);
  curl_easy_setopt(e, CURLOPT_NOPROGRESS, 0L);
  curl_easy_setopt(e, CURLOPT_XFERINFOFUNCTION, on_progress);
  curl_easy_setopt(e, CURLOPT_XFERINFODATA, &t);
  if (request.method == "HEAD") curl_easy_setopt(e, CURLOPT_NOBODY, 1L);
  // bazel-remote stores blobs zstd-compressed by default: asked for zstd, it sends them as stored
  // instead of decompressing each for us, and libcurl decodes them as they arrive (a stream cut
  // short or corrupt is CURLE_BAD_CONTENT_ENCODING: broken, as a body cut short is).
  // A libcurl without zstd would ask for it all the same and then fail every reply: not asked there.
  static const bool decodes_zstd = (curl_version_info(CURLVERSION_NOW)->features & CURL_VERSION_ZSTD) != 0;
  if (request.method == "GET" && decodes_zstd) curl_easy_setopt(e, CURLOPT_ACCEPT_ENCODING, "zstd");
  if (request.method == "PUT") {
    curl_easy_setopt(e, CURLOPT_UPLOAD, 1L);
    curl_easy_setopt(e, CURLOPT_INFILESIZE_LARGE, curl_off_t(request.body_bytes));
    curl_easy_setopt(e, CURLOPT_READFUNCTION, on_read);
    curl_easy_setopt(e, CURLOPT_READDATA, &t);
  }
  // The multi interface, polled in slices of 0.1 s: a stop request is seen while the server is silent.
  curl_multi_add_handle(multi.get(), e);
  CURLcode result = CURLE_OK;
  for (int running = 1; running;) {
    if (curl_multi_perform(multi.get(), &running) != CURLM_OK) break;
    if (running) {
      if (options_.stop && *options_.stop) {
        t.stopped = true;
        break;
      }
      curl_multi_poll(multi.get(), nullptr, 0, 100, nullptr);
    }
  }
  int left = 0;
  bool done = false;
  while (CURLMsg* m = curl_multi_info_read(multi.get(), &left))
    if (m->msg == CURLMSG_DONE) result = m->data.result, done = true;
  curl_multi_remove_handle(multi.get(), e);
  if (t.thrown) std::rethrow_exception(t.thrown);
  if (t.stopped) throw Stopped();
  HttpReply reply;
  long status = 0;
  curl_easy_getinfo(e, CURLINFO_RESPONSE_CODE, &status);
  reply.status = int(status);
  if (t.stalled)
    throw HttpFailure(concat(request.method, " ", request.path.substr(0, 15), "...: no answer for ",
                             format_double(double(options_.timeout.count()) / 1000), " s (--cache-timeout)"));
  if (!done) throw HttpFailure(concat(request.method, " ", request.path.substr(0, 15), "... did not finish"));
  if (result != CURLE_OK) {
    const std::string why = *error ? error : curl_easy_strerror(result);
    // An answer, then a break (a body cut short): the caller decides what that reply is worth.
    if (status > 0 && (result == CURLE_PARTIAL_FILE || result == CURLE_RECV_ERROR || result == CURLE_SEND_ERROR ||
                       result == CURLE_BAD_CONTENT_ENCODING)) {
      reply.broken = why;
      return reply;
    }
    const std::string host = url_part_of(url_.base);
    switch (result) {
      case CURLE_COULDNT_RESOLVE_HOST: throw HttpFailure(concat("cannot find host ", host, ": ", why));
      case CURLE_COULDNT_CONNECT: {
        long os_errno = 0;
        curl_easy_getinfo(e, CURLINFO_OS_ERRNO, &os_errno);
        throw HttpFailure(concat("cannot connect to ", host, ": ", os_errno ? std::strerror(int(os_errno)) : why));
      }
      case CURLE_OPERATION_TIMEDOUT:
        throw HttpFailure(concat("cannot connect to ", host, ": no answer in ",
                                 format_double(double(options_.timeout.count()) / 1000), " s (--cache-timeout)"));
      case CURLE_PEER_FAILED_VERIFICATION:
      case CURLE_SSL_CONNECT_ERROR:
      case CURLE_SSL_CACERT_BADFILE:
        throw HttpFailure(concat("TLS with ", host, " failed: ", why,
                                 " (give the server's certificate authority with --cache-ca or SSL_CERT_FILE)"));
      default: throw HttpFailure(concat(request.method, " ", request.path.substr(0, 15), "...: ", why));
    }
  }
  curl_off_t length = -1;
  if (curl_easy_getinfo(e, CURLINFO_CONTENT_LENGTH_DOWNLOAD_T, &length) == CURLE_OK && length >= 0)
    reply.content_length = std::uint64_t(length);
  char* type = nullptr;
  if (curl_easy_getinfo(e, CURLINFO_CONTENT_TYPE, &type) == CURLE_OK && type) reply.content_type = lower(type);
  return reply;
}

}  // namespace kiln::cache
