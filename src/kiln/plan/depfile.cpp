#include "kiln/plan/depfile.h"

#include <filesystem>
#include <set>

#include "kiln/core/text.h"

namespace kiln::plan {

std::string make_escaped(const std::string& path) {
  std::string out;
  for (char c : path) {
    if (c == ' ' || c == '#') out += '\\';
    if (c == '$') out += '$';
    out += c;
  }
  return out;
}

namespace {

std::string named_from(const std::filesystem::path& path, const std::filesystem::path& cwd) {
  const std::filesystem::path p = std::filesystem::absolute(path).lexically_normal();
  const std::filesystem::path relative = p.lexically_relative(cwd.lexically_normal());
  if (!relative.empty() && *relative.begin() != "..") return make_escaped(relative.generic_string());
  return make_escaped(p.string());
}

}  // namespace

std::string depfile_text(const job::Job& job, const std::vector<PlannedTask>& tasks, int shard,
                         const std::filesystem::path& cwd, const std::string& target) {
  std::string outs, deps = named_from(job.file, cwd);
  std::set<std::string> seen;
  for (const auto& t : tasks) {
    const bool current = t.action == Action::Bake || t.action == Action::UpToDate;
    if (t.shard == shard && !t.for_others && current)
      for (const auto& o : t.outputs) {
        if (!outs.empty()) outs += ' ';
        outs += named_from(o, cwd);
      }
    if (current)
      for (const auto& f : t.files)
        if (seen.insert(f).second) deps += concat(" ", named_from(f, cwd));
  }
  return (target.empty() ? outs : make_escaped(target)) + ": " + deps + "\n";
}

}  // namespace kiln::plan
