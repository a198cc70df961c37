#pragma once
// Recipes: the text every output carries (kiln:recipe) that says exactly what made it, so that a
// later bake can tell whether the output is current, and if not, why.
#include <string>

#include "kiln/job/job.h"

namespace kiln::plan {

// What made an entry's output: its own keys as canonical TOML, then the recipes of the entries it
// uses, and the content hash of each file it reads. Neither the output's name and folder nor the
// inputs' folders are in it (an output by its placeholders and extension, "{face}.exr"; an input
// file by its file name, and known by its hash): the
// same output from the same files has the same recipe, and so the same bytes, under any name,
// wherever the job is checked out, wherever kiln runs, and however the paths were typed.
std::string entry_recipe(const job::Job& job, const job::Entry& e);

// The recipe an entry's outputs carry: entry_recipe() and the kiln and device that baked it.
std::string stamped_recipe(const job::Job& job, const job::Entry& e, const std::string& device);

// Why an output made from `old_recipe` is stale for `new_recipe`, by the first line that differs,
// named by what it is: "key size changed", "entry NAME changed", "input a.png changed", "kiln's
// version or device changed".
std::string change_reason(const std::string& old_recipe, const std::string& new_recipe, const std::string& name);

}  // namespace kiln::plan
