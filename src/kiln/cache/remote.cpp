#include "kiln/cache/remote.h"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <utility>

#include <nlohmann/json.hpp>

#include "kiln/core/descriptor.h"
#include "kiln/core/error.h"
#include "kiln/core/hash.h"
#include "kiln/core/text.h"

namespace kiln::cache {

namespace fs = std::filesystem;

namespace {

// The protobuf wire format, as far as ActionResult needs it: field numbers from
// build/bazel/remote/execution/v2/remote_execution.proto.
constexpr int kActionResultOutputFiles = 2, kOutputFilePath = 1, kOutputFileDigest = 2, kDigestHash = 1,
              kDigestSizeBytes = 2;
enum WireType { Varint = 0, Fixed64 = 1, Length = 2, Fixed32 = 5 };
// An entry names a few files: a reply longer than this is not one.
constexpr std::size_t kMaxEntryBytes = std::size_t(4) << 20;

void put_varint(std::string& out, std::uint64_t v) {
  for (; v >= 0x80; v >>= 7) out += char((v & 0x7f) | 0x80);
  out += char(v);
}

void put_field(std::string& out, int field, std::string_view bytes) {
  put_varint(out, std::uint64_t(field) << 3 | Length);
  put_varint(out, bytes.size());
  out += bytes;
}

class WireReader {  // the fields of one message; ok() false once it is malformed
 public:
  explicit WireReader(std::string_view bytes) : rest_(bytes) {}
  bool next(int& field, int& type, std::uint64_t& number, std::string_view& bytes) {
    if (rest_.empty() || !ok_) return false;
    std::uint64_t tag = 0;
    if (!varint(tag)) return ok_ = false;
    field = int(tag >> 3), type = int(tag & 7);
    switch (type) {
      case Varint: return ok_ = varint(number);
      case Fixed64:
      case Fixed32: {
        const std::size_t n = type == Fixed64 ? 8 : 4;
        if (rest_.size() < n) return ok_ = false;
        rest_.remove_prefix(n);
        return true;
      }
      case Length: {
        std::uint64_t n = 0;
        if (!varint(n) || n > rest_.size()) return ok_ = false;
        bytes = rest_.substr(0, std::size_t(n));
        rest_.remove_prefix(std::size_t(n));
        return true;
      }
      default: return ok_ = false;
    }
  }
  bool ok() const { return ok_; }

 private:
  bool varint(std::uint64_t& v) {
    v = 0;
    for (int shift = 0; shift < 64 && !rest_.empty(); shift += 7) {
      const auto byte = static_cast<unsigned char>(rest_.front());
      rest_.remove_prefix(1);
      v |= std::uint64_t(byte & 0x7f) << shift;
      if (!(byte & 0x80)) return true;
    }
    return false;
  }
  std::string_view rest_;
  bool ok_ = true;
};

bool is_sha256(std::string_view s) {
  return s.size() == 64 && std::all_of(s.begin(), s.end(),
                                       [](char c) { return std::isdigit((unsigned char)c) || (c >= 'a' && c <= 'f'); });
}

// A file read in pieces for a PUT's body; what goes wrong is an Error (kiln's, not the server's).
class Source {
 public:
  explicit Source(const fs::path& path) : path_(path), fd_(::open(path.c_str(), O_RDONLY | O_CLOEXEC)) {
    if (fd_.get() < 0)
      throw Error(ExitCode::IoError, concat("cannot read ", path.string(), ": ", std::strerror(errno)));
  }
  std::size_t read(char* to, std::size_t most) {
    for (;;) {
      const ssize_t n = ::read(fd_.get(), to, most);
      if (n < 0 && errno == EINTR) continue;
      if (n < 0) throw Error(ExitCode::IoError, concat("cannot read ", path_.string(), ": ", std::strerror(errno)));
      if (n == 0) throw Error(ExitCode::IoError, concat(path_.string(), " became shorter while it was sent"));
      return std::size_t(n);
    }
  }

