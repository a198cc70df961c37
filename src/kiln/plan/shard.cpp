#include "kiln/plan/shard.h"

#include <cstdlib>
#include <optional>

#include "kiln/core/error.h"
#include "kiln/core/text.h"

namespace kiln::plan {

namespace {

// The options as the caller spells them: the command line's flags or Python's keywords.
struct ShardSpelling {
  std::string shard, count, use;
};
ShardSpelling spelled(job::Spelling style) {
  if (style == job::Spelling::Keywords) return {"shard=", "shard_count=N", "shard=\"I/N\""};
  return {"--shard ", "--shard-count N", "--shard I/N"};
}

}  // namespace

std::pair<int, int> parse_shard(const std::string& text, int count, job::Spelling style) {
  if (text.empty()) return {0, 1};
  if (text == "auto") return shard_from_environment(count, style);
  const auto slash = text.find('/');
  try {
    if (slash != std::string::npos) {
      std::size_t a = 0, b = 0;
      const int i = std::stoi(text.substr(0, slash), &a), n = std::stoi(text.substr(slash + 1), &b);
      if (a == slash && b == text.size() - slash - 1 && n >= 1 && i >= 0 && i < n) return {i, n};
    }
  } catch (...) {
  }
  throw Error(ExitCode::BadUsage,
              concat(spelled(style).shard, text, ": expected I/N with 0 <= I < N (e.g. 0/4), or auto"));
}

std::pair<int, int> shard_from_environment(int count, job::Spelling style) {
  const ShardSpelling says = spelled(style);
  const std::string automatic = says.shard + "auto";
  auto env = [&](const char* name) -> std::optional<long long> {
    const char* v = std::getenv(name);
    if (!v || !*v) return std::nullopt;
    char* end = nullptr;
    const long long n = std::strtoll(v, &end, 10);
    if (*end) throw Error(ExitCode::BadUsage, concat(automatic, ": ", name, " = '", v, "' is not an integer"));
    return n;
  };
  auto checked = [&](long long index, long long n, const char* from) {
    if (n < 1 || index < 0 || index >= n)
      throw Error(ExitCode::BadUsage, concat(automatic, ": ", from, " gives shard ", index, " of ", n));
    return std::pair<int, int>{int(index), int(n)};
  };
  if (auto i = env("JOB_COMPLETION_INDEX")) {
    if (count < 1)
      throw Error(ExitCode::BadUsage,
                  concat(automatic, ": a Kubernetes Indexed Job (JOB_COMPLETION_INDEX) needs the count as ", says.count,
                         " (the Job's completions)"));
    return checked(*i, count, "JOB_COMPLETION_INDEX");
  }
  if (auto i = env("SLURM_ARRAY_TASK_ID")) {
    auto n = env("SLURM_ARRAY_TASK_COUNT");
    auto first = env("SLURM_ARRAY_TASK_MIN");
    if (!n)
      throw Error(ExitCode::BadUsage,
                  concat(automatic, ": SLURM_ARRAY_TASK_ID is set but SLURM_ARRAY_TASK_COUNT is not"));
    return checked(*i - first.value_or(0), *n, "SLURM_ARRAY_TASK_ID");
  }
  if (auto i = env("CI_NODE_INDEX")) {
    auto n = env("CI_NODE_TOTAL");
    if (!n) throw Error(ExitCode::BadUsage, concat(automatic, ": CI_NODE_INDEX is set but CI_NODE_TOTAL is not"));
    return checked(*i - 1, *n, "CI_NODE_INDEX (counting from 1)");
  }
  throw Error(ExitCode::BadUsage, concat(automatic,
                                         ": none of JOB_COMPLETION_INDEX (Kubernetes), SLURM_ARRAY_TASK_ID (Slurm), "
                                         "CI_NODE_INDEX (GitLab) is set; use ",
                                         says.use));
}

}  // namespace kiln::plan
