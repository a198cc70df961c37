// The output log (plan/output_log.h): a record per output that kiln wrote, checked by the stat
// first and by the digest where the stat differs, shared by processes appending at once.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "kiln/core/hash.h"
#include "kiln/plan/output_log.h"
#include "support/test_support.h"

namespace fs = std::filesystem;
using kiln::plan::OutputState;

namespace {

void write(const fs::path& p, const std::string& text) { std::ofstream(p, std::ios::binary) << text; }

std::string read(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), {}};
}

OutputState state(const fs::path& p, bool always_hash = false) {
  kiln::plan::OutputLogs logs;  // a fresh read of the log, as the next plan makes it
  return logs.check(p, always_hash).state;
}

// Sets a file's mtime `seconds` later than it is: an edit that keeps the size shows in the stat.
void touch_later(const fs::path& p, int seconds) {
  fs::last_write_time(p, fs::last_write_time(p) + std::chrono::seconds(seconds));
}

// Writer w's file i (built by appends: GCC 12 warns falsely of "w" + std::to_string(w)).
fs::path writer_file(const fs::path& dir, int w, int i) {
  std::string name = "w";
  name += std::to_string(w);
  name += '_';
  name += std::to_string(i);
  name += ".exr";
  return dir / name;
}

}  // namespace

TEST(OutputLog, ARecordedFileIsIntactAndEveryChangeOfItsBytesIsSeen) {
  const fs::path dir = kiln::test::fresh_dir("output_log");
  const fs::path f = dir / "a.exr";
  EXPECT_EQ(state(f), OutputState::Missing);
  write(f, std::string(4096, 'x'));
  EXPECT_EQ(state(f), OutputState::Unrecorded);  // written, but not by kiln
  kiln::plan::record_output(f);
  EXPECT_EQ(state(f), OutputState::Intact);
  EXPECT_EQ(state(f, true), OutputState::Intact);
  // The record holds the file's own XXH3-128 and size.
  const auto records = kiln::plan::read_output_log(dir);
  ASSERT_EQ(records.count("a.exr"), 1u);
  EXPECT_EQ(records.at("a.exr").digest, kiln::hash_file(f.string()));
  EXPECT_EQ(records.at("a.exr").size, 4096u);

  // Truncated (a CI artifact cut short).
  fs::resize_file(f, 2000);
  kiln::plan::OutputLogs logs;
  const auto truncated = logs.check(f);
  EXPECT_EQ(truncated.state, OutputState::Changed);
  EXPECT_NE(truncated.reason.find("its content changed since kiln wrote it (2000 bytes, 4096 when written)"),
            std::string::npos)
      << truncated.reason;
  // One byte edited in place, the size kept: the stat differs, so the digest is taken.
  write(f, std::string(4095, 'x') + "y");
  touch_later(f, 5);
  EXPECT_EQ(state(f), OutputState::Changed);
  // The bytes put back, under another time (a copy, a touch): intact by its digest, and marked
  // for a new record, after which the stat alone says so again.
  write(f, std::string(4096, 'x'));
  touch_later(f, 9);
  kiln::plan::OutputLogs again;
  const auto restored = again.check(f);
  EXPECT_EQ(restored.state, OutputState::Intact);
  EXPECT_TRUE(restored.refreshed);
  kiln::plan::record_output(f);
  kiln::plan::OutputLogs after;
  EXPECT_FALSE(after.check(f).refreshed);
}

TEST(OutputLog, AnEditThatKeepsSizeAndTimeIsFoundByAlwaysHashing) {
  // What the stat cannot see (a tool that restores the time), verify's re-hash does.
  const fs::path dir = kiln::test::fresh_dir("output_log_same_stat");
  const fs::path f = dir / "a.png";
  write(f, std::string(1000, 'a'));
  kiln::plan::record_output(f);
  const auto when = fs::last_write_time(f);
  write(f, std::string(999, 'a') + "b");
  fs::last_write_time(f, when);
  EXPECT_EQ(state(f), OutputState::Intact);
  EXPECT_EQ(state(f, true), OutputState::Changed);
}

TEST(OutputLog, ALineCutShortIsPassedOverAndTheLastRecordWins) {
  const fs::path dir = kiln::test::fresh_dir("output_log_lines");
  write(dir / "a.exr", "first");
  kiln::plan::record_output(dir / "a.exr");
  write(dir / "a.exr", "second, longer");
  kiln::plan::record_output(dir / "a.exr");
  EXPECT_EQ(state(dir / "a.exr"), OutputState::Intact);
  // A crash mid-append leaves a line without its newline (and junk): neither is a record.
  std::ofstream(dir / kiln::plan::kOutputLogName, std::ios::app) << "not a record\n0123 12 3";
  const auto records = kiln::plan::read_output_log(dir);
  ASSERT_EQ(records.size(), 1u);
  EXPECT_EQ(records.at("a.exr").size, 14u);
  // The next append starts a line of its own, after the one cut short.
  write(dir / "b.exr", "b");
  kiln::plan::record_output(dir / "b.exr");
  EXPECT_EQ(state(dir / "b.exr"), OutputState::Intact);
  EXPECT_EQ(kiln::plan::read_output_log(dir).size(), 2u);
}

TEST(OutputLog, ProcessesAppendingAtOnceLoseNoRecordAndCompactionKeepsTheLast) {
  // Eight writers of 800 records each into one folder (shards sharing it): 6400 records, about
  // 450 KiB, past the 256 KiB at which the log is compacted, so compaction runs while others append.
  const fs::path dir = kiln::test::fresh_dir("output_log_shared");
  constexpr int kWriters = 8, kFiles = 40, kRounds = 20;
  for (int w = 0; w < kWriters; ++w)
    for (int i = 0; i < kFiles; ++i) write(writer_file(dir, w, i), "0");
  std::vector<pid_t> children;
  for (int w = 0; w < kWriters; ++w) {
    const pid_t pid = ::fork();
    ASSERT_GE(pid, 0);
    if (pid == 0) {
      int failures = 0;
      for (int round = 0; round < kRounds; ++round)
        for (int i = 0; i < kFiles; ++i) {
          const fs::path f = writer_file(dir, w, i);
          write(f, std::string(std::size_t(round + 1), char('a' + w)));  // each round's bytes differ
          try {
            kiln::plan::record_output(f);
          } catch (...) {
            ++failures;
          }
        }
      ::_exit(failures ? 1 : 0);
    }
    children.push_back(pid);
  }
  for (pid_t pid : children) {
    int status = 0;
    ::waitpid(pid, &status, 0);
    EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0);
  }
  // Every file's last record is its last round's: each one is intact, by its digest too.
  const auto records = kiln::plan::read_output_log(dir);
  EXPECT_EQ(records.size(), std::size_t(kWriters * kFiles));
  for (int w = 0; w < kWriters; ++w)
    for (int i = 0; i < kFiles; ++i) {
      const fs::path f = writer_file(dir, w, i);
      EXPECT_EQ(state(f, true), OutputState::Intact) << f;
    }
  // It was compacted: fewer lines than the 6400 appended (one per file, plus what came after).
  const std::string log = read(dir / kiln::plan::kOutputLogName);
  const auto lines = std::count(log.begin(), log.end(), '\n');
  EXPECT_LT(lines, kWriters * kFiles * kRounds);
  for (const auto& e : fs::directory_iterator(dir))  // no temporary of a compaction left behind
    EXPECT_EQ(e.path().filename().string().find("kiln-tmp"), std::string::npos) << e.path();
}
