// libFuzzer target: any bytes as a job file, through TOML parsing, every kind's schema and
// cross-key checks, recipes and the task graph. Bad input must end in kiln::Error (a message and
// an exit code); anything else (a crash, a sanitizer report, another exception) is a bug.
// docs/HARDENING.md says how to run it; tests/fuzz/regressions holds what it found.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "kiln/bakers/baker.h"
#include "kiln/job/graph.h"
#include "kiln/job/job.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const auto kinds = kiln::bakers::all_schemas();
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  try {
    const kiln::job::Job job = kiln::job::parse_job_text(text, "fuzz.toml", kinds, {});
    for (const auto& e : job.entries) (void)e.keys_hash();
    (void)kiln::job::plan(job, {});
  } catch (const kiln::Error&) {
  }
  return 0;
}
