#include "kiln/plan/output_log.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <fstream>
#include <sstream>

#include "kiln/core/error.h"
#include "kiln/core/hash.h"
#include "kiln/core/log.h"
#include "kiln/core/temporary.h"
#include "kiln/core/text.h"

namespace kiln::plan {

namespace fs = std::filesystem;

namespace {

constexpr const char* kHeader = "# kiln output log 1: XXH3-128 digest, bytes, mtime (ns), file name\n";
constexpr const char* kRemoved = "removed ";  // then the file name: its record ends
constexpr const char* kDamaged = "damaged ";  // then the file name: kiln verify found it damaged
// Compacted once it holds this much and at least twice as many records as files.
constexpr std::uint64_t kCompactBytes = 256 << 10;

std::int64_t mtime_ns(const struct stat& st) {
  return std::int64_t(st.st_mtim.tv_sec) * 1000000000 + st.st_mtim.tv_nsec;
}

std::string record_line(const std::string& name, const OutputRecord& r) {
  return concat(r.digest, " ", r.size, " ", r.mtime_ns, " ", name, "\n", r.damaged ? concat(kDamaged, name, "\n") : "");
}

// Records in log order; a line that does not parse (a record cut short by a crash) is passed over.
std::map<std::string, OutputRecord> parse_log(const std::string& text, std::size_t* records = nullptr) {
  std::map<std::string, OutputRecord> out;
  std::size_t count = 0;
  for (std::size_t at = 0; at < text.size();) {
    const std::size_t end = text.find('\n', at);
    if (end == std::string::npos) break;  // no newline: an append still under way, or cut short
    const std::string line = text.substr(at, end - at);
    at = end + 1;
    if (line.empty() || line[0] == '#') continue;
    if (line.rfind(kRemoved, 0) == 0) {
      out.erase(line.substr(std::strlen(kRemoved)));
      ++count;
      continue;
    }
    if (line.rfind(kDamaged, 0) == 0) {
      if (const auto it = out.find(line.substr(std::strlen(kDamaged))); it != out.end()) it->second.damaged = true;
      ++count;
      continue;
    }
    std::istringstream in(line);
    OutputRecord r;
    if (!(in >> r.digest >> r.size >> r.mtime_ns) || r.digest.size() != 32 || in.get() != ' ') continue;
    std::string name;
    std::getline(in, name);
    if (name.empty() || name.find('/') != std::string::npos) continue;
    out[name] = r;
    ++count;
  }
  if (records) *records = count;
  return out;
}

std::string read_all(int fd) {
  std::string text;
  char chunk[1 << 16];
  for (off_t at = 0;;) {
    const ssize_t n = ::pread(fd, chunk, sizeof chunk, at);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) break;
    text.append(chunk, std::size_t(n));
    at += n;
  }
  return text;
}

// An open log, locked for writing; its descriptor is the file the path names now (a kiln that
// compacted it meanwhile renamed a new file over the one this one waited on).
class LockedLog {
 public:
  explicit LockedLog(const fs::path& path) : path_(path) {
    for (;;) {
      fd_ = ::open(path.c_str(), O_RDWR | O_APPEND | O_CREAT | O_CLOEXEC, 0644);
      if (fd_ < 0) fail("cannot open");
      struct flock lock {};
      lock.l_type = F_WRLCK;
      lock.l_whence = SEEK_SET;
      while (::fcntl(fd_, F_OFD_SETLKW, &lock) != 0)
        if (errno != EINTR) fail("cannot lock");
      struct stat held {
      }, named{};
      if (::fstat(fd_, &held) == 0 && ::stat(path.c_str(), &named) == 0 && held.st_ino == named.st_ino &&
          held.st_dev == named.st_dev)
        return;
      ::close(fd_);  // replaced while this one waited: lock the new one
    }
  }
  ~LockedLog() {
    if (fd_ >= 0) ::close(fd_);
  }
  LockedLog(const LockedLog&) = delete;
  LockedLog& operator=(const LockedLog&) = delete;
  int fd() const { return fd_; }
  [[noreturn]] void fail(const char* what) const {
    const std::string why = std::strerror(errno);
    throw Error(ExitCode::IoError, concat(what, " ", path_.string(), ": ", why));
  }

 private:
  fs::path path_;
  int fd_ = -1;
};

void write_all(const LockedLog& log, const std::string& text) {
  for (std::size_t done = 0; done < text.size();) {
    const ssize_t n = ::write(log.fd(), text.data() + done, text.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) log.fail("cannot write");
    done += std::size_t(n);
  }
}

// One record per file that is still there, through a temporary renamed over the log (the lock held).
void compact(const LockedLog& log, const fs::path& path) {
  std::size_t records = 0;
  const std::string text = read_all(log.fd());
  if (text.size() < kCompactBytes) return;
  const auto live = parse_log(text, &records);
  if (records < 2 * live.size()) return;
  std::string kept = kHeader;
  std::error_code ec;
  for (const auto& [name, r] : live)
    if (fs::is_regular_file(path.parent_path() / name, ec)) kept += record_line(name, r);
  write_text_file(path, kept, concat("the output log ", path.string()));
}

// Appends `line` under the log's lock, then compacts the log where it is due.
void append(const fs::path& log_path, std::string line) {
  LockedLog log(log_path);
  struct stat held {};
  char last = '\n';  // a record a crash cut short ends without one: this one starts a line of its own
  if (::fstat(log.fd(), &held) == 0 && held.st_size > 0 && ::pread(log.fd(), &last, 1, held.st_size - 1) == 1 &&
      last != '\n')
    line = "\n" + line;
  if (held.st_size == 0) line = kHeader + line;
  write_all(log, line);
  compact(log, log_path);
}

}  // namespace

