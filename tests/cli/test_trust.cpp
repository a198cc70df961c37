// Outputs are what kiln says they are: a damaged output is stale and named by kiln verify, two
// entries never write one file, and check says before a bake all that the bake would refuse.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>

#include "cli_support.h"
#include "kiln/core/text.h"
#include "kiln/io/exr.h"
#include "kiln/io/images.h"
#include "support/test_support.h"

namespace fs = std::filesystem;
using namespace kiln::clitest;
using kiln::concat;

namespace {

// Overwrites `count` bytes at `offset` of a file, its size kept.
void scribble(const fs::path& p, std::size_t offset, std::size_t count) {
  std::fstream f(p, std::ios::in | std::ios::out | std::ios::binary);
  f.seekp(std::streamoff(offset));
  for (std::size_t i = 0; i < count; ++i) f.put('\x5a');
}

}  // namespace

TEST(Trust, ATruncatedOutputIsStaleAndRebakedWhole) {
  // The reproduction: an output cut short after kiln wrote it (a CI artifact restore).
  const fs::path d = scratch("trust_truncated");
  const std::vector<std::string> bake = {"noise", "--size", "256", "-o", "t.exr"};
  ASSERT_EQ(run_kiln(bake, d).code, 0);
  const auto whole = fs::file_size(d / "t.exr");
  Outcome again = run_kiln(bake, d);
  ASSERT_EQ(again.code, 0) << again.err;
  EXPECT_CONTAINS(again.err, "up to date");  // untouched: not rebaked
  fs::resize_file(d / "t.exr", 20000);
  Outcome r = run_kiln({"noise", "--size", "256", "-o", "t.exr", "--json"}, d);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_CONTAINS(r.out, "\"status\": \"baked\"");
  EXPECT_CONTAINS(r.out, "t.exr: its content changed since kiln wrote it (20000 bytes, " + std::to_string(whole));
  EXPECT_EQ(fs::file_size(d / "t.exr"), whole);
  EXPECT_EQ(kiln::io::read_image(d / "t.exr").width, 256);  // readable again
}

TEST(Trust, AnOutputEditedInPlaceIsStaleEvenWithItsHeaderKept) {
  // Bytes changed past the header (another tool's edit keeps the recipe attributes), size kept.
  const fs::path d = scratch("trust_edited");
  std::ofstream(d / "job.toml") << "[bake.h]\nkind = \"noise\"\nsize = 64\n"
                                   "[bake.n]\nkind = \"bump\"\ninput = \"h\"\nmap = \"normal\"\n"
                                   "output = \"n.exr\"\nexport = \"n.png\"\n";
  ASSERT_EQ(run_kiln({"bake", "job.toml"}, d).code, 0);
  const auto size = fs::file_size(d / "n.png");
  scribble(d / "n.png", size - 200, 16);
  fs::last_write_time(d / "n.png", fs::last_write_time(d / "n.png") + std::chrono::seconds(3));
  Outcome dry = run_kiln({"bake", "job.toml", "-n"}, d);
  ASSERT_EQ(dry.code, 0) << dry.err;
  EXPECT_CONTAINS(dry.out, "n: bake (" + (d / "n.png").string() + ": its content changed since kiln wrote it)");
  // kiln verify names it (exit 3), for the job and for the folder, and --json says the same.
  Outcome v = run_kiln({"verify", "job.toml"}, d);
  EXPECT_EQ(v.code, 3);
  EXPECT_CONTAINS(v.err, "n.png: damaged: its content changed since kiln wrote it");
  EXPECT_EQ(v.err.find("n.exr: damaged"), std::string::npos) << v.err;
  Outcome folder = run_kiln({"verify", "--json"}, d);
  EXPECT_EQ(folder.code, 3);
  EXPECT_CONTAINS(folder.out, "\"status\": \"damaged\"");
  EXPECT_CONTAINS(folder.out, "\"intact\": 1,\n  \"damaged\": 1,");
  EXPECT_CONTAINS(folder.out, "\"exit_code\": 3");
  EXPECT_EQ(std::count(folder.out.begin(), folder.out.end(), '{'), 3);  // one JSON document, no error object
  // The bake rebakes it, and then all is intact.
  ASSERT_EQ(run_kiln({"bake", "job.toml"}, d).code, 0);
  Outcome ok = run_kiln({"verify", "job.toml", "n"}, d);
  EXPECT_EQ(ok.code, 0) << ok.err;
  EXPECT_CONTAINS(ok.out, "verified 2 outputs: all intact");
}

