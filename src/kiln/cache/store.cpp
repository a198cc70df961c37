#include "kiln/cache/store.h"

#include <fcntl.h>
#include <linux/fs.h>
#include <sys/ioctl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <fstream>
#include <map>
#include <sstream>
#include <utility>

#include "kiln/core/descriptor.h"
#include "kiln/core/error.h"
#include "kiln/core/hash.h"
#include "kiln/core/temporary.h"
#include "kiln/core/text.h"

namespace kiln::cache {

namespace fs = std::filesystem;

namespace {

constexpr const char* kEntryHeader = "kiln-cache 1";
// A stored file that no entry names yet may be one another process is about to name: it is
// removed as an orphan only once this old.
constexpr auto kOrphanAge = std::chrono::minutes(1);
// Past this size the log's lines are summed into a few (lookups that land meanwhile may be lost:
// the hit rate is approximate, as it is on NFS, where appends are not atomic across clients).
constexpr std::uintmax_t kLogCompactBytes = std::uintmax_t{256} * 1024;
constexpr const char* kLogWords[] = {"miss", "hit", "remote"};  // by Found

Error io_error(const std::string& what, const fs::path& path) {
  return Error(ExitCode::IoError, concat(what, " ", path.string(), ": ", std::strerror(errno)));
}

// A stored file that could not be read: gone (another kiln's prune) or broken. A miss, not an error.
struct Unreadable : Error {
  explicit Unreadable(const fs::path& path) : Error(io_error("cannot read", path)) {}
};

struct Copied {
  std::string sha256;
  std::uint64_t bytes = 0;
};

// Hashes the bytes of `from` and, where `to` is given, copies them to a new file there (a
// copy-on-write clone where the file system makes them, else bytes): one read of the data.
Copied read_hashing(const fs::path& from, const fs::path* to = nullptr) {
  Descriptor in(::open(from.c_str(), O_RDONLY | O_CLOEXEC));
  if (in.get() < 0) throw Unreadable(from);
  Descriptor out(to ? ::open(to->c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644) : -1);
  if (to && out.get() < 0) throw io_error("cannot write", *to);
  const bool write = to && ::ioctl(out.get(), FICLONE, in.get()) != 0;
  std::vector<char> chunk(std::size_t(4) << 20);
  Sha256 sha;
  Copied c;
  for (;;) {
    const ssize_t n = ::read(in.get(), chunk.data(), chunk.size());
    if (n == 0) break;
    if (n < 0) {
      if (errno == EINTR) continue;
      throw Unreadable(from);
    }
    sha.update(chunk.data(), std::size_t(n));
    c.bytes += std::uint64_t(n);
    for (ssize_t done = 0; write && done < n;) {
      const ssize_t w = ::write(out.get(), chunk.data() + done, std::size_t(n - done));
      if (w < 0 && errno == EINTR) continue;
      if (w < 0) throw io_error("cannot write", *to);
      done += w;
    }
  }
  if (to && ::close(out.release()) != 0) throw io_error("cannot write", *to);  // NFS reports write errors at close
  c.sha256 = sha.hex();
  return c;
}

// An entry's files, or empty where it is not a whole entry of this format.
std::vector<Digest> read_entry(const fs::path& path) {
  std::ifstream in(path);
  std::string line;
  if (!std::getline(in, line) || line != kEntryHeader) return {};
  std::vector<Digest> files;
  while (std::getline(in, line)) {
    std::istringstream fields(line);
    Digest f;
    if (!(fields >> f.sha256 >> f.bytes) || f.sha256.size() != 64) return {};
    files.push_back(f);
  }
  return files;
}

// An entry's text, as read_entry() reads it.
std::string entry_text(const std::vector<Digest>& files) {
  std::string text = concat(kEntryHeader, "\n");
  for (const Digest& f : files) text += concat(f.sha256, " ", f.bytes, "\n");
  return text;
}

// Adds the log's counts to `s`: lines "hit", "remote", "miss", or "hit N" where it was summed.
// False where it has no line (unreadable, or not there yet).
bool read_log(const fs::path& path, Stats& s) {
  std::ifstream log(path);
  bool any = false;
  for (std::string line; std::getline(log, line);) {
    std::istringstream words(line);
    std::string word;
    std::uint64_t n = 1;
    if (!(words >> word)) continue;
    words >> n;
    any = true;
    if (word == "miss")
      s.misses += n;
    else if (word == "hit" || word == "remote")
      s.hits += n;
    if (word == "remote") s.remote_hits += n;
  }
  return any;
}

bool is_hex_name(const fs::path& p, std::size_t length) {
  const std::string n = p.filename().string();
  return n.size() == length && std::all_of(n.begin(), n.end(), [](char c) { return std::isxdigit(c); });
}

}  // namespace

Store::Store(fs::path dir, std::uint64_t max_bytes, const Log& log, const std::string& remote, HttpOptions http)
    : dir_(fs::absolute(std::move(dir)).lexically_normal()), max_bytes_(max_bytes), log_(log), stop_(http.stop) {
  if (!remote.empty())
    remote_ = std::make_unique<Remote>(parse_url(remote, concat("--cache ", redact_url(remote))), log, http);
}

Store::~Store() { finish(); }

void Store::finish() {
  {
    std::lock_guard lock(uploads_lock_);
    closing_ = true;
  }
  uploads_ready_.notify_all();
  if (uploader_.joinable()) uploader_.join();
}

const std::string& Store::remote() const {
  static const std::string none;
  return remote_ ? remote_->shown() : none;
}

fs::path Store::blob_path(const std::string& sha256) const { return dir_ / "cas" / sha256.substr(0, 2) / sha256; }

fs::path Store::entry_path(const std::string& key) const { return dir_ / "ac" / key.substr(0, 2) / key; }

void Store::count(Found found) const {
  // One short O_APPEND write per lookup: lines from many processes do not interleave.
  std::error_code ec;
  fs::create_directories(dir_, ec);
  const fs::path path = dir_ / "log";
  const int fd = ::open(path.c_str(), O_WRONLY | O_APPEND | O_CREAT | O_CLOEXEC, 0644);
  if (fd < 0) return;
  const std::string line = concat(kLogWords[int(found)], "\n");
  [[maybe_unused]] const ssize_t n = ::write(fd, line.data(), line.size());
  struct stat st {};
  const bool compact = ::fstat(fd, &st) == 0 && std::uintmax_t(st.st_size) > kLogCompactBytes;
  ::close(fd);
  if (!compact) return;
  Stats s;
  if (!read_log(path, s)) return;  // unreadable just now: compacting would lose the counts
  try {
    write_text_file(path, concat("hit ", s.hits - s.remote_hits, "\nremote ", s.remote_hits, "\nmiss ", s.misses, "\n"),
                    "cache log");
  } catch (const Error&) {  // another kiln compacting it at the same moment
  }
}

bool Store::fetch_here(const std::string& key, const std::vector<fs::path>& destinations) {
  const fs::path entry = entry_path(key);
  const std::vector<Digest> files = read_entry(entry);
  if (files.empty() || files.size() != destinations.size()) {
    return false;
  }
  std::vector<std::unique_ptr<TemporaryFile>> copies;
  for (std::size_t i = 0; i < files.size(); ++i) {
    const fs::path blob = blob_path(files[i].sha256);
    std::error_code ec;
    if (!fs::is_regular_file(blob, ec)) {  // evicted under it, or an entry another process is still storing
      log_.warn(concat("cache ", dir_.string(), ": entry ", key.substr(0, 12), "... lacks ", blob.string()));
      return false;
    }
    prepare_output_folder(destinations[i]);
    copies.push_back(std::make_unique<TemporaryFile>(destinations[i]));
    Copied c;
    try {
      c = read_hashing(blob, &copies.back()->path());
    } catch (const Unreadable& e) {  // removed under us by another kiln's prune, or unreadable
      log_.warn(concat("cache ", dir_.string(), ": ", e.what(), "; baking it again"));
      return false;
    }
    if (c.sha256 != files[i].sha256 || c.bytes != files[i].bytes) {
      log_.warn(concat(
          "cache ", dir_.string(), ": ", blob.string(), " is corrupt (", c.bytes, " bytes hashing to ",
          c.sha256.substr(0, 12), "..., not ", files[i].bytes, " to ", files[i].sha256.substr(0, 12), "...); removed",
          remote_ ? "; the entry is fetched from the server or baked again" : ", and the entry is baked again"));
      fs::remove(blob, ec);
      fs::remove(entry, ec);
      return false;
    }
  }
  for (auto& c : copies) c->commit();
  ::utimensat(AT_FDCWD, entry.c_str(), nullptr, 0);  // its last use, for eviction
  return true;
}

Found Store::fetch(const std::string& key, const std::vector<fs::path>& destinations) {
  Found found = Found::Nowhere;
  if (fetch_here(key, destinations)) {
    found = Found::Here;
  } else if (remote_) {
    const std::vector<Digest> files = remote_entry(key);
    if (files.size() == destinations.size()) {  // else none there, or not an entry of this kiln's
      const Pull pulled = pull(key, files, destinations);
      if (pulled == Pull::Kept || (pulled == Pull::CannotKeep && fetch_there(key, files, destinations)))
        found = Found::Remote;
    }
  }
  count(found);
  return found;
}

Store::Pull Store::pull(const std::string& key, const std::vector<Digest>& files,
                        const std::vector<fs::path>& destinations) {
  if (pull_broken_) return Pull::CannotKeep;
  std::uint64_t total = 0;
  for (const Digest& f : files) total += f.bytes;
  if (max_bytes_ > 0 && total > max_bytes_) return Pull::CannotKeep;  // it would push out all the rest
  // The destinations first, outside the cache's failures: one that cannot be written is the bake's
  // to say (bake_run), not a reason to stop keeping entries here.
  std::vector<std::unique_ptr<TemporaryFile>> copies;
  for (const fs::path& d : destinations) {
    prepare_output_folder(d);
    copies.push_back(std::make_unique<TemporaryFile>(d));
  }
  std::vector<std::size_t> held;  // files this folder held already (another entry's): copied from it
  try {
    std::uint64_t added = 0;
    for (std::size_t i = 0; i < files.size(); ++i) {
      bool downloaded = false;
      const auto kept = keep_blob(files[i], [&](const fs::path& to) {
        return downloaded = remote_->download(key, files[i], to, &copies[i]->path());
      });
      if (!kept) return Pull::Failed;
      added += *kept;
      if (!downloaded) held.push_back(i);
    }
    keep_entry(key, files, added);
  } catch (const Stopped&) {
    throw;
  } catch (const WriteFailure& e) {
    for (const auto& c : copies)
      if (e.path == c->path()) throw;  // the destination's failure: the bake says it
    return cannot_keep(e);
  } catch (const std::exception& e) {  // a full disk, a read-only folder: not tried again during this bake
    return cannot_keep(e);
  }
  for (std::size_t i : held) {
    const fs::path blob = blob_path(files[i].sha256);
    Copied c;
    try {
      c = read_hashing(blob, &copies[i]->path());
    } catch (const Unreadable& e) {  // pruned under us by another kiln, or unreadable
      log_.warn(concat("cache ", dir_.string(), ": ", e.what(), "; baking it again"));
      return Pull::Failed;
    }
    if (c.sha256 != files[i].sha256 || c.bytes != files[i].bytes) {  // as fetch_here says and does
      log_.warn(concat("cache ", dir_.string(), ": ", blob.string(), " is corrupt (", c.bytes, " bytes hashing to ",
                       c.sha256.substr(0, 12), "..., not ", files[i].bytes, " to ", files[i].sha256.substr(0, 12),
                       "...); removed, and the entry is baked again"));
      std::error_code ec;
      fs::remove(blob, ec);
      fs::remove(entry_path(key), ec);
      return Pull::Failed;
    }
  }
  for (auto& c : copies) c->commit();
  ::utimensat(AT_FDCWD, entry_path(key).c_str(), nullptr, 0);  // its last use, for eviction
  return Pull::Kept;
}

Store::Pull Store::cannot_keep(const std::exception& e) {
  if (pull_broken_.exchange(true)) return Pull::CannotKeep;  // said once, by the first lookup to meet it
  log_.warn(concat("cache ", dir_.string(), ": cannot keep what ", remote_->shown(), " holds (", e.what(),
                   "); its files go straight into place during this bake"));
  return Pull::CannotKeep;
}

bool Store::fetch_there(const std::string& key, const std::vector<Digest>& files,
                        const std::vector<fs::path>& destinations) {
  std::vector<std::unique_ptr<TemporaryFile>> copies;
  for (std::size_t i = 0; i < files.size(); ++i) {
    prepare_output_folder(destinations[i]);
    copies.push_back(std::make_unique<TemporaryFile>(destinations[i]));
    if (!remote_->download(key, files[i], copies.back()->path())) return false;
  }
  for (auto& c : copies) c->commit();
  return true;
}

std::optional<std::uint64_t> Store::keep_blob(const Digest& file, const std::function<bool(const fs::path&)>& write) {
  const fs::path blob = blob_path(file.sha256);
  std::error_code ec;
  if (fs::is_regular_file(blob, ec)) {
    ::utimensat(AT_FDCWD, blob.c_str(), nullptr, 0);  // named again: no prune takes it for an orphan
    return 0;
  }
  fs::create_directories(blob.parent_path());
  sweep_temporaries(blob.parent_path());  // what killed kilns left half stored
  TemporaryFile t(blob);
  if (!write(t.path())) return std::nullopt;
  ::chmod(t.path().c_str(), 0444);  // stored bytes are never written again
  t.commit();
  return file.bytes;
}

fs::path Store::keep_entry(const std::string& key, const std::vector<Digest>& files, std::uint64_t added) {
  const fs::path entry = entry_path(key);
  fs::create_directories(entry.parent_path());
  write_text_file(entry, entry_text(files), "cache entry");
  grew(added);
  return entry;
}

std::vector<Digest> Store::remote_entry(const std::string& key) {
  {
    std::lock_guard lock(entries_lock_);
    if (auto known = remote_entries_.find(key); known != remote_entries_.end()) return known->second;
  }
  std::vector<Digest> files = remote_->entry(key);
  std::lock_guard lock(entries_lock_);
  remote_entries_[key] = files;
  return files;
}

bool Store::available(const std::string& key, std::size_t files) {
  return holds_here(key, files) || (remote_ && remote_entry(key).size() == files);
}

bool Store::holds_here(const std::string& key, std::size_t expected) const {
  const std::vector<Digest> stored = read_entry(entry_path(key));
  std::error_code ec;
  return stored.size() == expected && std::all_of(stored.begin(), stored.end(), [&](const Digest& f) {
           return fs::is_regular_file(blob_path(f.sha256), ec);
         });
}

Found Store::holds(const std::string& key, std::size_t expected) {
  if (holds_here(key, expected)) return Found::Here;
  if (!remote_) return Found::Nowhere;
  const std::vector<Digest> there = remote_entry(key);
  return there.size() == expected &&
                 std::all_of(there.begin(), there.end(), [&](const Digest& f) { return remote_->holds(f); })
             ? Found::Remote
             : Found::Nowhere;
}

bool Store::store(const std::string& key, const std::vector<fs::path>& files, const std::string& name) {
  std::vector<Digest> digests;
  bool kept = false;  // in the folder
  try {
    std::uint64_t total = 0;
    for (const auto& file : files) {
      const Copied made = read_hashing(file);  // the digests, for the server too
      digests.push_back({made.sha256, made.bytes});
      total += made.bytes;
    }
    if (store_broken_) {
      // an earlier store here failed: the server may still take it
    } else if (max_bytes_ > 0 && total > max_bytes_) {  // stored, it would push out every other entry, then itself
      log_.warn(concat("cache ", dir_.string(), ": entry ", key.substr(0, 12), "... not kept there: its files (",
                       human_bytes(double(total)), ") are larger than the folder's bound (--cache-max-size ",
                       human_bytes(double(max_bytes_)), ")"));
    } else {
      std::uint64_t added = 0;
      for (std::size_t i = 0; i < files.size(); ++i) {
        const fs::path blob = blob_path(digests[i].sha256);
        std::error_code ec;
        // Identical bytes are stored once; a stored copy that no longer hashes to its name is replaced.
        if (fs::exists(blob, ec) && read_hashing(blob).sha256 != digests[i].sha256) fs::remove(blob, ec);
        added += *keep_blob(digests[i], [&](const fs::path& to) {
          if (read_hashing(files[i], &to).sha256 != digests[i].sha256)
            throw Error(ExitCode::IoError, concat(files[i].string(), " changed while it was stored"));
          return true;
        });
      }
      const fs::path entry = keep_entry(key, digests, added);
      std::error_code ec;
      kept = fs::exists(entry, ec);
    }
  } catch (const std::exception& e) {   // Error, filesystem_error, bad_alloc: the bake itself is done
    if (!store_broken_.exchange(true))  // said once: a read-only or full folder fails every store alike
      log_.warn(concat("cache ", dir_.string(), ": ", name, " not stored: ", e.what(),
                       "; nothing more is stored there during this bake"));
  }
  if (!remote_ || digests.size() != files.size()) return kept;
  std::vector<std::string> paths;
  for (std::size_t i = 0; i < files.size(); ++i) paths.push_back(concat(i, files[i].extension().string()));
  auto upload = [this, key, digests, files, paths, name] {
    // The stored copies where they are still kept (they are never written again), else the outputs.
    std::vector<fs::path> sources;
    for (std::size_t i = 0; i < files.size(); ++i) {
      std::error_code ec;
      const fs::path blob = blob_path(digests[i].sha256);
      sources.push_back(fs::is_regular_file(blob, ec) ? blob : files[i]);
    }
    try {
      if (remote_->upload(key, name, digests, sources, paths))
        log_.verbose(concat(name, ": stored at ", remote_->shown()));
    } catch (const std::exception& e) {  // bad_alloc and the like: the bake itself is done
      log_.warn(concat("cache ", remote_->shown(), ": not stored there: ", e.what()));
    }
  };
  {
    std::lock_guard lock(uploads_lock_);
    if (closing_) return kept;
    uploads_.push_back(std::move(upload));
    if (!uploader_.joinable())
      uploader_ = std::thread([this] {
        for (;;) {
          std::function<void()> next;
          {
            std::unique_lock waiting(uploads_lock_);
            uploads_ready_.wait(waiting, [this] { return closing_ || !uploads_.empty(); });
            if (!uploads_.empty() && stop_ && *stop_) {  // stopped: what is left is not put, and that is said
              log_.warn(concat("cache ", remote_->shown(), ": ", uploads_.size(), " entr",
                               uploads_.size() == 1 ? "y" : "ies", " not put there: the bake was interrupted"));
              uploads_.clear();
            }
            if (uploads_.empty()) return;  // closing, and all put (or stopped)
            next = std::move(uploads_.front());
            uploads_.pop_front();
          }
          next();
        }
      });
  }
  uploads_ready_.notify_one();
  return kept;
}

void Store::grew(std::uint64_t added) {
  if (max_bytes_ == 0) return;
  std::lock_guard lock(size_lock_);
  if (!size_)
    size_ = stats().bytes;  // what is there now, `added` included
  else
    *size_ += added;
  if (*size_ <= max_bytes_) return;
  prune(max_bytes_);
  size_ = stats().bytes;
}

std::optional<RemoteStatus> Store::remote_status() const {
  if (!remote_) return std::nullopt;
  return remote_->status();
}

Stats Store::stats() const {
  Stats s;
  std::error_code ec;
  for (const auto& fan : fs::directory_iterator(dir_ / "ac", ec))
    for (const auto& entry : fs::directory_iterator(fan.path(), ec))
      if (is_hex_name(entry.path(), 64)) ++s.entries;
  for (const auto& fan : fs::directory_iterator(dir_ / "cas", ec))
    for (const auto& blob : fs::directory_iterator(fan.path(), ec))
      if (is_hex_name(blob.path(), 64)) {
        ++s.files;
        s.bytes += blob.file_size(ec);
      }
  read_log(dir_ / "log", s);
  return s;
}

Stats Store::prune(std::uint64_t max_bytes) {
  struct Entry {
    fs::path path;
    fs::file_time_type used;
    std::vector<Digest> files;
  };
  std::vector<Entry> entries;
  std::map<std::string, int> references;
  std::error_code ec;
  for (const auto& fan : fs::directory_iterator(dir_ / "ac", ec))
    for (const auto& e : fs::directory_iterator(fan.path(), ec)) {
      if (!is_hex_name(e.path(), 64)) continue;
      Entry entry{e.path(), e.last_write_time(ec), read_entry(e.path())};
      for (const auto& f : entry.files) ++references[f.sha256];
      entries.push_back(std::move(entry));
    }
  std::map<std::string, std::pair<fs::path, std::uint64_t>> blobs;  // sha -> (path, bytes)
  std::uint64_t total = 0;
  const auto now = fs::file_time_type::clock::now();
  Stats removed;
  for (const auto& fan : fs::directory_iterator(dir_ / "cas", ec))
    for (const auto& b : fs::directory_iterator(fan.path(), ec)) {
      if (!is_hex_name(b.path(), 64)) continue;
      const std::uint64_t bytes = b.file_size(ec);
      const std::string sha = b.path().filename().string();
      if (!references.count(sha) && now - b.last_write_time(ec) > kOrphanAge) {
        if (fs::remove(b.path(), ec))
          ++removed.files, removed.bytes += bytes;
        else
          ++removed.failures;
        continue;
      }
      blobs[sha] = {b.path(), bytes};
      total += bytes;
    }
  std::sort(entries.begin(), entries.end(), [](const Entry& a, const Entry& b) { return a.used < b.used; });
  for (const auto& e : entries) {
    if (total <= max_bytes) break;
    if (!fs::remove(e.path, ec)) {
      ++removed.failures;
      continue;
    }
    ++removed.entries;
    for (const auto& f : e.files) {
      if (--references[f.sha256] > 0) continue;
      auto b = blobs.find(f.sha256);
      if (b == blobs.end()) continue;
      if (!fs::remove(b->second.first, ec)) {
        ++removed.failures;
        continue;
      }
      ++removed.files;
      removed.bytes += b->second.second;
      total -= b->second.second;
      blobs.erase(b);
    }
  }
  return removed;
}

std::string entry_key(const std::string& stamped_recipe, const std::string& driver) {
  return sha256_hex(concat(stamped_recipe, "# driver ", driver, "\n"));
}

}  // namespace kiln::cache
