#pragma once
// Recipes: the text every output carries (kiln:recipe) that says exactly what made it, so that a
// later bake can tell whether the output is current, and if not, why.
#include <string>

#include "kiln/job/job.h"

namespace kiln::plan {

// What made an entry's output: its own keys as canonical TOML, then the recipes of the entries it
// uses, and the content hash of each file it reads. Paths are relative to the folder of the
// entry's output, so that the same output from the same files has the same recipe wherever the
// job is checked out, wherever kiln runs, and however the paths were typed.
std::string entry_recipe(const job::Job& job, const job::Entry& e);

// The recipe an entry's outputs carry: entry_recipe() and the kiln and device that baked it.
std::string stamped_recipe(const job::Job& job, const job::Entry& e, const std::string& device);

// Why an output made from `old_recipe` is stale for `new_recipe`, by the first line that differs,
// named by what it is: "key size changed", "entry NAME changed", "input a.png changed", "kiln's
// version or device changed".
std::string change_reason(const std::string& old_recipe, const std::string& new_recipe, const std::string& name);

}  // namespace kiln::plan