TEST(Trust, ACopiedFolderIsIntactByItsDigestsAndAForeignFileIsNot) {
  // cp without -p gives every file a new time: the digests vouch for them, and the next bake
  // records the new times (so the one after hashes nothing). A file kiln never wrote is not trusted.
  const fs::path d = scratch("trust_copied");
  std::ofstream(d / "job.toml") << "[job]\noutput_dir = \"out\"\n[bake.n]\nkind = \"noise\"\nsize = 32\n"
                                   "output = \"n.exr\"\n";
  ASSERT_EQ(run_kiln({"bake", "job.toml"}, d).code, 0);
  ASSERT_EQ(run_shell("sleep 0.05 && cp -r out copy && rm -r out && mv copy out", d).first, 0);
  Outcome r = run_kiln({"bake", "job.toml"}, d);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_CONTAINS(r.err, "n: up to date");
  EXPECT_EQ(run_kiln({"verify", "out"}, d).code, 0);
  // An EXR with kiln's recipe that kiln did not write there (the log lost): rebaked.
  fs::remove(d / "out" / ".kiln_log");
  Outcome foreign = run_kiln({"bake", "job.toml", "-n"}, d);
  EXPECT_CONTAINS(foreign.out, "n.exr: no record of its content in .kiln_log");
  Outcome v = run_kiln({"verify", "job.toml"}, d);
  EXPECT_EQ(v.code, 3);
  EXPECT_CONTAINS(v.err, "n.exr: unrecorded");
}

TEST(Trust, VerifyRefusesWhatItCannotVerify) {
  const fs::path d = scratch("trust_verify_usage");
  // A folder with no log in it or below it, and a path that is not there: each said, in one run.
  fs::create_directories(d / "empty");
  Outcome none = run_kiln({"verify", "empty", "nowhere.exr"}, d);
  EXPECT_EQ(none.code, 3) << none.err;
  EXPECT_CONTAINS(none.err, "empty: unrecorded: a folder with no .kiln_log in it or below it");
  EXPECT_CONTAINS(none.err, "nowhere.exr: missing: no such file or folder");
  EXPECT_CONTAINS(none.err, "2 of 2 paths checked are not an output as kiln wrote it (the first: empty)");
  std::ofstream(d / "job.toml") << "[bake.n]\nkind = \"noise\"\nsize = 32\noutput = \"n.exr\"\n";
  Outcome missing = run_kiln({"verify", "job.toml"}, d);  // not baked yet
  EXPECT_EQ(missing.code, 3);
  EXPECT_CONTAINS(missing.err, "n.exr: missing");
  Outcome typo = run_kiln({"verify", "job.toml", "nn"}, d);
  EXPECT_EQ(typo.code, 1);
  EXPECT_CONTAINS(typo.err, "nn");
  fs::copy_file(d / "job.toml", d / "JOB.TOML");  // a job file by its extension, in any case
  Outcome upper = run_kiln({"verify", "JOB.TOML"}, d);
  EXPECT_EQ(upper.code, 3);
  EXPECT_CONTAINS(upper.err, "n.exr: missing: no such file");
}

