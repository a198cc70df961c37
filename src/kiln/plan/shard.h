#pragma once
// Shards: one of N machines' share of a job's outputs, counted from 0 as Kubernetes' and Slurm's
// array indices are.
#include <string>
#include <utility>

#include "kiln/job/job.h"

namespace kiln::plan {

// "I/N" or "auto" (shard_from_environment) -> (index, count); "" is the whole job, (0, 1).
// `count` is --shard-count, for engines that do not say it. Throws (exit 1) on anything else,
// naming the option as `style` spells it (--shard, or Python's shard=).
std::pair<int, int> parse_shard(const std::string& text, int count, job::Spelling style = job::Spelling::Flags);

// The shard index and count from the environment of a batch engine: Kubernetes Indexed Jobs
// (JOB_COMPLETION_INDEX; the count from `count`), Slurm arrays, GitLab parallel (CI_NODE_INDEX
// counts from 1). Throws (exit 1) when none is set.
std::pair<int, int> shard_from_environment(int count, job::Spelling style = job::Spelling::Flags);

}  // namespace kiln::plan
