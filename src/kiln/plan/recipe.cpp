#include "kiln/plan/recipe.h"

#include <algorithm>

#include "kiln/core/hash.h"
#include "kiln/core/text.h"
#include "kiln/core/version.h"

namespace kiln::plan {

std::string entry_recipe(const job::Job& job, const job::Entry& e) {
  std::string s = e.recipe();
  for (const auto& in : e.inputs) s += entry_recipe(job, *job.find(in));
  for (const auto& [key, files] : job.file_inputs(e))
    for (const auto& path : files)
      s += concat("# bake.", e.name, ".", key, " ", path.lexically_relative(job.input_dir).generic_string(),
                  ": fnv1a64 ", hash_file(path.string()), "\n");
  return s;
}

std::string stamped_recipe(const job::Job& job, const job::Entry& e, const std::string& device) {
  return concat(entry_recipe(job, e), "# kiln ", kVersion, " on ", device, "\n");
}

std::string change_reason(const std::string& old_recipe, const std::string& new_recipe, const std::string& name) {
  const auto a = split(old_recipe, '\n'), b = split(new_recipe, '\n');
  std::string section;
  for (std::size_t i = 0; i < std::max(a.size(), b.size()); ++i) {
    const std::string& line = i < b.size() ? b[i] : a[i];
    if (!line.empty() && line[0] == '[') section = line.substr(1, line.find(']') - 1);
    if (i < a.size() && i < b.size() && a[i] == b[i]) continue;
    if (line.rfind("# kiln ", 0) == 0) return "kiln's version or device changed";
    if (line.rfind("# bake.", 0) == 0) {  // "# bake.NAME.KEY PATH: fnv1a64 HASH"
      const auto space = line.find(' ', 2), colon = line.rfind(": fnv1a64");
      return concat("input ", line.substr(space + 1, colon - space - 1), " changed");
    }
    const std::string entry = section.rfind("bake.", 0) == 0 ? section.substr(5) : section;
    if (entry != name) return concat("entry ", entry, " changed");
    const auto eq = line.find(" = ");
    return eq == std::string::npos ? "its recipe changed" : concat("key ", line.substr(0, eq), " changed");
  }
  return "its recipe hash differs";
}

}  // namespace kiln::plan