TEST(Trust, VerifyFindsLogsBelowAFolderAndADamagedOutputIsRebakedThoughItsStatMatches) {
  // Outputs in sub-folders; one damaged in place with its size and time restored (bit rot, or a
  // restore that keeps times): the plan's stat alone trusts it, verify hashes it and ends its
  // record, so the bake after verify rebakes it.
  const fs::path d = scratch("trust_verify_below");
  std::ofstream(d / "job.toml") << "[job]\noutput_dir = \"out\"\n"
                                   "[bake.a]\nkind = \"noise\"\nsize = 32\noutput = \"a/a.exr\"\n"
                                   "[bake.b]\nkind = \"noise\"\nsize = 32\nfrequency = 3\noutput = \"b/deep/b.exr\"\n";
  ASSERT_EQ(run_kiln({"bake", "job.toml"}, d).code, 0);
  Outcome all = run_kiln({"verify", "out"}, d);
  EXPECT_EQ(all.code, 0) << all.err;
  EXPECT_CONTAINS(all.out, "verified 2 outputs: all intact");
  const fs::path b = d / "out" / "b" / "deep" / "b.exr";
  const auto when = fs::last_write_time(b);
  scribble(b, fs::file_size(b) - 100, 8);
  fs::last_write_time(b, when);
  Outcome trusted = run_kiln({"bake", "job.toml", "-n"}, d);
  EXPECT_CONTAINS(trusted.out, "b: up to date");  // by its stat: no digest asked
  Outcome v = run_kiln({"verify", "out"}, d);
  EXPECT_EQ(v.code, 3);
  EXPECT_CONTAINS(v.err, "out/b/deep/b.exr: damaged: its content changed since kiln wrote it");  // as given
  EXPECT_CONTAINS(v.err, "1 of 2 paths checked is not an output as kiln wrote it (the first: out/b/deep/b.exr)");
  Outcome dry = run_kiln({"bake", "job.toml", "-n"}, d);
  EXPECT_CONTAINS(dry.out,
                  "b: bake (" + b.string() + ": its content changed since kiln wrote it (found by kiln verify)");
  EXPECT_CONTAINS(dry.out, "a: up to date");
  Outcome again = run_kiln({"verify", "out/"}, d);  // still named until rebaked
  EXPECT_CONTAINS(again.err,
                  "out/b/deep/b.exr: damaged: its content changed since kiln wrote it (found by kiln verify)");
  ASSERT_EQ(run_kiln({"bake", "job.toml"}, d).code, 0);
  EXPECT_EQ(run_kiln({"verify", "job.toml"}, d).code, 0);
}

namespace {

// A one-channel 8-bit PNG of w x h, written byte by byte (zlib's stored blocks, CRC-32 of each
// chunk): no image library in the test.
void write_gray_png(const fs::path& p, int w, int h) {
  auto crc32 = [](const std::string& bytes) {
    std::uint32_t c = 0xffffffffu;
    for (unsigned char b : bytes) {
      c ^= b;
      for (int k = 0; k < 8; ++k) c = (c >> 1) ^ (0xedb88320u & (0u - (c & 1u)));
    }
    return c ^ 0xffffffffu;
  };
  auto be32 = [](std::uint32_t v) { return std::string{char(v >> 24), char(v >> 16), char(v >> 8), char(v)}; };
  auto chunk = [&](const std::string& type, const std::string& data) {
    return be32(std::uint32_t(data.size())) + type + data + be32(crc32(type + data));
  };
  std::string raw;
  for (int y = 0; y < h; ++y) raw += '\0' + std::string(std::size_t(w), char(100 + y % 50));
  // zlib: header, stored blocks of at most 65535 bytes, Adler-32.
  std::string z = "\x78\x01";
  for (std::size_t at = 0; at < raw.size();) {
    const std::size_t n = std::min<std::size_t>(65535, raw.size() - at);
    z += char(at + n == raw.size());
    z += char(n & 0xff), z += char(n >> 8), z += char(~n & 0xff), z += char((~n >> 8) & 0xff);
    z += raw.substr(at, n);
    at += n;
  }
  std::uint32_t a = 1, b = 0;
  for (unsigned char c : raw) a = (a + c) % 65521, b = (b + a) % 65521;
  z += be32(b << 16 | a);
  const std::string ihdr = be32(std::uint32_t(w)) + be32(std::uint32_t(h)) + std::string("\x08\x00\x00\x00\x00", 5);
  std::ofstream(p, std::ios::binary) << std::string("\x89PNG\r\n\x1a\n", 8) << chunk("IHDR", ihdr) << chunk("IDAT", z)
                                     << chunk("IEND", "");
}

}  // namespace

