// The fuzzer's seed corpus and every input it ever crashed on (tests/fuzz/regressions), run
// through the parser as the fuzz target runs them: each ends in a parsed job or a kiln::Error with
// a message, never another exception. Runs in every build, sanitizers or not.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <iterator>

#include "kiln/bakers/baker.h"
#include "kiln/job/graph.h"
#include "kiln/job/job.h"

namespace fs = std::filesystem;

TEST(FuzzCorpus, EveryInputParsesOrFailsWithAMessage) {
  const auto kinds = kiln::bakers::all_schemas();
  int files = 0;
  for (const char* dir : {"tests/fuzz/corpus", "tests/fuzz/regressions"}) {
    for (const auto& entry : fs::directory_iterator(fs::path(KILN_SOURCE_DIR) / dir)) {
      if (entry.path().filename() == "README.md") continue;
      std::ifstream f(entry.path(), std::ios::binary);
      const std::string text{std::istreambuf_iterator<char>(f), {}};
      ++files;
      try {
        const kiln::job::Job job = kiln::job::parse_job_text(text, entry.path(), kinds, {});
        for (const auto& e : job.entries) (void)e.keys_hash();
        (void)kiln::job::plan(job, {});
      } catch (const kiln::Error& e) {
        EXPECT_GT(std::string(e.what()).size(), 10u) << entry.path();
      } catch (const std::exception& e) {
        ADD_FAILURE() << entry.path() << ": escaped as " << e.what();
      }
    }
  }
  EXPECT_GE(files, 8);
}
