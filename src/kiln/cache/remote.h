#pragma once
// The shared cache's remote level: a server that speaks Bazel's HTTP cache protocol, such as
// bazel-remote, which a CI fleet shares. In that protocol's words:
//   GET | HEAD | PUT  PREFIX/cas/SHA256   a file's bytes, named by their SHA-256
//   GET | PUT         PREFIX/ac/KEY       an entry: a build.bazel.remote.execution.v2.ActionResult
//                                         whose output_files give its files' digests, in order
// An entry is put after its files, so a server that holds it holds them (until it evicts them:
// a lookup that then lacks a file is a miss). Every byte fetched is checked against its hash.
// A server that cannot be reached, or answers with an error, is a warning, once, and is not asked
// again during that bake: a cache never fails a bake.
#include <atomic>
#include <cstdint>
#include <filesystem>
#include <mutex>
#include <set>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "kiln/cache/http.h"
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

class Remote {
 public:
  // stop: where set and true, a transfer stops at its next piece (Stopped).
  Remote(Url url, const Log& log, const std::atomic<bool>* stop = nullptr, HttpTimeouts timeouts = {});

  const std::string& shown() const { return url_.shown; }

  // Entry `key`'s files where the server holds it; empty where it does not or cannot say.
  std::vector<Digest> entry(const std::string& key);
  // Whether the server holds a file (HEAD).
  bool holds(const Digest& file);
  // Writes a file of entry `key` to `to` (a new file); false, with a warning where it is not a
  // plain absence, where the server lacks it whole or its bytes do not hash to its name.
  bool download(const std::string& key, const Digest& file, const std::filesystem::path& to);
  // Puts the files the server lacks (read from `sources`), then the entry; the last only once the
  // files are there. Whether the server has it all after.
  bool upload(const std::string& key, const std::vector<Digest>& files,
              const std::vector<std::filesystem::path>& sources, const std::vector<std::string>& paths);

 private:
  // Says why the server is no longer asked (reads and writes, or writes alone); once each.
  void give_up(bool writes_only, const std::string& why);
  void mark_corrupt(const std::string& key);  // a file of it came corrupt
  bool corrupt(const std::string& key);
  bool reads() const { return reads_; }
  bool writes() const { return reads_ && writes_; }

  Url url_;
  const Log& log_;
  HttpTimeouts timeouts_;
  std::atomic<bool> reads_{true}, writes_{true};  // stores run on the encoder's thread
  std::mutex warned_;                             // guards corrupt_ too
  std::set<std::string> corrupt_;  // entries a file of which came corrupt: put again whole, whatever HEAD says
};

}  // namespace kiln::cache