TEST(Trust, CheckSaysEveryErrorABakeWouldMeetWithItsPlace) {
  // The five, in one job: each found from headers and keys alone, before anything bakes.
  const fs::path d = scratch("trust_check_all");
  ASSERT_EQ(run_kiln({"noise", "--size", "256", "-o", "n256.exr", "-q"}, d).code, 0);
  ASSERT_EQ(run_kiln({"noise", "--size", "512", "-o", "n512.exr", "-q"}, d).code, 0);
  ASSERT_EQ(run_kiln({"noise", "--size", "64,32", "-o", "pano.exr", "-q"}, d).code, 0);
  write_gray_png(d / "g.png", 64, 64);
  std::ofstream(d / "job.toml")
      << "[bake.r]\nkind = \"rd\"\nsize = 32\nsteps = 10\ninit = \"n256.exr\"\noutput = \"r.exr\"\n"      // 1-6
         "[bake.b]\nkind = \"bump\"\ninput = \"g.png\"\nchannel = 3\noutput = \"b.exr\"\n"                // 7-11
         "[bake.p]\nkind = \"preview\"\ninput = \"pano.exr\"\nbump = \"n256.exr\"\noutput = \"p.exr\"\n"  // 12-16
         "[bake.d]\nkind = \"bump\"\ninput = \"n256.exr\"\n"                                              // 17-19
         "[bake.q]\nkind = \"preview\"\ninput = \"pano.exr\"\nheight = \"n512.exr\"\nbump = \"d\"\n"      // 20-23
         "bump_method = \"exact\"\noutput = \"q.exr\"\n"                                                  // 24-25
         "[bake.c]\nkind = \"preview\"\ninput = \"pano.exr\"\ncamera = [0, 5, 0]\noutput = \"c.exr\"\n"   // 26-30
         "[bake.idle]\nkind = \"noise\"\n";                                                               // 31-32
  Outcome r = run_kiln({"check", "job.toml"}, d);
  EXPECT_EQ(r.code, 3) << r.err;  // the first's (file order): a shape the run would refuse
  for (const std::string& said :
       {":5:8: error: bake.r.init names " + (d / "n256.exr").string() + ", which is 256x256, but the grid is 32x32",
        ":10:11: error: bake.b.channel is 3, but " + (d / "g.png").string() + " is read as 1 channel(s), Y",
        ":15:8: error: bake.p.bump names " + (d / "n256.exr").string() + ", which has 1 channel, but a derivative map",
        ":23:10: error: bake.q.height names " + (d / "n512.exr").string() +
            ", which is 512x512, but the derivative map bake.d is 256x256",
        std::string(":30:10: error: bake.c.camera looks along the up vector (0, 1, 0)")})
    EXPECT_CONTAINS(r.err, "job.toml" + said);
  EXPECT_CONTAINS(r.err, "warning: job.toml:32:1: bake.idle has neither output nor export, and no entry uses it");
  // -n and the bake refuse the job whole, before anything is baked (the key error first: a job
  // file that does not parse is not planned).
  for (const std::vector<std::string>& args :
       {std::vector<std::string>{"bake", "job.toml", "-n"}, {"bake", "job.toml"}}) {
    Outcome refused = run_kiln(args, d);
    EXPECT_EQ(refused.code, 1);
    EXPECT_CONTAINS(refused.err, "job.toml:30:10: error: bake.c.camera looks along the up vector");
  }
  std::ofstream(d / "job.toml", std::ios::app) << "";
  Outcome dry = run_kiln({"bake", "job.toml", "-n", "--set", "c.up=0,0,1"}, d);  // the key fixed: the shapes' errors
  EXPECT_EQ(dry.code, 3);
  EXPECT_CONTAINS(dry.err, "bake.r.init names");
  EXPECT_EQ(listing(d), (std::vector<std::string>{"g.png", "job.toml", "n256.exr", "n512.exr", "pano.exr"}));

  // --json: one object, every error located.
  Outcome j = run_kiln({"check", "job.toml", "--json"}, d);
  EXPECT_EQ(j.code, 3);
  EXPECT_CONTAINS(j.out, "\"ok\": false");
  EXPECT_CONTAINS(j.out, "{\"file\": \"job.toml\", \"line\": 5, \"column\": 8, \"message\": \"bake.r.init names");
  EXPECT_CONTAINS(j.out, "\"line\": 30,");
  EXPECT_EQ(count_of(j.out, "\"message\":"), 6u) << j.out;  // five errors and the warning
  EXPECT_EQ(count_of(j.out, "\"job\":"), 1u);               // one object
  EXPECT_CONTAINS(j.out,
                  "\"warnings\": [\n    {\"file\": \"job.toml\", \"line\": 32, \"column\": 1, \"message\": "
                  "\"bake.idle has neither output nor export");
}

