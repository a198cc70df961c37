#pragma once
// The shared bake cache: an entry's output files, stored by content under the key of what made
// them, in a folder that many processes and machines share (NFS included). Its layout, in the
// words of Bazel's remote caches:
//   DIR/cas/XX/SHA256   a file's bytes, named by their SHA-256 (XX: its first two digits)
//   DIR/ac/XX/KEY       an entry: the line "kiln-cache 1", then "SHA256 BYTES" per file, in the
//                       order of the entry's files (EXRs, then exports); its mtime is its last use
//   DIR/log             a line per lookup, "hit", "remote" (a hit from the remote level) or "miss",
//                       for the hit rate; past 256 KiB it is summed into lines "hit N" and the like
// Where a remote level is given (cache/remote.h), a lookup that misses here asks it, and what it
// holds is downloaded once into both DIR and the entry's destinations; what is stored here is put
// there too.
// Each file is written to a temporary beside it and renamed into place (core/temporary.h), so
// readers see whole files or none. A file whose bytes do not hash to its name (a disk
// error, a truncated copy) is a miss, and is removed; the entry is baked and stored again.
#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "kiln/cache/remote.h"
#include "kiln/core/log.h"

namespace kiln::cache {

struct Stats {
  std::uint64_t entries = 0, files = 0, bytes = 0;  // bytes: of the stored files
  std::uint64_t hits = 0, misses = 0;               // lookups since the folder was made
  std::uint64_t remote_hits = 0;                    // of the hits, those the remote level had
  std::uint64_t failures = 0;                       // prune: files it could not remove
};

// Where a lookup found an entry.
enum class Found { Nowhere, Here, Remote };

class Store {
 public:
  // max_bytes: after each store, the least recently used entries are removed until the stored
  // files take at most this much (0: no bound). remote: a URL (http[s]://...) or "" for none,
  // reached with `http` (its timeout, certificates, and the stop flag, which the puts see too).
  Store(std::filesystem::path dir, std::uint64_t max_bytes, const Log& log, const std::string& remote = "",
        HttpOptions http = {});
  ~Store();

  const std::filesystem::path& dir() const { return dir_; }
  const std::string& remote() const;  // the URL as messages show it, or ""

  // Puts entry `key`'s files at `destinations` (each through a temporary renamed into place: a
  // copy-on-write clone where the file system has them, else a copy), every byte checked against
  // its hash on the way. Nowhere, with nothing written, where neither level has the entry whole.
  // Lookups of different entries may run at once, on several threads (as may holds()).
  Found fetch(const std::string& key, const std::vector<std::filesystem::path>& destinations);

  // Whether entry `key` is there with `files` files, by its names alone (a dry run's look);
  // holds_here() looks in the folder alone.
  Found holds(const std::string& key, std::size_t files);
  bool holds_here(const std::string& key, std::size_t files) const;
  // Whether the folder holds entry `key` whole, or the server names its `files` files (their bytes
  // not asked for: fetch() finds out, using the entry learnt here).
  bool available(const std::string& key, std::size_t files);

  // Stores `files` (an entry's outputs, just written, named `name` in messages) as entry `key`;
  // whether the folder has it after (not when its files are larger than the bound: it would push
  // out every other). Puts it on the remote level on a thread of its own, so that a slow server
  // does not hold up the bake; finish() waits for that. A cache never fails a bake: what goes
  // wrong (a full disk, a read-only folder, a server down) is a warning. Safe to call from
  // another thread than fetch's.
  bool store(const std::string& key, const std::vector<std::filesystem::path>& files, const std::string& name);
  // Waits for the puts store() started (none after `stop` is set: Python's Ctrl-C).
  void finish();

  Stats stats() const;
  // The remote level's state (none where there is no remote level).
  std::optional<RemoteStatus> remote_status() const;

  // Removes the least recently used entries until the stored files take at most `max_bytes`,
  // then every file that no entry names. Returns what was removed.
  Stats prune(std::uint64_t max_bytes);

 private:
  std::filesystem::path blob_path(const std::string& sha256) const;
  std::filesystem::path entry_path(const std::string& key) const;
  bool fetch_here(const std::string& key, const std::vector<std::filesystem::path>& destinations);
  // The remote's entry `files`, fetched into DIR; CannotKeep where DIR cannot hold it (read-only,
  // full, or the entry larger than the bound), whose files then go straight into place (fetch_there).
  enum class Pull { Kept, Failed, CannotKeep };
  // An entry of the server's, each file downloaded once into both this folder and its destination
  // (one pass over its bytes, one hash): a remote hit writes each file twice, but reads it once.
  // CannotKeep: this folder cannot take it (a full disk, a read-only folder), said once.
  Pull pull(const std::string& key, const std::vector<Digest>& files,
            const std::vector<std::filesystem::path>& destinations);
  Pull cannot_keep(const std::exception& e);
  bool fetch_there(const std::string& key, const std::vector<Digest>& files,
                   const std::vector<std::filesystem::path>& destinations);
  // Puts `file` into cas/ through a temporary that `write` fills (false: nothing kept), or touches
  // it where it is there already (no prune then takes it for an orphan): the bytes added.
  std::optional<std::uint64_t> keep_blob(const Digest& file,
                                         const std::function<bool(const std::filesystem::path&)>& write);
  // Writes entry `key` naming `files` (in cas/ now), then applies the bound; its path.
  std::filesystem::path keep_entry(const std::string& key, const std::vector<Digest>& files, std::uint64_t added);
  void count(Found found) const;
  // After `added` bytes were stored: prunes past the bound, which is checked against the size
  // this Store first saw plus what it added since (a walk of cas/ per store would cost more).
  void grew(std::uint64_t added);

  std::filesystem::path dir_;
  std::uint64_t max_bytes_;
  const Log& log_;
  std::unique_ptr<Remote> remote_;
  std::vector<Digest> remote_entry(const std::string& key);  // asked once per key
  std::mutex entries_lock_;
  std::map<std::string, std::vector<Digest>> remote_entries_;
  std::mutex size_lock_;
  std::optional<std::uint64_t> size_;      // of the stored files, as far as this Store knows
  std::atomic<bool> pull_broken_{false};   // the folder could not keep what the remote held: not tried again
  std::atomic<bool> store_broken_{false};  // a store here failed: not tried again (stores run on the encoder's thread)
  // The remote level's puts, in the order stored, on a thread started at the first.
  const std::atomic<bool>* stop_;
  std::mutex uploads_lock_;
  std::condition_variable uploads_ready_;
  std::deque<std::function<void()>> uploads_;
  bool closing_ = false;
  std::thread uploader_;
};

// The key of an entry's files: SHA-256 of its stamped recipe (its keys, what it reads, kiln's
// version and the device) and the device's driver. The recipe names neither the output nor a
// folder, so one key means one set of bytes wherever and under whatever names they are written.
std::string entry_key(const std::string& stamped_recipe, const std::string& driver);

}  // namespace kiln::cache
