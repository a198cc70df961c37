#pragma once
// The task graph of a job: entries use each other's results through `input = "NAME"`.
#include <string>
#include <vector>

#include "kiln/job/job.h"

namespace kiln::job {

struct Plan {
  std::vector<std::size_t> order;    // entry indices to bake, dependencies first
  std::vector<std::string> skipped;  // entry names not baked, each "name: reason"
};

// What `targets` need (all entries with an output when `targets` is empty), in dependency order.
// Unknown targets and cycles are errors (exit 1); a cycle is reported with its path.
Plan plan(const Job& job, const std::vector<std::string>& targets);

}  // namespace kiln::job