TEST(Trust, CheckGoesOnPastAKeyErrorAndALoneMissingInput) {
  // Errors of the parse (keys) and of the plan (a missing file) and of the plans (shapes), all
  // said; an entry that uses an entry with an error is not checked (its errors would follow).
  const fs::path d = scratch("trust_check_kinds");
  ASSERT_EQ(run_kiln({"noise", "--size", "64", "-o", "h.exr", "-q"}, d).code, 0);
  std::ofstream(d / "job.toml") << "[bake.a]\nkind = \"noise\"\noctaves = 99\noutput = \"a.exr\"\n"
                                   "[bake.user]\nkind = \"bump\"\ninput = \"a\"\noutput = \"u.exr\"\n"
                                   "[bake.b]\nkind = \"bump\"\ninput = \"missing.exr\"\noutput = \"b.exr\"\n"
                                   "[bake.c]\nkind = \"rd\"\nsize = 16\ninit = \"h.exr\"\noutput = \"c.exr\"\n"
                                   "[bake.ok]\nkind = \"noise\"\noutput = \"ok.exr\"\n";
  Outcome r = run_kiln({"check", "job.toml"}, d);
  EXPECT_EQ(r.code, 1) << r.err;
  EXPECT_CONTAINS(r.err, "job.toml:3:11: error: bake.a.octaves");
  EXPECT_CONTAINS(r.err, "job.toml:11:9: error: bake.b.input: no such file");
  EXPECT_CONTAINS(r.err, "job.toml:16:8: error: bake.c.init names");
  EXPECT_EQ(count_of(r.err, "error:"), 3u) << r.err;
}

TEST(Trust, AnUnwritableOutputFolderIsRefusedBeforeTheBakeNamingTheOutput) {
  // Run as another user (nobody) where the tests run as root, who may write anywhere.
  const fs::path d = scratch("trust_unwritable");
  fs::create_directories(d / "out");
  std::ofstream(d / "job.toml") << "[job]\noutput_dir = \"out\"\n[bake.n]\nkind = \"noise\"\nsize = 32\n"
                                   "output = \"n.exr\"\n";
  fs::permissions(d / "out", fs::perms::owner_read | fs::perms::owner_exec | fs::perms::group_read |
                                 fs::perms::group_exec | fs::perms::others_read | fs::perms::others_exec);
  const std::string as = ::geteuid() == 0 ? "setpriv --reuid=65534 --regid=65534 --clear-groups env HOME=/tmp" : "";
  if (::geteuid() == 0 && std::system("command -v setpriv > /dev/null") != 0) GTEST_SKIP() << "no setpriv to drop root";
  for (const std::vector<std::string>& args :
       {std::vector<std::string>{"check", "job.toml"}, {"bake", "job.toml", "-n"}, {"bake", "job.toml"}}) {
    Outcome r = run_kiln(args, d, as);
    EXPECT_EQ(r.code, 2) << args[0] << ": " << r.err;
    EXPECT_CONTAINS(r.err, "job.toml:6:10: error: bake.n.output cannot write " + (d / "out" / "n.exr").string() +
                               ": the folder " + (d / "out").string() + " is not writable (permission denied)");
    EXPECT_EQ(r.err.find("kiln-tmp"), std::string::npos) << r.err;  // the output named, never its temporary
  }
  EXPECT_TRUE(listing(d / "out").empty());
}

TEST(Trust, CheckTakesTheMemoryBudgetItsMessageNamesAndTellsTheSizesApart) {
  const fs::path d = scratch("trust_budget");
  std::ofstream(d / "job.toml") << "[bake.n]\nkind = \"noise\"\nsize = 32768\noutput = \"n.exr\"\n";
  Outcome r = run_kiln({"check", "job.toml"}, d, "KILN_MEMORY_BUDGET=4GiB");
  EXPECT_EQ(r.code, 5) << r.err;
  // 32768^2 floats and the noise's tables: a little over 4 GiB, which one decimal would round to "4.0 GiB".
  EXPECT_CONTAINS(r.err, "needs 4.0002 GiB of device memory, over the memory budget of 4.0000 GiB");
  EXPECT_CONTAINS(r.err, "raise it with --memory-budget");
  Outcome ok = run_kiln({"check", "job.toml", "--memory-budget", "5GiB"}, d, "KILN_MEMORY_BUDGET=4GiB");
  EXPECT_EQ(ok.code, 0) << ok.err;
  // The verdict does not depend on what is on disk: an up-to-date output is checked as a bake of
  // it would be (a small one, baked with room, then checked under a budget it does not fit).
  std::ofstream(d / "small.toml") << "[bake.s]\nkind = \"noise\"\nsize = 512\noutput = \"s.exr\"\n";
  ASSERT_EQ(run_kiln({"bake", "small.toml"}, d).code, 0);
  Outcome tight = run_kiln({"check", "small.toml", "--memory-budget", "64KiB"}, d);
  EXPECT_EQ(tight.code, 5) << tight.err;
  EXPECT_CONTAINS(tight.err, "over the memory budget");
}

