// Outputs are what kiln says they are: a damaged output is stale and named by kiln verify, two
// entries never write one file, and check says before a bake all that the bake would refuse.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "cli_support.h"
#include "kiln/core/text.h"
#include "kiln/io/exr.h"
#include "kiln/io/images.h"
#include "support/test_support.h"

namespace fs = std::filesystem;
using namespace kiln::clitest;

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
  Outcome none = run_kiln({"verify"}, d);  // no log here: nothing kiln wrote
  EXPECT_EQ(none.code, 2);
  EXPECT_CONTAINS(none.err, "holds no .kiln_log");
  std::ofstream(d / "job.toml") << "[bake.n]\nkind = \"noise\"\nsize = 32\noutput = \"n.exr\"\n";
  Outcome missing = run_kiln({"verify", "job.toml"}, d);  // not baked yet
  EXPECT_EQ(missing.code, 3);
  EXPECT_CONTAINS(missing.err, "n.exr: missing");
  Outcome typo = run_kiln({"verify", "job.toml", "nn"}, d);
  EXPECT_EQ(typo.code, 1);
  EXPECT_CONTAINS(typo.err, "nn");
}
