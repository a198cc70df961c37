#pragma once
// Make-format depfiles, for Make and Ninja: a shard's outputs, then the job file and every file
// they are made from.
#include <filesystem>
#include <string>
#include <vector>

#include "kiln/job/job.h"
#include "kiln/plan/planner.h"

namespace kiln::plan {

// "OUT1 OUT2: JOB IN1 IN2\n" for the tasks of `shard` that are baked or up to date. Paths are as a
// build tool running kiln in `cwd` names them: relative to it where they lie below it (Ninja
// compares the depfile's outputs with its build statements' as written), else absolute.
// `target`, when given, names the rule's target instead of the outputs (as gcc's -MT): a stamp
// file, for Make, which has no restat.
std::string depfile_text(const job::Job& job, const std::vector<PlannedTask>& tasks, int shard,
                         const std::filesystem::path& cwd, const std::string& target = "");

// A path in Make's syntax: spaces and # escaped, $ doubled.
std::string make_escaped(const std::string& path);

}  // namespace kiln::plan