const EnumTable<OutputState>& output_states() {
  static const EnumTable<OutputState> table = {{"intact", OutputState::Intact},
                                               {"damaged", OutputState::Changed},
                                               {"unrecorded", OutputState::Unrecorded},
                                               {"missing", OutputState::Missing}};
  return table;
}

std::map<std::string, OutputRecord> read_output_log(const fs::path& dir) {
  // A log that cannot be read (unreadable, or a folder in its place) vouches for nothing: its
  // outputs are unrecorded, and baked again.
  std::error_code ec;
  if (!fs::is_regular_file(dir / kOutputLogName, ec)) return {};
  std::ifstream in(dir / kOutputLogName, std::ios::binary);
  if (!in) return {};
  std::string text;
  try {
    text.assign(std::istreambuf_iterator<char>(in), {});
  } catch (const std::exception&) {
    return {};
  }
  return parse_log(text);
}

const std::map<std::string, OutputRecord>& OutputLogs::folder(const fs::path& dir) {
  auto it = folders_.find(dir);
  if (it == folders_.end()) it = folders_.emplace(dir, read_output_log(dir)).first;
  return it->second;
}

OutputCheck OutputLogs::check(const fs::path& file, bool always_hash) {
  OutputCheck c;
  struct stat st {};
  if (::stat(file.c_str(), &st) != 0 || !S_ISREG(st.st_mode)) {
    c.reason = concat("missing ", file.string());
    c.why = "no such file";
    return c;
  }
  const fs::path path = fs::absolute(file).lexically_normal();
  const auto& records = folder(path.parent_path());
  const auto it = records.find(path.filename().string());
  if (it == records.end()) {
    c.state = OutputState::Unrecorded;
    c.why = concat("no record of its content in ", kOutputLogName,
                   " (written by another tool or an older kiln, or the log was not kept)");
    c.reason = concat(file.string(), ": ", c.why);
    return c;
  }
  const OutputRecord& r = it->second;
  const bool same_stat = std::uint64_t(st.st_size) == r.size && mtime_ns(st) == r.mtime_ns;
  if (same_stat && !always_hash && !r.damaged) {
    c.state = OutputState::Intact;
    return c;
  }
  std::string digest;
  try {
    digest = std::uint64_t(st.st_size) == r.size ? hash_file(file.string()) : "";
  } catch (const Error& e) {
    c.state = OutputState::Changed;
    c.why = concat("its content cannot be read (", e.what(), ")");
    c.reason = concat(file.string(), ": ", c.why);
    return c;
  }
  if (digest == r.digest) {
    c.state = OutputState::Intact;
    c.refreshed = !same_stat || r.damaged;  // (put back as it was written: its mark ends)
    return c;
  }
  c.state = OutputState::Changed;
  c.why = std::uint64_t(st.st_size) == r.size
              ? "its content changed since kiln wrote it"
              : concat("its content changed since kiln wrote it (", st.st_size, " bytes, ", r.size, " when written)");
  if (r.damaged && same_stat) c.why += " (found by kiln verify)";
  c.reason = concat(file.string(), ": ", c.why);
  return c;
}

void record_output(const fs::path& file) {
  const fs::path path = fs::absolute(file).lexically_normal();
  const std::string name = path.filename().string();
  if (name.find('\n') != std::string::npos) return;  // no record can hold it: it stays unrecorded
  OutputRecord r;
  r.digest = hash_file(path.string());
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0)
    throw Error(ExitCode::IoError, concat("cannot stat ", path.string(), ": ", std::strerror(errno)));
  r.size = std::uint64_t(st.st_size);
  r.mtime_ns = mtime_ns(st);
  append(path.parent_path() / kOutputLogName, record_line(name, r));
}

void record_output_or_warn(const fs::path& file, const Log& log) {
  try {
    record_output(file);
  } catch (const Error& e) {
    log.warn(concat("cannot record ", file.string(), " in its folder's ", kOutputLogName, " (", e.what(),
                    "): the next bake cannot tell it is intact and bakes it again"));
  }
}

namespace {

// Appends "WORD NAME" about `file` to its folder's log, where there is a log: a record to end or mark.
void append_about(const fs::path& file, const char* word) {
  const fs::path path = fs::absolute(file).lexically_normal();
  const std::string name = path.filename().string();
  std::error_code ec;
  if (name.find('\n') != std::string::npos || !fs::exists(path.parent_path() / kOutputLogName, ec)) return;
  append(path.parent_path() / kOutputLogName, concat(word, name, "\n"));
}

}  // namespace

void forget_output(const fs::path& file) { append_about(file, kRemoved); }

void mark_damaged(const fs::path& file) { append_about(file, kDamaged); }

}  // namespace kiln::plan