 private:
  fs::path path_;
  Descriptor fd_;
};

}  // namespace

std::string encode_action_result(const std::vector<Digest>& files, const std::vector<std::string>& paths) {
  std::string message;
  for (std::size_t i = 0; i < files.size(); ++i) {
    std::string digest, output_file;
    put_field(digest, kDigestHash, files[i].sha256);
    put_varint(digest, kDigestSizeBytes << 3 | Varint);
    put_varint(digest, files[i].bytes);
    put_field(output_file, kOutputFilePath, paths[i]);
    put_field(output_file, kOutputFileDigest, digest);
    put_field(message, kActionResultOutputFiles, output_file);
  }
  return message;
}

std::vector<Digest> decode_action_result(std::string_view message) {
  std::vector<Digest> files;
  WireReader result(message);
  int field = 0, type = 0;
  std::uint64_t number = 0;
  std::string_view bytes;
  while (result.next(field, type, number, bytes)) {
    if (field != kActionResultOutputFiles || type != Length) continue;  // exit code, stdout...: not kiln's
    WireReader output_file(bytes);
    Digest d;
    bool has_digest = false;
    while (output_file.next(field, type, number, bytes)) {
      if (field != kOutputFileDigest || type != Length) continue;
      WireReader digest(bytes);
      has_digest = true;
      while (digest.next(field, type, number, bytes)) {
        if (field == kDigestHash && type == Length) d.sha256 = std::string(bytes);
        if (field == kDigestSizeBytes && type == Varint) d.bytes = number;
      }
      if (!digest.ok()) return {};
    }
    if (!output_file.ok() || !has_digest || !is_sha256(d.sha256)) return {};
    files.push_back(d);
  }
  return result.ok() ? files : std::vector<Digest>{};
}

Remote::Remote(Url url, const Log& log, HttpOptions options) : http_(std::move(url), std::move(options)), log_(log) {}

void Remote::mark_corrupt(const std::string& key) {
  std::lock_guard lock(warned_);
  corrupt_.insert(key);
}

bool Remote::corrupt(const std::string& key) {
  std::lock_guard lock(warned_);
  return corrupt_.count(key) > 0;
}

void Remote::give_up(bool writes_only, const std::string& why) {
  std::lock_guard lock(warned_);
  std::atomic<bool>& flag = writes_only ? writes_ : reads_;
  if (!flag.exchange(false)) return;
  log_.warn(concat("cache ", shown(), ": ", why, "; going on without ", writes_only ? "storing there" : "it",
                   " for this bake"));
}

std::vector<Digest> Remote::entry(const std::string& key) {
  if (!reads()) return {};
  std::string message, content_type;
  try {
    const HttpReply reply =
        http_.exchange({.method = "GET", .path = "ac/" + key}, [&](const char* data, std::size_t n) {
          if (message.size() + n > kMaxEntryBytes)
            throw HttpFailure(concat("GET ac/", key.substr(0, 12), "... sent over ", kMaxEntryBytes >> 20,
                                     " MiB: not a cache entry"));
          message.append(data, n);
        });
    content_type = reply.content_type;
    const int status = reply.status;
    if (status == 404) return {};
    if (!reply.broken.empty()) {  // answered, then cut short: this entry's miss, not the server's end
      mark_corrupt(key);
      log_.warn(concat("cache ", shown(), ": entry ", key.substr(0, 12), "... came cut short (", reply.broken,
                       "); baking it again"));
      return {};
    }
    if (status != 200) {
      give_up(false, concat("GET ac/", key.substr(0, 12), "... answered ", status));
      return {};
    }
  } catch (const HttpFailure& e) {
    give_up(false, e.what());
    return {};
  }
  std::vector<Digest> files = decode_action_result(message);
  if (!files.empty()) return files;
  // A web page (at a wrong prefix, or a proxy's error page sent as 200) is not a cache: it is not
  // asked again. Anything else is a broken entry (cut short, overwritten; nginx may call it
  // text/plain), baked and put again whole.
  if (content_type.rfind("text/html", 0) != 0 && content_type.rfind("application/xhtml", 0) != 0) {
    mark_corrupt(key);
    log_.warn(concat("cache ", shown(), ": entry ", key.substr(0, 12), "... is broken (", message.size(),
                     " bytes that are no whole ActionResult); baking it again"));
  } else {
    give_up(false, concat("GET ac/", key.substr(0, 12), "... answered 200 with ", message.size(),
                          " bytes that are not an ActionResult naming SHA-256 digests (is the URL a cache's?)"));
  }
  return files;
}

RemoteStatus Remote::status() {
  RemoteStatus r;
  const auto start = std::chrono::steady_clock::now();
  try {
    // The empty file: every cache can say whether it holds it (bazel-remote always does).
    const HttpReply head = http_.exchange(
        {.method = "HEAD", .path = "cas/e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855"});
    r.ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
    r.answers = head.status == 200 || head.status == 404;
    if (!r.answers) r.why = concat("HEAD cas/... answered ", head.status);
  } catch (const HttpFailure& e) {
    r.why = e.what();
    return r;
  }
  // bazel-remote's figures, at the server's root (the prefix is its instance name).
  try {
    std::string body;
    const std::string base = http_.url().base, root = base.substr(0, base.find('/', base.find("://") + 3));
    HttpOptions root_options = http_.options();  // its CA file and stop flag, a shorter wait
    root_options.timeout = std::min(root_options.timeout, std::chrono::milliseconds(3000));
    HttpClient at_root(parse_url(root, "the server's root"), root_options);
    const HttpReply got = at_root.exchange({.method = "GET", .path = "status"}, [&](const char* d, std::size_t n) {
      if (body.size() + n > 65536) throw HttpFailure("a long reply: not bazel-remote's status");
      body.append(d, n);
    });
    const auto j = nlohmann::json::parse(body, nullptr, false);
    if (got.status == 200 && j.is_object() && j.contains("CurrSize") && j.contains("MaxSize")) {
      r.bytes = j.value("UncompressedSize", j.value("CurrSize", std::uint64_t(0)));
      r.max_bytes = j.value("MaxSize", std::uint64_t(0));
      if (j.contains("NumFiles")) r.files = j.value("NumFiles", std::uint64_t(0));
    }
  } catch (const std::exception&) {  // not bazel-remote, or it does not say: nothing more to show
  }
  return r;
}

bool Remote::holds(const Digest& file) {
  if (!reads()) return false;
  try {
    const HttpReply reply = http_.exchange({.method = "HEAD", .path = "cas/" + file.sha256});
    const int status = reply.status;
    // A copy of another size (cut short on the server) is not held: it is put again, whole.
    if (status == 200) return !reply.content_length || *reply.content_length == file.bytes;
    // 405, 501: a server without HEAD, whose GET and PUT may work: not known to hold it.
    if (status == 404 || status == 405 || status == 501) return false;
    give_up(false, concat("HEAD cas/", file.sha256.substr(0, 12), "... answered ", status));
  } catch (const HttpFailure& e) {
    give_up(false, e.what());
  }
  return false;
}

bool Remote::download(const std::string& key, const Digest& file, const fs::path& to, const fs::path* also) {
  if (!reads()) return false;
  // Each file's bytes are written in pieces of up to kWriteChunk: libcurl hands them over in 16 KiB
  // or less (decoded zstd in smaller ones still), one write(2) each to two files otherwise; 256 KiB
  // is few writes, and little memory to fault in per file.
  constexpr std::size_t kWriteChunk = std::size_t(256) << 10;
  struct Target {
    const fs::path* path;
    Descriptor fd;
    int write_errno = 0;
    void write_all(const char* data, std::size_t n) {
      for (std::size_t done = 0; write_errno == 0 && done < n;) {
        const ssize_t w = ::write(fd.get(), data + done, n - done);
        if (w < 0 && errno == EINTR) continue;
        if (w <= 0) write_errno = w < 0 ? errno : ENOSPC;
        done += w > 0 ? std::size_t(w) : 0;
      }
    }
  };
  std::string pending;  // bytes received, not yet written
  std::vector<Target> targets;
  const auto flush = [&] {
    for (Target& t : targets) t.write_all(pending.data(), pending.size());
    pending.clear();
  };
  targets.reserve(2);
  pending.reserve(kWriteChunk + (std::size_t(64) << 10));  // a piece, and what one callback may add
  for (const fs::path* p : {&to, also}) {
    if (!p) continue;
    Descriptor fd(::open(p->c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644));
    if (fd.get() < 0) throw WriteFailure(*p, concat("cannot write ", p->string(), ": ", std::strerror(errno)));
    targets.push_back({p, std::move(fd)});
  }
  Sha256 sha;
  std::uint64_t bytes = 0;
  int status = 0;
  bool too_long = false;
  std::string broken;
  try {
    const HttpReply reply =
        http_.exchange({.method = "GET", .path = "cas/" + file.sha256}, [&](const char* data, std::size_t n) {
          sha.update(data, n);
          bytes += n;
          if (bytes > file.bytes) {  // never more on the disk than the file is
            too_long = true;
            throw HttpFailure("longer than its digest says");
          }
          pending.append(data, n);
          if (pending.size() >= kWriteChunk) flush();
        });
    status = reply.status;
    broken = reply.broken;
  } catch (const HttpFailure& e) {
    if (!too_long) {
      give_up(false, e.what());
      return false;
    }
  }
  flush();
  for (Target& t : targets) {
    if (::close(t.fd.release()) != 0 && t.write_errno == 0) t.write_errno = errno;  // NFS reports them at close
    if (t.write_errno != 0)
      throw WriteFailure(*t.path, concat("cannot write ", t.path->string(), ": ", std::strerror(t.write_errno)));
  }
  if (too_long) {  // the exchange was cut off by us, so it has no status: the server's copy is bad
    mark_corrupt(key);
    log_.warn(concat("cache ", shown(), ": cas/", file.sha256.substr(0, 12), "... came as more than ", file.bytes,
                     " bytes (a corrupt copy on the server); baking it again"));
    return false;
  }
  if (status == 404) return false;         // evicted since its entry was put
  if (status == 200 && !broken.empty()) {  // bazel-remote cuts a blob short whose stored copy fails its check
    mark_corrupt(key);
    log_.warn(concat("cache ", shown(), ": cas/", file.sha256.substr(0, 12), "... came cut short after ", bytes, " of ",
                     file.bytes, " bytes (", broken, "; a corrupt copy on the server?); baking it again"));
    return false;
  }
  if (status != 200) {
    give_up(false, concat("GET cas/", file.sha256.substr(0, 12), "... answered ", status));
    return false;
  }
  if (const std::string got = sha.hex(); got != file.sha256 || bytes != file.bytes) {
    mark_corrupt(key);
    log_.warn(concat("cache ", shown(), ": cas/", file.sha256.substr(0, 12), "... came as ", bytes,
                     " bytes hashing to ", got.substr(0, 12), "..., not ", file.bytes, " to ",
                     file.sha256.substr(0, 12),
                     "... (a corrupt copy on the server, or one cut short); baking it again"));
    return false;
  }
  return true;
}

bool Remote::upload(const std::string& key, const std::string& name, const std::vector<Digest>& files,
                    const std::vector<fs::path>& sources, const std::vector<std::string>& paths) {
  auto put = [&](const std::string& path, std::uint64_t bytes,
                 const std::function<std::size_t(char*, std::size_t)>& body) {
    const HttpReply reply = http_.exchange({.method = "PUT", .path = path, .body_bytes = bytes, .body = body});
    const int status = reply.status;
    if (status / 100 == 2 && reply.broken.empty()) {
      log_.verbose(concat("cache ", shown(), ": put ", path.substr(0, 16), "... (", human_bytes(double(bytes)), ")"));
      return true;
    }
    // Too large for this server (bazel-remote's --max_blob_size answers 400; others 413), or an
    // entry it will not take: this entry is not stored there; the others still are.
    if (status == 400 || status == 413 || !reply.broken.empty()) {
      log_.warn(
          concat("cache ", shown(), ": ", name, " not stored there: PUT ", path.substr(0, 16), "... (",
                 human_bytes(double(bytes)), ") ",
                 reply.broken.empty()
                     ? concat("answered ", status,
                              status == 413 || path.rfind("cas/", 0) == 0 ? " (over the server's size limit?)" : "")
                     : concat("broke off (", reply.broken, ")")));
      return false;
    }
    give_up(true, concat("PUT ", path.substr(0, 15), "... answered ", status));
    return false;
  };
  const bool put_whole = corrupt(key);
  try {
    for (std::size_t i = 0; i < files.size() && writes(); ++i) {
      if (!put_whole && holds(files[i])) continue;  // identical bytes, from another entry or machine
      if (!reads()) return false;
      Source source(sources[i]);
      if (!put("cas/" + files[i].sha256, files[i].bytes, [&](char* to, std::size_t n) { return source.read(to, n); }))
        return false;
    }
    if (!writes()) return false;
    const std::string message = encode_action_result(files, paths);
    std::size_t sent = 0;
    return put("ac/" + key, message.size(), [&](char* to, std::size_t n) {
      const std::size_t k = std::min(n, message.size() - sent);
      std::copy_n(message.data() + sent, k, to);
      sent += k;
      return k;
    });
  } catch (const HttpFailure& e) {
    give_up(false, e.what());
  } catch (const Stopped&) {           // the bake was stopped: nothing to say
  } catch (const std::exception& e) {  // here, not the server's: a file that cannot be read
    log_.warn(concat("cache ", shown(), ": not stored there: ", e.what()));
  }
  return false;
}

}  // namespace kiln::cache
