#pragma once
// The shared cache's remote level: a server that speaks Bazel's HTTP cache protocol, such as
// bazel-remote, which a CI fleet shares. In that protocol's words:
//   GET | HEAD | PUT  PREFIX/cas/SHA256   a file's bytes, named by their SHA-256
//   GET | PUT         PREFIX/ac/KEY       an entry: a build.bazel.remote.execution.v2.ActionResult
//                                         whose output_files give its files' digests, in order
// An entry is put after its files, so a server that holds it holds them (until it evicts them:
// a lookup that then lacks a file is a miss). Every byte fetched is checked against its hash.
// A server that cannot be reached, or answers with an error, is a warning, once, and is not asked
// again during that bake: a cache never fails a bake. What concerns one entry alone (a body cut
// short, a file over the server's size limit) is that entry's miss or that entry not stored.
// Safe to use from several threads at once (lookups run in parallel; puts beside the bake).
#include <atomic>
#include <cstdint>
#include <filesystem>
#include <mutex>
#include <optional>
#include <set>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "kiln/cache/http.h"
#include "kiln/core/error.h"
#include "kiln/core/log.h"

namespace kiln::cache {

// A stored file's name and size.
struct Digest {
  std::string sha256;
  std::uint64_t bytes = 0;
};

// An entry as an ActionResult message (protobuf wire format), and back: its files' digests in
// order (`paths` name them: "0.exr", "1.png"; a server may require names). Empty where `message`
// is not one, or names a file by anything but a SHA-256.
std::string encode_action_result(const std::vector<Digest>& files, const std::vector<std::string>& paths);
std::vector<Digest> decode_action_result(std::string_view message);

// What `kiln cache stats` says of a server: whether it answers as a cache, how fast, and what it
// holds where it says (bazel-remote's /status).
struct RemoteStatus {
  bool answers = false;
  std::string why;  // where it does not: what went wrong
  double ms = 0;    // one HEAD, there and back
  std::optional<std::uint64_t> files, bytes, max_bytes;
};

// A file a download could not write: which one it was decides whose failure it is (the cache
// folder's, or the destination's).
struct WriteFailure : Error {
  WriteFailure(std::filesystem::path file, const std::string& what)
      : Error(ExitCode::IoError, what), path(std::move(file)) {}
  std::filesystem::path path;
};

class Remote {
 public:
  // options.stop: where set and true, a transfer stops within 0.1 s (Stopped).
  Remote(Url url, const Log& log, HttpOptions options = {});

  const std::string& shown() const { return http_.url().shown; }

  // Entry `key`'s files where the server holds it; empty where it does not or cannot say.
  std::vector<Digest> entry(const std::string& key);
  // Asks the server how it is (one HEAD of the empty file, and bazel-remote's /status).
  RemoteStatus status();
  // Whether the server holds a file (HEAD).
  bool holds(const Digest& file);
  // Writes a file of entry `key` to `to` (a new file), and to `also` where given (a second new
  // file, written from the same bytes as they arrive); false, with a warning where it is not a
  // plain absence, where the server lacks it whole or its bytes do not hash to its name. A file
  // that cannot be written throws WriteFailure, naming it.
  bool download(const std::string& key, const Digest& file, const std::filesystem::path& to,
                const std::filesystem::path* also = nullptr);
  // Puts the files the server lacks (read from `sources`), then the entry; the last only once the
  // files are there. Whether the server has it all after.
  // `name` names the entry in messages (bake.NAME).
  bool upload(const std::string& key, const std::string& name, const std::vector<Digest>& files,
              const std::vector<std::filesystem::path>& sources, const std::vector<std::string>& paths);

 private:
  // Says why the server is no longer asked (reads and writes, or writes alone); once each.
  void give_up(bool writes_only, const std::string& why);
  void mark_corrupt(const std::string& key);  // a file of it came corrupt
  bool corrupt(const std::string& key);
  bool reads() const { return reads_; }
  bool writes() const { return reads_ && writes_; }

  HttpClient http_;
  const Log& log_;
  std::atomic<bool> reads_{true}, writes_{true};  // stores run on the encoder's thread
  std::mutex warned_;                             // guards corrupt_ too
  std::set<std::string> corrupt_;  // entries a file of which came corrupt: put again whole, whatever HEAD says
};

}  // namespace kiln::cache
