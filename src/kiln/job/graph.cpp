#include "kiln/job/graph.h"

#include <algorithm>

#include "kiln/core/text.h"

namespace kiln::job {

namespace {

enum class Mark { None, Visiting, Done };

struct Walker {
  const Job& job;
  std::vector<Mark> marks;
  std::vector<std::size_t> stack;
  std::vector<std::size_t> order;

  std::size_t index(const std::string& name) const {
    for (std::size_t i = 0; i < job.entries.size(); ++i)
      if (job.entries[i].name == name) return i;
    return job.entries.size();
  }

  void visit(std::size_t i) {
    if (marks[i] == Mark::Done) return;
    if (marks[i] == Mark::Visiting) {
      auto from = std::find(stack.begin(), stack.end(), i);
      std::string path;
      for (auto it = from; it != stack.end(); ++it) path += job.entries[*it].name + " -> ";
      path += job.entries[i].name;
      const Entry& first = job.entries[*from];
      throw job_error(first.where("input"), concat("dependency cycle: ", path));
    }
    marks[i] = Mark::Visiting;
    stack.push_back(i);
    for (const auto& dep : job.entries[i].inputs) visit(index(dep));
    stack.pop_back();
    marks[i] = Mark::Done;
    order.push_back(i);
  }
};

}  // namespace

Plan plan(const Job& job, const std::vector<std::string>& targets) {
  Walker w{job, std::vector<Mark>(job.entries.size(), Mark::None), {}, {}};
  std::vector<std::size_t> roots;
  if (targets.empty()) {
    for (std::size_t i = 0; i < job.entries.size(); ++i)
      if (job.entries[i].writes_files()) roots.push_back(i);
  } else {
    std::vector<std::string> names;
    for (const auto& e : job.entries) names.push_back(e.name);
    for (const auto& t : targets) {
      std::size_t i = w.index(t);
      if (i == job.entries.size()) {
        std::string near = nearest(t, names);
        throw Error(ExitCode::BadUsage, concat("target '", t, "' is not an entry of ", job.file.string(),
                                               near.empty() ? "" : concat(" (did you mean '", near, "'?)")));
      }
      roots.push_back(i);
    }
  }
  // Cycles anywhere in the job are errors, even outside the targets' closure.
  Walker all{job, std::vector<Mark>(job.entries.size(), Mark::None), {}, {}};
  for (std::size_t i = 0; i < job.entries.size(); ++i) all.visit(i);

  for (std::size_t r : roots) w.visit(r);
  Plan p;
  p.order = w.order;
  for (std::size_t i = 0; i < job.entries.size(); ++i) {
    if (w.marks[i] == Mark::Done) continue;
    const Entry& e = job.entries[i];
    bool used = false;
    for (const auto& other : job.entries)
      for (const auto& in : other.inputs) used = used || in == e.name;
    p.skipped.push_back(
        concat(e.name, ": ",
               e.writes_files() || used ? "not needed by the targets" : "intermediate (no output) that nothing uses"));
  }
  return p;
}

}  // namespace kiln::job
