// The shared bake cache (--cache DIR): hits under other names and folders give the bytes a bake
// gives, a changed key misses, concurrent bakes share one folder, a corrupt file is baked again,
// the bound holds. Each compares with a bake that used no cache (the independent answer).
#include <gtest/gtest.h>

#include <filesystem>
#include <map>
#include <regex>
#include <set>
#include <sstream>

#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include "cache_test_server.h"
#include "cli_support.h"
#include "kiln/core/hash.h"

namespace fs = std::filesystem;
using namespace kiln::clitest;

namespace {

const char* kJob =
    "[job]\noutput_dir = \"out\"\n"
    "[bake.height]\nkind = \"noise\"\nsize = 96\noctaves = 3\noutput = \"height.exr\"\n"
    "[bake.normals]\nkind = \"bump\"\ninput = \"height\"\nmap = \"normal\"\noutput = \"normals.exr\"\n"
    "export = \"normals.png\"\n"
    "[bake.cells]\nkind = \"noise\"\nbasis = \"cellular\"\nsize = 64\noutput = \"cells/cells.exr\"\n";

// Each task's "cache" word in a --json report, by task name ("" where it has none).
std::map<std::string, std::string> cache_words(const std::string& report) {
  std::map<std::string, std::string> words;
  const std::regex name(R"re(\{"name": "([^"]+)")re"), cache(R"re("cache": "([a-z]+)")re");
  std::istringstream lines(report);
  for (std::string line; std::getline(lines, line);) {
    std::smatch n, c;
    if (!std::regex_search(line, n, name)) continue;
    words[n[1]] = std::regex_search(line, c, cache) ? c[1].str() : "";
  }
  return words;
}

std::size_t files_under(const fs::path& dir) {
  std::size_t n = 0;
  for (const auto& e : fs::recursive_directory_iterator(dir))
    if (e.is_regular_file()) ++n;
  return n;
}

std::uintmax_t bytes_under(const fs::path& dir) {
  std::uintmax_t n = 0;
  for (const auto& e : fs::recursive_directory_iterator(dir))
    if (e.is_regular_file()) n += e.file_size();
  return n;
}

// The output files (SHA-256, size) of an ActionResult, by the protobuf wire format's rules: field
// 2 of ActionResult is an OutputFile, whose field 2 is a Digest, whose fields 1 and 2 are the hash
// and the size. Fails the test where `m` is malformed.
std::vector<std::pair<std::string, std::uint64_t>> output_files(const std::string& m) {
  struct Field {
    int number, type;
    std::uint64_t value;
    std::string bytes;
  };
  auto fields = [](const std::string& s) {
    std::vector<Field> out;
    std::size_t i = 0;
    auto varint = [&] {
      std::uint64_t v = 0;
      for (int shift = 0; i < s.size(); shift += 7) {
        const auto b = static_cast<unsigned char>(s[i++]);
        v |= std::uint64_t(b & 0x7f) << shift;
        if (!(b & 0x80)) return v;
      }
      ADD_FAILURE() << "a varint runs past the message";
      return v;
    };
    while (i < s.size()) {
      const std::uint64_t tag = varint();
      Field f{int(tag >> 3), int(tag & 7), 0, {}};
      if (f.type == 0) {
        f.value = varint();
      } else if (f.type == 2) {
        const std::uint64_t n = varint();
        if (i + n > s.size()) {
          ADD_FAILURE() << "a field runs past the message";
          break;
        }
        f.bytes = s.substr(i, n);
        i += n;
      } else {
        ADD_FAILURE() << "wire type " << f.type << " is not one an ActionResult of files has";
        break;
      }
      out.push_back(f);
    }
    return out;
  };
  std::vector<std::pair<std::string, std::uint64_t>> files;
  for (const Field& of : fields(m)) {
    EXPECT_EQ(of.number, 2);
    bool path = false;
    for (const Field& f : fields(of.bytes)) {
      if (f.number == 1) path = !f.bytes.empty() && f.bytes[0] != '/';  // bazel-remote refuses empty and absolute paths
      if (f.number != 2) continue;
      std::pair<std::string, std::uint64_t> digest;
      for (const Field& g : fields(f.bytes)) {
        if (g.number == 1) digest.first = g.bytes;
        if (g.number == 2) digest.second = g.value;
      }
      files.push_back(digest);
    }
    EXPECT_TRUE(path) << "an OutputFile without a relative path";
  }
  return files;
}

const char* kOutputs[] = {"height.exr", "normals.exr", "normals.png", "cells/cells.exr"};

}  // namespace

TEST(Cache, AnotherNameAndFolderIsAHitWithTheBytesOfABake) {
  fs::path d = scratch("cache_names");
  write(d / "job.toml", kJob);
  Outcome r = run_kiln({"bake", "job.toml", "-o", "plain"}, d);  // no cache: the reference
  ASSERT_EQ(r.code, 0) << r.err;
  r = run_kiln({"bake", "job.toml", "--cache", "cache", "--json"}, d);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(cache_words(r.out),
            (std::map<std::string, std::string>{{"height", "miss"}, {"normals", "miss"}, {"cells", "miss"}}));
  // The same job into another folder, and one entry as a one-shot under another name: all hits.
  r = run_kiln({"bake", "job.toml", "-o", "elsewhere/deeper", "--json"}, d, "KILN_CACHE=cache");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(cache_words(r.out),
            (std::map<std::string, std::string>{{"height", "hit"}, {"normals", "hit"}, {"cells", "hit"}}));
  EXPECT_CONTAINS(r.out, "\"status\": \"from the cache\"");  // not baked: its files came from the cache
  for (const char* f : {"height.exr", "normals.exr", "normals.png", "cells/cells.exr"}) {
    EXPECT_EQ(read_file(d / "elsewhere" / "deeper" / f), read_file(d / "plain" / f)) << f;
    EXPECT_EQ(read_file(d / "out" / f), read_file(d / "plain" / f)) << f;
  }
  r = run_kiln({"noise", "--basis", "cellular", "--size", "64", "-o", "one/shot.exr", "--cache", "cache", "--json"}, d);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(cache_words(r.out)["noise"], "miss");
  // A one-shot's entry is named after its kind ([bake.noise]), so this is another recipe: a miss
  // that is stored; the same one-shot again is then a hit with the bytes of the first.
  r = run_kiln({"noise", "--basis", "cellular", "--size", "64", "-o", "again.exr", "--cache", "cache", "-v"}, d);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_CONTAINS(r.err, "noise: from the cache");
  EXPECT_CONTAINS(r.err, "again.exr (");
  EXPECT_EQ(read_file(d / "again.exr"), read_file(d / "one" / "shot.exr"));
  // One value per --cache: a target after it stays a target.
  r = run_kiln({"bake", "job.toml", "-o", "only", "--cache", "cache", "cells", "--json"}, d);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(cache_words(r.out),
            (std::map<std::string, std::string>{{"height", ""}, {"normals", ""}, {"cells", "hit"}}));
  EXPECT_CONTAINS(r.out, "\"cache_level\": \"folder\"");
  EXPECT_CONTAINS(r.out, "\"cache_warnings\": []");
  // What landed is current: the next bake there bakes nothing and looks nothing up.
  r = run_kiln({"bake", "job.toml", "-o", "elsewhere/deeper", "--cache", "cache", "-n"}, d);
  EXPECT_EQ(count_of(r.out, "up to date"), 3u) << r.out;
}

TEST(Cache, AChangedKeyMisses) {
  fs::path d = scratch("cache_key");
  write(d / "job.toml", kJob);
  ASSERT_EQ(run_kiln({"bake", "job.toml", "--cache", "cache", "-q"}, d).code, 0);
  Outcome r = run_kiln({"bake", "job.toml", "-o", "b", "--cache", "cache", "--set", "height.frequency=5", "--json"}, d);
  ASSERT_EQ(r.code, 0) << r.err;
  // height's key changed, and so did normals' (it reads height); cells is as it was.
  EXPECT_EQ(cache_words(r.out),
            (std::map<std::string, std::string>{{"height", "miss"}, {"normals", "miss"}, {"cells", "hit"}}));
  ASSERT_EQ(run_kiln({"bake", "job.toml", "-o", "c", "--set", "height.frequency=5", "-q"}, d).code, 0);
  EXPECT_EQ(read_file(d / "b" / "normals.exr"), read_file(d / "c" / "normals.exr"));
}

TEST(Cache, TwoBakesAtOnceIntoOneCacheBothSucceedAndStoreOneEntryPerKey) {
  fs::path d = scratch("cache_concurrent");
  write(d / "job.toml", kJob);
  auto [code, out] =
      run_shell(kiln::concat(quote(KILN_BINARY), " bake job.toml -o a --cache cache -q & ", quote(KILN_BINARY),
                             " bake job.toml -o b --cache cache -q & wait %1 && wait %2"),
                d);
  ASSERT_EQ(code, 0) << out;
  std::size_t entries = 0;
  for (const auto& e : fs::recursive_directory_iterator(d / "cache" / "ac"))
    if (e.is_regular_file()) ++entries;
  EXPECT_EQ(entries, 3u);                                    // one per entry with outputs, whoever stored it
  EXPECT_EQ(files_under(d / "cache" / "cas"), 4u);           // height, normals (EXR and PNG), cells
  for (const auto& e : fs::recursive_directory_iterator(d))  // no temporary left behind
    EXPECT_EQ(e.path().string().find("kiln-tmp"), std::string::npos) << e.path();
  for (const char* f : {"height.exr", "normals.exr", "normals.png", "cells/cells.exr"})
    EXPECT_EQ(read_file(d / "a" / f), read_file(d / "b" / f)) << f;
}

TEST(Cache, ACorruptFileIsBakedAgainAndReplaced) {
  fs::path d = scratch("cache_corrupt");
  write(d / "job.toml", kJob);
  ASSERT_EQ(run_kiln({"bake", "job.toml", "--cache", "cache", "-q", "-o", "first"}, d).code, 0);
  // Flip one byte of every stored file, as a disk error would (they are read-only: make them writable).
  for (const auto& e : fs::recursive_directory_iterator(d / "cache" / "cas")) {
    if (!e.is_regular_file()) continue;
    fs::permissions(e.path(), fs::perms::owner_write, fs::perm_options::add);
    std::fstream f(e.path(), std::ios::in | std::ios::out | std::ios::binary);
    f.seekp(static_cast<std::streamoff>(e.file_size() / 2));
    f.put('\x5a');
  }
  Outcome r = run_kiln({"bake", "job.toml", "--cache", "cache", "--json", "-o", "second"}, d);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_CONTAINS(r.err, "is corrupt");
  EXPECT_EQ(cache_words(r.out),
            (std::map<std::string, std::string>{{"height", "miss"}, {"normals", "miss"}, {"cells", "miss"}}));
  for (const char* f : {"height.exr", "normals.exr", "normals.png", "cells/cells.exr"})
    EXPECT_EQ(read_file(d / "second" / f), read_file(d / "first" / f)) << f;           // baked, not the corrupt copy
  r = run_kiln({"bake", "job.toml", "--cache", "cache", "--json", "-o", "third"}, d);  // replaced: hits again
  EXPECT_EQ(cache_words(r.out)["normals"], "hit") << r.err;
  EXPECT_EQ(read_file(d / "third" / "normals.exr"), read_file(d / "first" / "normals.exr"));
}

TEST(Cache, EvictionKeepsTheBoundAndStatsCountTheLookups) {
  fs::path d = scratch("cache_bound");
  std::string job = "[job]\noutput_dir = \"out\"\n";
  for (int i = 0; i < 6; ++i)
    job += kiln::concat("[bake.n", i, "]\nkind = \"noise\"\nsize = 128\nfrequency = ", i + 2, "\noutput = \"n", i,
                        ".exr\"\n");
  write(d / "job.toml", job);
  // Each output is 128 * 128 * 4 bytes plus a header (about 66 KiB): a bound of 200 KiB keeps two or three.
  Outcome r = run_kiln({"bake", "job.toml", "--cache", "cache", "--cache-max-size", "200KiB", "-q"}, d);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_LE(bytes_under(d / "cache" / "cas"), 200u * 1024);
  EXPECT_GE(files_under(d / "cache" / "cas"), 2u);
  // The most recently stored survive: n5 is a hit, n0 a miss.
  r = run_kiln(
      {"bake", "job.toml", "n5", "n0", "-o", "again", "--cache", "cache", "--cache-max-size", "200KiB", "--json"}, d);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(cache_words(r.out)["n5"], "hit");
  EXPECT_EQ(cache_words(r.out)["n0"], "miss");
  r = run_kiln({"cache", "stats", "--cache", "cache", "--json"}, d);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_CONTAINS(r.out, "\"hits\": 1, \"remote_hits\": 0, \"misses\": 7, \"hit_rate\": 0.125}");
  // An entry larger than the bound is not kept, and pushes out nothing (a trial found it emptied
  // the folder).
  const std::size_t kept = files_under(d / "cache" / "cas");
  r = run_kiln({"noise", "--size", "512", "-o", "big.exr", "--cache", "cache", "--cache-max-size", "200KiB"}, d);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_CONTAINS(r.err, "not kept there: its files (1.0 MiB) are larger than the folder's bound");
  EXPECT_EQ(files_under(d / "cache" / "cas"), kept);
  r = run_kiln({"cache", "--cache", "cache", "stats"}, d);              // the folder before the command, too
  EXPECT_CONTAINS(r.out, "lookups: 1 hit, 8 misses (hit rate 11.1%)");  // the big one-shot was a miss
  r = run_kiln({"cache", "prune", "--cache", "cache", "--max-size", "0"}, d);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(files_under(d / "cache" / "cas"), 0u);
  EXPECT_CONTAINS(r.out, "cache: 0 entries, 0 files, 0 B");
  r = run_kiln({"cache", "prune", "--cache", "cache", "--json"}, d);  // one JSON object
  EXPECT_EQ(r.out.rfind("{\"removed\": {\"entries\": 0", 0), 0u) << r.out;
  EXPECT_EQ(count_of(r.out, "\n"), 1u) << r.out;
}

TEST(Cache, BadCacheOptionsSayWhat) {
  fs::path d = scratch("cache_bad");
  write(d / "file", "not a folder");
  Outcome r = run_kiln({"noise", "-o", "n.exr", "--cache", "file"}, d);
  EXPECT_EQ(r.code, 1);
  EXPECT_CONTAINS(r.err, "--cache file: not a folder");
  r = run_kiln({"noise", "-o", "n.exr", "--cache", "c", "--cache-max-size", "lots"}, d);
  EXPECT_EQ(r.code, 1);
  EXPECT_CONTAINS(r.err, "--cache-max-size lots: expected a number and a unit");
  r = run_kiln({"cache", "stats"}, d);
  EXPECT_EQ(r.code, 1);
  EXPECT_CONTAINS(r.err, "give --cache DIR or set KILN_CACHE");
  r = run_kiln({"cache", "--cache", "c", "prun"}, d);
  EXPECT_EQ(r.code, 1);
  EXPECT_CONTAINS(r.err, "unknown command 'prun' for `kiln cache` (did you mean 'prune'?)");
  r = run_kiln({"cache", "stats", "--cache", "http://ci:s3cret@h/k"}, d, "XDG_CACHE_HOME=" + (d / "none").string());
  EXPECT_EQ(r.code, 2);
  EXPECT_CONTAINS(r.err,
                  "the first level of http://ci:***@h/k, " + (d / "none" / "kiln").string() + ": no such folder");
  // URLs: each mistake named, before anything is baked.
  const std::pair<std::string, std::string> bad_urls[] = {
      {"http://", "--cache http://: no host"},
      {"http://host:99999/p", "port '99999' is not a number from 1 to 65535"},
      {"http://host:80/p?x=1", "a query or fragment is not allowed"},
      {"http://@host/p", "an empty user name"},
      {"http://host/a b", "percent-encode it"},
      {"http:/127.0.0.1:8080/k", "a URL mistyped?"},
      {"http//127.0.0.1:8080/k", "a URL mistyped?"},
      {"localhost:8080/k",
       "a URL mistyped? A remote cache is http://HOST[:PORT][/PREFIX]; for a folder of that name, "
       "write ./localhost:8080/k"}};
  for (const auto& [url, message] : bad_urls) {
    r = run_kiln({"noise", "-o", "n.exr", "--cache", url}, d);
    EXPECT_EQ(r.code, 1) << url;
    EXPECT_CONTAINS(r.err, message);
  }
  r = run_kiln({"noise", "-o", "n.exr", "--cache", "grpcs://cache.example/kiln"}, d);
  EXPECT_EQ(r.code, 5);  // a valid request this kiln cannot do
  EXPECT_CONTAINS(r.err, "kiln's remote cache speaks http:// and https:// (grpcs:// is not supported");
  // A password never in a message, even in a URL that does not parse (a '/' not percent-encoded).
  for (const char* url : {"grpcs://ci:s3cret@cache.example/kiln", "http://ci:s3/cret@cache.example/kiln",
                          "http:/ci:s3cret@127.0.0.1:8080/kiln", "ci:s3cret@localhost:80/k", "HTTP//ci:s3cret@h/k",
                          "//ci:s3cret@localhost:80/k", "ftp:/ci:s3cret@h/k", "ci:s3/cret@h/k", "http:/ci:s3/cret@h/k",
                          "http://ci:s3cret@cache.example:99999/kiln", "http://s3cret@cache.example:0/k"}) {
    r = run_kiln({"noise", "-o", "n.exr", "--cache", url, "--json"}, d);
    EXPECT_NE(r.code, 0) << url;
    EXPECT_EQ((r.err + r.out).find("s3"), std::string::npos) << r.err << r.out;
    r = run_kiln({"noise", "-o", "n.exr"}, d, "KILN_CACHE=" + quote(url));
    EXPECT_NE(r.code, 0) << url;
    EXPECT_EQ(r.err.find("s3"), std::string::npos) << r.err;
  }
  r = run_kiln({"noise", "-o", "n.exr", "--cache", "a", "--no-cache"}, d);
  EXPECT_EQ(r.code, 1);
  EXPECT_CONTAINS(r.err, "--no-cache and --cache a: give one of them");
  r = run_kiln({"noise", "-o", "n.exr", "--cache", "a", "--cache", "b"}, d);
  EXPECT_EQ(r.code, 1);
  EXPECT_CONTAINS(r.err, "--cache b: a second folder (after --cache a)");
  r = run_kiln({"noise", "-o", "n.exr", "--cache", "http://h/a"}, d, "env -u HOME -u XDG_CACHE_HOME");
  EXPECT_EQ(r.code, 1);
  EXPECT_CONTAINS(r.err, "give --cache DIR as well");
  EXPECT_FALSE(fs::exists(d / "n.exr"));
}

// The commonest CI edit: a key of an entry that reads another changed, the other unchanged. The
// one it reads comes from the cache and is baked in memory for its reader (a trial found a
// failed bake here).
TEST(Cache, AHitThatAMissReadsIsBakedInMemoryForIt) {
  fs::path d = scratch("cache_upstream");
  write(d / "job.toml", kJob);
  ASSERT_EQ(run_kiln({"bake", "job.toml", "--cache", "cache", "-q", "-o", "a"}, d).code, 0);
  Outcome r =
      run_kiln({"bake", "job.toml", "--cache", "cache", "-o", "b", "--set", "normals.height_scale=3", "--json"}, d);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(cache_words(r.out),
            (std::map<std::string, std::string>{{"height", "hit"}, {"normals", "miss"}, {"cells", "hit"}}));
  ASSERT_EQ(run_kiln({"bake", "job.toml", "-q", "-o", "c", "--set", "normals.height_scale=3"}, d).code, 0);
  for (const char* f : {"height.exr", "normals.exr", "normals.png"})
    EXPECT_EQ(read_file(d / "b" / f), read_file(d / "c" / f)) << f;
}

TEST(Cache, ForceRebakesADryRunLooksAndNoCacheIgnoresIt) {
  fs::path d = scratch("cache_force");
  write(d / "job.toml", kJob);
  ASSERT_EQ(run_kiln({"bake", "job.toml", "--cache", "cache", "-q"}, d).code, 0);
  Outcome r = run_kiln({"bake", "job.toml", "-o", "n", "--cache", "cache", "-n", "--json"}, d);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(cache_words(r.out)["height"], "hit");
  EXPECT_FALSE(fs::exists(d / "n"));  // a dry run writes nothing
  r = run_kiln({"bake", "job.toml", "-f", "--cache", "cache", "--json"}, d);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(cache_words(r.out)["height"], "miss");  // -f bakes (and stores)
  r = run_kiln({"bake", "job.toml", "-o", "m", "--no-cache", "--json"}, d, "KILN_CACHE=cache");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(cache_words(r.out)["height"], "");
}

// A chain: height -> normals -> detail. After an edit of detail alone, height and normals come
// from the cache, and normals (with what it reads) is baked in memory for detail: the planner
// decides that once the hits are current (a review found a hand-written pass that dropped
// height).
TEST(Cache, AChainOfHitsFeedingAMissBakesWhatTheMissNeeds) {
  fs::path d = scratch("cache_chain");
  // height has no file and normals reads a channel of it that it cannot evaluate itself (not
  // channel 0), so height is baked in memory for whatever bakes normals: the review's case.
  write(d / "job.toml",
        "[job]\noutput_dir = \"out\"\n"
        "[bake.height]\nkind = \"noise\"\nsize = 64\nderivatives = true\n"  // an intermediate: no file
        "[bake.normals]\nkind = \"bump\"\ninput = \"height\"\nchannel = 1\noutput = \"normals.exr\"\n"
        "[bake.detail]\nkind = \"bump\"\ninput = \"normals\"\nchannel = 1\noutput = \"detail.exr\"\n");
  ASSERT_EQ(run_kiln({"bake", "job.toml", "--cache", "cache", "-q", "-o", "a"}, d).code, 0);
  for (const char* shard : {"0/1", "1/2", "0/2"}) {
    const std::string out = kiln::concat("b", shard[0], shard[2]);
    Outcome r = run_kiln({"bake", "job.toml", "--cache", "cache", "-o", out, "--set", "detail.height_scale=2",
                          "--shard", shard, "--json"},
                         d);
    ASSERT_EQ(r.code, 0) << shard << ": " << r.err;
    Outcome plain = run_kiln(
        {"bake", "job.toml", "-o", out + "_plain", "--set", "detail.height_scale=2", "--shard", shard, "-q"}, d);
    ASSERT_EQ(plain.code, 0) << plain.err;
    EXPECT_EQ(listing(d / out).size(), listing(d / (out + "_plain")).size()) << shard;
    for (const auto& f : listing(d / (out + "_plain"))) {
      if (!fs::is_regular_file(d / out / f)) continue;
      EXPECT_EQ(read_file(d / out / f), read_file(d / (out + "_plain") / f)) << f;
    }
  }
}

// The remote level: a bake into one folder puts its entries on the server, as Bazel's HTTP
// protocol has them (files under cas/ by their SHA-256, an ActionResult naming them under ac/); a
// bake on another machine (another first-level folder, another output folder) takes them from it.
TEST(Cache, ARemoteServerGivesOtherMachinesWhatOneBaked) {
  fs::path d = scratch("cache_remote");
  write(d / "job.toml", kJob);
  ASSERT_EQ(run_kiln({"bake", "job.toml", "-o", "plain", "-q"}, d).code, 0);  // no cache: the reference
  CacheTestServer server;
  Outcome r = run_kiln({"bake", "job.toml", "--cache", "first", "--cache", server.url(), "--json"}, d);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(cache_words(r.out),
            (std::map<std::string, std::string>{{"height", "miss"}, {"normals", "miss"}, {"cells", "miss"}}));
  EXPECT_EQ(r.err.find("warning"), std::string::npos) << r.err;  // no warning (the wrote lines only)
  // What the server holds: three entries, each naming files it holds, whose bytes hash to their
  // names and are the bytes of the uncached bake.
  std::map<std::string, std::string> objects = server.objects();
  std::set<std::string> plain_bytes;
  for (const char* f : kOutputs) plain_bytes.insert(read_file(d / "plain" / f));
  std::size_t entries = 0, files = 0;
  for (const auto& [path, bytes] : objects) {
    if (path.rfind("/team/ac/", 0) != 0) continue;
    ++entries;
    for (const auto& [sha, size] : output_files(bytes)) {
      ++files;
      ASSERT_TRUE(objects.count("/team/cas/" + sha)) << sha;
      const std::string& blob = objects["/team/cas/" + sha];
      EXPECT_EQ(kiln::sha256_hex(blob), sha);
      EXPECT_EQ(blob.size(), size);
      EXPECT_TRUE(plain_bytes.count(blob)) << "a stored file that the bake did not write";
    }
  }
  EXPECT_EQ(entries, 3u);
  EXPECT_EQ(files, 4u);
  // Another machine: a dry run says what the server holds, then the bake takes all of it (in
  // chunked replies, as some servers send), with the bytes of the uncached bake.
  server.chunked = true;
  r = run_kiln({"bake", "job.toml", "-o", "second", "-n", "--cache", "other", "--cache", server.url()}, d);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(count_of(r.out, "the remote cache " + server.url() + " holds it"), 3u) << r.out;
  r = run_kiln({"bake", "job.toml", "-o", "second", "-v", "--json", "--cache", "other", "--cache", server.url()}, d);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(cache_words(r.out),
            (std::map<std::string, std::string>{{"height", "hit"}, {"normals", "hit"}, {"cells", "hit"}}));
  EXPECT_EQ(count_of(r.err, "fetched from " + server.url()), 3u) << r.err;
  for (const char* f : kOutputs) EXPECT_EQ(read_file(d / "second" / f), read_file(d / "plain" / f)) << f;
  // The first level keeps what the server gave: a third bake hits there, and asks the server nothing.
  const std::size_t asked = server.requests().size();
  server.get_status = 500;
  r = run_kiln({"bake", "job.toml", "-o", "third", "--json", "--cache", "other", "--cache", server.url()}, d);
  EXPECT_EQ(cache_words(r.out),
            (std::map<std::string, std::string>{{"height", "hit"}, {"normals", "hit"}, {"cells", "hit"}}));
  EXPECT_EQ(r.err.find("warning"), std::string::npos) << r.err;
  EXPECT_EQ(server.requests().size(), asked);
  r = run_kiln({"cache", "stats", "--cache", "other", "--json"}, d);
  EXPECT_CONTAINS(r.out, "\"hits\": 6, \"remote_hits\": 3, \"misses\": 0");
  // KILN_CACHE's URL with a --cache folder: both levels. And a folder whose bound is smaller than
  // the entries: they come from the server straight into place.
  server.get_status = 0;
  r = run_kiln({"bake", "job.toml", "-o", "fourth", "--json", "--cache", "other3", "--cache-max-size", "1KiB"}, d,
               "KILN_CACHE=" + server.url());
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(count_of(r.out, "\"cache_level\": \"remote\""), 3u) << r.out;
  EXPECT_EQ(r.err.find("warning"), std::string::npos) << r.err;
  for (const char* f : kOutputs) EXPECT_EQ(read_file(d / "fourth" / f), read_file(d / "plain" / f)) << f;
  EXPECT_FALSE(fs::exists(d / "other3" / "cas"));  // nothing kept: it would not fit
  // A URL alone: the first level is $XDG_CACHE_HOME/kiln; a user and password go as Basic auth.
  server.basic_auth = true;
  const std::string with_user = "http://kiln:s3cret@127.0.0.1:" + std::to_string(server.port()) + "/team";
  r = run_kiln({"noise", "--basis", "cellular", "--size", "64", "-o", "n.exr", "--cache", with_user, "-v"}, d,
               "XDG_CACHE_HOME=" + (d / "xdg").string());
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(r.err.find("warning"), std::string::npos) << r.err;
  EXPECT_EQ(r.err.find("s3cret"), std::string::npos) << r.err;  // messages hide the password
  EXPECT_TRUE(fs::is_directory(d / "xdg" / "kiln" / "ac"));
  r = run_kiln({"cache", "stats", "--cache", with_user, "--json"}, d, "XDG_CACHE_HOME=" + (d / "xdg").string());
  EXPECT_CONTAINS(r.out, "\"entries\": 1,");
}

// A cache never fails a bake: a server that is down, broken, read-only or corrupt is a warning
// (once), the entries are baked, and the bytes are those of a bake without a cache.
TEST(Cache, ARemoteServerDownBrokenOrReadOnlyIsAMissAndAWarning) {
  fs::path d = scratch("cache_remote_down");
  write(d / "job.toml", kJob);
  ASSERT_EQ(run_kiln({"bake", "job.toml", "-o", "plain", "-q"}, d).code, 0);
  // A port that is bound and not listening, for the whole test: connections to it are refused (a
  // freed port could be taken by another test meanwhile).
  const int bound = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  socklen_t size = sizeof a;
  ASSERT_EQ(::bind(bound, reinterpret_cast<sockaddr*>(&a), sizeof a), 0);
  ASSERT_EQ(::getsockname(bound, reinterpret_cast<sockaddr*>(&a), &size), 0);
  const std::string down_url = "http://127.0.0.1:" + std::to_string(ntohs(a.sin_port)) + "/team";
  Outcome r = run_kiln({"bake", "job.toml", "-o", "down", "--json", "--cache", "c1", "--cache", down_url}, d);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_CONTAINS(r.out,
                  "\"cache_warnings\": [\"cache " + down_url + ": cannot connect to 127.0.0.1:");  // for CI parsers
  EXPECT_EQ(cache_words(r.out),
            (std::map<std::string, std::string>{{"height", "miss"}, {"normals", "miss"}, {"cells", "miss"}}));
  EXPECT_EQ(count_of(r.err, "warning:"), 1u) << r.err;
  EXPECT_CONTAINS(r.err, "cannot connect to 127.0.0.1:");
  for (const char* f : kOutputs) EXPECT_EQ(read_file(d / "down" / f), read_file(d / "plain" / f)) << f;

  ::close(bound);

  CacheTestServer server;
  server.web_page = true;  // a URL that names a web server: not a cache, said once
  r = run_kiln({"bake", "job.toml", "-o", "page", "--json", "--cache", "c0", "--cache", server.url()}, d);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(count_of(r.err, "warning:"), 1u) << r.err;
  EXPECT_CONTAINS(r.err, "is the URL a cache's?");
  EXPECT_LE(server.requests().size(), 3u);  // the three lookups, in parallel; nothing after them
  server.web_page = false;
  const std::size_t before = server.requests().size();

  server.get_status = 500;
  r = run_kiln({"bake", "job.toml", "-o", "broken", "--json", "--cache", "c2", "--cache", server.url()}, d);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(count_of(r.err, "warning:"), 1u) << r.err;
  EXPECT_CONTAINS(r.err, "answered 500; going on without it for this bake");
  EXPECT_LE(server.requests().size() - before, 3u);  // not asked again after the lookups in flight

  server.get_status = 0;
  server.put_status = 403;  // read-only for this client: it reads, and stops storing after one refusal
  r = run_kiln({"bake", "job.toml", "-o", "readonly", "--json", "--cache", "c3", "--cache", server.url()}, d);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(count_of(r.err, "warning:"), 1u) << r.err;
  EXPECT_CONTAINS(r.err, "answered 403; going on without storing there for this bake");
  EXPECT_TRUE(server.objects().empty());
  std::size_t puts = 0;
  for (const auto& q : server.requests()) puts += q.rfind("PUT ", 0) == 0;
  EXPECT_EQ(puts, 1u);

  server.put_status = 200;
  ASSERT_EQ(run_kiln({"bake", "job.toml", "-o", "stored", "-q", "--cache", "c4", "--cache", server.url()}, d).code, 0);
  for (auto& [path, bytes] : server.objects()) {  // a byte flipped in every file the server holds
    if (path.rfind("/team/cas/", 0) != 0) continue;
    std::string flipped = bytes;
    flipped[flipped.size() / 2] ^= 0x5a;
    server.put(path, flipped);
  }
  r = run_kiln({"bake", "job.toml", "-o", "corrupt", "--json", "--cache", "c5", "--cache", server.url()}, d);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(cache_words(r.out),
            (std::map<std::string, std::string>{{"height", "miss"}, {"normals", "miss"}, {"cells", "miss"}}));
  EXPECT_CONTAINS(r.err, "a corrupt copy on the server");
  for (const char* f : kOutputs) EXPECT_EQ(read_file(d / "corrupt" / f), read_file(d / "plain" / f)) << f;
  for (const auto& [path, bytes] : server.objects()) {  // put again, whole
    if (path.rfind("/team/cas/", 0) != 0) continue;
    EXPECT_EQ(kiln::sha256_hex(bytes), path.substr(10)) << path;
  }
  // A file cut short on the server (its HEAD says another size) and an empty entry: baked, and
  // both put again whole.
  std::size_t cut = 0, emptied = 0;
  for (auto& [path, bytes] : server.objects()) {
    if (path.rfind("/team/cas/", 0) == 0 && cut++ == 0) server.put(path, bytes.substr(0, 1000));
    if (path.rfind("/team/ac/", 0) == 0 && emptied++ == 0) server.put(path, "");
  }
  r = run_kiln({"bake", "job.toml", "-o", "cut", "--json", "--cache", "c6", "--cache", server.url()}, d);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_CONTAINS(r.err, "is broken (0 bytes");
  for (const char* f : kOutputs) EXPECT_EQ(read_file(d / "cut" / f), read_file(d / "plain" / f)) << f;
  for (const auto& [path, bytes] : server.objects()) {
    if (path.rfind("/team/cas/", 0) == 0) {
      EXPECT_EQ(kiln::sha256_hex(bytes), path.substr(10)) << path;
    } else {
      EXPECT_FALSE(output_files(bytes).empty()) << path;
    }
  }
}

// A hit whose output cannot be written (a folder of its name) fails as the bake without a cache
// does, with the same report, and takes nothing from the cache for the others.
TEST(Cache, AHitThatCannotLandFailsAsTheBakeWould) {
  fs::path d = scratch("cache_cannot_land");
  write(d / "job.toml", kJob);
  ASSERT_EQ(run_kiln({"bake", "job.toml", "--cache", "cache", "-q"}, d).code, 0);
  fs::create_directories(d / "a" / "normals.exr");
  fs::create_directories(d / "b" / "normals.exr");
  const Outcome plain = run_kiln({"bake", "job.toml", "-o", "b", "--json"}, d);
  const Outcome cached = run_kiln({"bake", "job.toml", "-o", "a", "--json", "--cache", "cache"}, d);
  EXPECT_EQ(plain.code, 2);
  EXPECT_EQ(cached.code, plain.code) << cached.err;
  EXPECT_CONTAINS(cached.err, "job.toml:12:10: error: bake.normals.output cannot write");
  EXPECT_CONTAINS(cached.out, "\"failed\": \"normals\"");
  EXPECT_EQ(fs::exists(d / "a" / "height.exr"), fs::exists(d / "b" / "height.exr"));
}

// bazel-remote answers 200, then cuts a body short whose stored copy fails its checksum: that
// entry's miss (baked, put again whole), not the server's end: the others are hits, and later
// bakes hit it too.
TEST(Cache, ABodyCutShortIsThatEntrysMissAndIsPutAgainWhole) {
  const fs::path d = scratch("cache_cut_short");
  write(d / "job.toml", kJob);
  ASSERT_EQ(run_kiln({"bake", "job.toml", "-o", "plain", "-q"}, d).code, 0);
  CacheTestServer server;
  ASSERT_EQ(run_kiln({"bake", "job.toml", "-o", "first", "-q", "--cache", "c1", "--cache", server.url()}, d).code, 0);
  server.cut_short = kiln::sha256_hex(read_file(d / "plain" / "cells" / "cells.exr"));
  Outcome r = run_kiln({"bake", "job.toml", "-o", "second", "--json", "--cache", "c2", "--cache", server.url()}, d);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(cache_words(r.out),
            (std::map<std::string, std::string>{{"height", "hit"}, {"normals", "hit"}, {"cells", "miss"}}));
  EXPECT_CONTAINS(r.err, "came cut short after");
  EXPECT_EQ(count_of(r.err, "warning:"), 1u) << r.err;
  for (const char* f : kOutputs) EXPECT_EQ(read_file(d / "second" / f), read_file(d / "plain" / f)) << f;
  // Put again whole (not trusted to HEAD, which says its size): a later bake from an empty first
  // level hits all three.
  std::size_t puts = 0;
  for (const auto& q : server.requests()) puts += q == "PUT /team/cas/" + server.cut_short;
  EXPECT_EQ(puts, 2u);  // the first bake's, and this one's
  server.cut_short.clear();
  r = run_kiln({"bake", "job.toml", "-o", "third", "--json", "--cache", "c3", "--cache", server.url()}, d);
  EXPECT_EQ(cache_words(r.out),
            (std::map<std::string, std::string>{{"height", "hit"}, {"normals", "hit"}, {"cells", "hit"}}));
}

// One output over the server's size limit (413, or bazel-remote's 400): that entry is not stored
// there, and the others are.
TEST(Cache, AFileOverTheServersLimitLeavesOnlyItsEntryUnstored) {
  const fs::path d = scratch("cache_blob_limit");
  write(d / "job.toml", kJob);
  CacheTestServer server;
  server.max_put_bytes = 60000;  // normals.exr (111 KiB) is over it, the rest under
  Outcome r = run_kiln({"bake", "job.toml", "-o", "first", "--cache", "c1", "--cache", server.url()}, d);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_CONTAINS(r.err, ": normals not stored there: PUT cas/");
  EXPECT_CONTAINS(r.err, "answered 413");
  EXPECT_EQ(r.err.find("going on without"), std::string::npos) << r.err;  // storing goes on
  r = run_kiln({"bake", "job.toml", "-o", "second", "--json", "--cache", "c2", "--cache", server.url()}, d);
  EXPECT_EQ(cache_words(r.out),
            (std::map<std::string, std::string>{{"height", "hit"}, {"normals", "miss"}, {"cells", "hit"}}));
}

// Lookups run at once, so a server's latency is paid about once, not once per entry; a server
// that accepts and never answers costs a bake --cache-timeout, once.
TEST(Cache, LookupsRunInParallelAndASilentServerCostsOneTimeout) {
  const fs::path d = scratch("cache_parallel");
  write(d / "job.toml", kJob);
  CacheTestServer server;
  ASSERT_EQ(run_kiln({"bake", "job.toml", "-o", "first", "-q", "--cache", "c1", "--cache", server.url()}, d).code, 0);
  server.latency_ms = 300;
  Outcome r = run_kiln({"bake", "job.toml", "-o", "second", "--json", "--cache", "c2", "--cache", server.url()}, d);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(cache_words(r.out),
            (std::map<std::string, std::string>{{"height", "hit"}, {"normals", "hit"}, {"cells", "hit"}}));
  EXPECT_GE(server.most_at_once(), 3);  // the three lookups at once
  // Accepts, never answers: the wait is bounded by --cache-timeout, said once, and the bake goes on.
  const int silent = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  socklen_t size = sizeof a;
  ASSERT_EQ(::bind(silent, reinterpret_cast<sockaddr*>(&a), sizeof a), 0);
  ASSERT_EQ(::listen(silent, 16), 0);  // the kernel completes connections; nothing reads them
  ASSERT_EQ(::getsockname(silent, reinterpret_cast<sockaddr*>(&a), &size), 0);
  const std::string url = "http://127.0.0.1:" + std::to_string(ntohs(a.sin_port)) + "/k";
  r = run_kiln({"bake", "job.toml", "-o", "third", "--cache", "c3", "--cache", url, "--cache-timeout", "500ms"}, d);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(count_of(r.err, "warning:"), 1u) << r.err;
  EXPECT_CONTAINS(r.err, "no answer for 0.5 s (--cache-timeout); going on without it for this bake");
  ::close(silent);
  r = run_kiln({"bake", "job.toml", "--cache", "c4", "--cache", url, "--cache-timeout", "soon"}, d);
  EXPECT_EQ(r.code, 1);
  EXPECT_CONTAINS(r.err, "--cache-timeout soon: a time from 1 ms to an hour");
}

// kiln cache stats asks the server too; -v names each file put.
TEST(Cache, StatsSayHowTheServerIsAndVerboseNamesEachPut) {
  const fs::path d = scratch("cache_stats_remote");
  write(d / "job.toml", kJob);
  CacheTestServer server;
  Outcome r = run_kiln({"bake", "job.toml", "-v", "--cache", "c1", "--cache", server.url()}, d);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(count_of(r.err, ": put cas/"), 4u) << r.err;  // four files
  EXPECT_EQ(count_of(r.err, ": put ac/"), 3u) << r.err;   // three entries
  r = run_kiln({"cache", "stats", "--cache", "c1", "--cache", server.url()}, d);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_CONTAINS(r.out, "remote: " + server.url() + ": answers (");
  r = run_kiln({"cache", "stats", "--cache", "c1", "--cache", "http://127.0.0.1:9/k", "--json"}, d);
  EXPECT_EQ(r.code, 0) << r.err;  // the folder's figures stand; the server's state is one of them
  EXPECT_CONTAINS(r.out,
                  "\"remote\": {\"url\": \"http://127.0.0.1:9/k\", \"answers\": false, \"error\": \"cannot connect");
}