TEST(Trust, EmptyPathsAreRefusedNotTakenAsNone) {
  const fs::path d = scratch("trust_empty_paths");
  std::ofstream(d / "job.toml") << "[bake.n]\nkind = \"noise\"\nsize = 32\noutput = \"n.exr\"\n";
  for (const auto& [args, option] : std::vector<std::pair<std::vector<std::string>, std::string>>{
           {{"noise", "-o", ""}, "--output"},
           {{"bake", "job.toml", "--depfile", ""}, "--depfile"},
           {{"bake", "job.toml", "-o", ""}, "--output-dir"}}) {
    Outcome r = run_kiln(args, d);
    EXPECT_EQ(r.code, 1) << option;
    EXPECT_CONTAINS(r.err, option + " '': an empty path");
  }
  EXPECT_EQ(listing(d), (std::vector<std::string>{"job.toml"}));
}

TEST(Trust, AHitHasAStartAndAnEndAndItsOwnStatus) {
  const fs::path d = scratch("trust_hit_events");
  std::ofstream(d / "job.toml") << "[bake.h]\nkind = \"noise\"\nsize = 32\n"
                                   "[bake.n]\nkind = \"bump\"\ninput = \"h\"\noutput = \"n.exr\"\n"
                                   "[bake.m]\nkind = \"noise\"\nsize = 32\noutput = \"m.exr\"\n";
  ASSERT_EQ(run_kiln({"bake", "job.toml", "--cache", "c", "-o", "one", "-q"}, d).code, 0);
  Outcome r = run_kiln({"bake", "job.toml", "--cache", "c", "-o", "two", "--progress", "json", "--json"}, d);
  ASSERT_EQ(r.code, 0) << r.err;
  for (const char* task : {"n", "m"}) {
    EXPECT_CONTAINS(r.err, concat("{\"event\": \"start\", \"task\": \"", task, "\""));
    EXPECT_CONTAINS(r.err, concat("{\"event\": \"end\", \"task\": \"", task, "\", \"status\": \"from the cache\""));
  }
  EXPECT_CONTAINS(r.out, "{\"name\": \"m\", \"kind\": \"noise\", \"status\": \"from the cache\"");
  // An intermediate baked for its user is "baked in memory": nothing of it is written.
  std::ofstream(d / "chain.toml") << "[bake.h]\nkind = \"noise\"\nsize = 32\noutput = \"h.exr\"\n"
                                     "[bake.s]\nkind = \"bump\"\ninput = \"h\"\n"
                                     "[bake.c]\nkind = \"bump\"\ninput = \"s\"\noutput = \"c.exr\"\n";
  r = run_kiln({"bake", "chain.toml", "-o", "three", "--json"}, d);
  EXPECT_CONTAINS(r.out, "{\"name\": \"s\", \"kind\": \"bump\", \"status\": \"baked in memory\"");
  EXPECT_CONTAINS(r.out, "{\"name\": \"h\", \"kind\": \"noise\", \"status\": \"baked\"");
}

TEST(Trust, AnOutputLogThatCannotBeWrittenIsAWarningNamingTheOutput) {
  // A folder in the log's place (as root may write anywhere, mode bits would not stop it): the
  // output is written whole, the warning names it, and the next plan does not trust it.
  const fs::path d = scratch("trust_log_unwritable");
  fs::create_directories(d / ".kiln_log");
  Outcome r = run_kiln({"noise", "--size", "32", "-o", "n.exr"}, d);
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_CONTAINS(r.err,
                  "warning: cannot record " + (d / "n.exr").string() + " in its folder's .kiln_log (cannot open");
  EXPECT_CONTAINS(r.err, "the next bake cannot tell it is intact and bakes it again");
  EXPECT_EQ(kiln::io::read_image(d / "n.exr").width, 32);
  Outcome again = run_kiln({"noise", "--size", "32", "-o", "n.exr", "--json"}, d);
  EXPECT_CONTAINS(again.out, "\"status\": \"baked\"");
  EXPECT_CONTAINS(again.out, "no record of its content in .kiln_log");
}
