#include "kiln/plan/stale.h"

#include <algorithm>
#include <cctype>
#include <regex>
#include <set>

#include "kiln/bakers/baker.h"
#include "kiln/core/text.h"
#include "kiln/io/exr.h"
#include "kiln/io/images.h"
#include "kiln/plan/output_log.h"

namespace kiln::plan {

namespace fs = std::filesystem;

namespace {

// The line `key = ...` of a recipe's own entry (before the recipes of its inputs), or "".
std::string own_line(const std::string& recipe, std::string_view key) {
  const std::size_t end = std::min(recipe.find("\n[bake.", 1), recipe.size());
  const std::size_t at = recipe.find(concat("\n", key, " = "));
  if (at == std::string::npos || at >= end) return {};
  return recipe.substr(at, recipe.find('\n', at + 1) - at);
}

}  // namespace

std::vector<std::string> stale_files(const job::Job& job, const job::Entry& entry, const std::string& recipe) {
  std::vector<std::string> stale;
  OutputLogs logs;
  const job::EntryFiles files = job::entry_files(job, entry, bakers::output_parts(entry));
  const std::set<fs::path> current(files.outputs.begin(), files.outputs.end());
  for (const char* key : {"output", "export"}) {
    const fs::path pattern = job.output_path(entry, key);
    const std::string name = pattern.filename().string();
    if (pattern.empty() || !job::holds_placeholder(name) || job::holds_placeholder(pattern.parent_path().string()))
      continue;
    // The file name with each placeholder matching the values it takes: numbers for {frame} and
    // {mip}, the six face names for {face} (spec_{mip}.exr is not spec_0_tiny.exr).
    std::string expression;
    for (std::size_t at = 0; at < name.size();) {
      std::size_t next = std::string::npos, length = 0;
      std::string_view placeholder;
      for (std::string_view p : job::kPlaceholders)
        if (auto found = name.find(p, at); found < next) next = found, length = p.size(), placeholder = p;
      const std::string literal = name.substr(at, next == std::string::npos ? std::string::npos : next - at);
      for (char c : literal)
        expression += std::isalnum(static_cast<unsigned char>(c)) ? std::string(1, c) : concat("\\", c);
      if (next == std::string::npos) break;
      if (placeholder == job::kFacePlaceholder) {
        expression += "(";
        for (const char* face : job::kFaceNames) expression += concat(face == job::kFaceNames[0] ? "" : "|", face);
        expression += ")";
      } else {
        expression += "[0-9]+";
      }
      at = next + length;
    }
    // ... and it was written for an output of this form (the same placeholders): one-shot commands
    // all name their entry after the command, so the entry's name alone does not say whose a
    // file is (`kiln ibl -o 3.exr` writes a single file that spec_{mip}.exr's pattern matches).
    const std::string written_for = own_line(recipe, key);
    const std::regex matches(expression);
    const std::set<fs::path> made(key == std::string("output") ? files.outputs.begin() : files.exports.begin(),
                                  key == std::string("output") ? files.outputs.end() : files.exports.end());
    std::error_code ec;
    for (const auto& file : fs::directory_iterator(pattern.parent_path(), ec)) {
      const fs::path path = file.path().lexically_normal();
      if (made.count(path) || current.count(path) || !std::regex_match(path.filename().string(), matches)) continue;
      std::string theirs;  // the file's recipe
      try {
        for (const auto& [k, v] :
             path.extension() == ".exr" ? io::read_exr_string_attributes(path) : io::read_kiln_attributes(path))
          if (k == "kiln:recipe") theirs = v;
      } catch (const Error&) {
        continue;  // not kiln's, or unreadable: leave it
      }
      if (theirs.rfind(concat("[bake.", entry.name, "]\n"), 0) != 0) continue;
      if (own_line(theirs, key) != written_for) continue;
      // ... and kiln wrote it there, as it is: a copy kept under a frame's name, or a file edited
      // since, is the user's (its folder's .kiln_log has no record of it, or another).
      if (logs.check(path).state != OutputState::Intact) continue;
      stale.push_back(path.string());
      // Its --preview thumbnail goes with it (a thumbnail says which file it shows).
      const fs::path thumb = job::thumbnail_path(path);
      if (path.extension() == ".exr" && fs::is_regular_file(thumb, ec)) {
        try {
          for (const auto& [k, v] : io::read_kiln_attributes(thumb))
            if (k == "kiln:recipe" && v.rfind(concat("thumbnail of ", path.filename().string(), " ("), 0) == 0)
              stale.push_back(thumb.string());
        } catch (const Error&) {
        }
      }
    }
  }
  std::sort(stale.begin(), stale.end());
  return stale;
}

}  // namespace kiln::plan
