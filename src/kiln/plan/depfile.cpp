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

std::string depfile_text(const job::Job& job, const std::vector<PlannedTask>& tasks, int shard) {
  std::string outs, deps = make_escaped(std::filesystem::absolute(job.file).lexically_normal().string());
  std::set<std::string> seen;
  for (const auto& t : tasks) {
    const bool current = t.action == Action::Bake || t.action == Action::UpToDate;
    if (t.shard == shard && !t.for_others && current)
      for (const auto& o : t.outputs) {
        if (!outs.empty()) outs += ' ';
        outs += make_escaped(o);
      }
    if (current)
      for (const auto& f : t.files)
        if (seen.insert(f).second) deps += concat(" ", make_escaped(f));
  }
  return outs + ": " + deps + "\n";
}

}  // namespace kiln::plan
