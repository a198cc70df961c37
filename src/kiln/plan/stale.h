#pragma once
// Files an earlier bake of an entry wrote as parts it no longer makes (the frames of a sequence
// whose `every` changed): they match the output path with other placeholder values, and carry
// this entry's recipe, and their folder's .kiln_log records them as kiln wrote them. Stale files
// look current, so a bake removes them, with their thumbnails.
#include <string>
#include <vector>

#include "kiln/job/job.h"

namespace kiln::plan {

// Sorted paths. Files of other entries, of other names, or not kiln's are never listed. `recipe`
// is the entry's recipe as its files carry it (the planner's: its inputs are hashed once).
std::vector<std::string> stale_files(const job::Job& job, const job::Entry& entry, const std::string& recipe);

}  // namespace kiln::plan
