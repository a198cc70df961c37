#include "kiln/plan/planner.h"

#include <filesystem>
#include <future>
#include <map>
#include <set>

#include "kiln/bakers/baker.h"
#include "kiln/core/hash.h"
#include "kiln/core/text.h"
#include "kiln/io/exr.h"
#include "kiln/io/images.h"
#include "kiln/job/graph.h"
#include "kiln/plan/output_log.h"
#include "kiln/plan/recipe.h"
#include "kiln/plan/stale.h"

namespace kiln::plan {

const EnumTable<Action>& actions() {
  static const EnumTable<Action> table = {{"bake", Action::Bake},
                                          {"up to date", Action::UpToDate},
                                          {"other shard", Action::OtherShard},
                                          {"fused", Action::Fused},
                                          {"not needed", Action::NotNeeded}};
  return table;
}

namespace {

// Why `t`'s outputs must be baked again, or "" when every one is as kiln wrote it (its folder's
// log says so) and carries its recipe hash. `refresh`: record again an intact output whose stat
// changed (a copy, a touch), so that the next plan need not hash it.
std::string staleness(const PlannedTask& t, OutputLogs& logs, bool refresh) {
  for (const auto& file : t.outputs) {
    const OutputCheck content = logs.check(file);
    if (content.state != OutputState::Intact) return content.reason;
    if (content.refreshed && refresh) try {
        record_output(file);
      } catch (const Error&) {
        // a log that cannot be written: the next plan hashes the file again
      }
    const bool exr = std::filesystem::path(file).extension() == ".exr";
    std::string old_hash, old_recipe;
    try {
      for (const auto& [k, v] : exr ? io::read_exr_string_attributes(file) : io::read_kiln_attributes(file)) {
        if (k == "kiln:recipeHash") old_hash = v;
        if (k == "kiln:recipe") old_recipe = v;
      }
    } catch (const Error&) {
      old_hash.clear();  // unreadable: rebake it
    }
    if (old_hash != t.hash)
      return old_recipe.empty() ? concat(file, " carries no kiln recipe") : change_reason(old_recipe, t.recipe, t.name);
  }
  return "";
}

}  // namespace

std::vector<PlannedTask> assess_tasks(const job::Job& job, const std::vector<std::string>& targets,
                                      const PlanOptions& options, const std::string& device, ErrorList* errors) {
  const job::Plan p = job::plan(job, targets);
  std::set<std::string> planned;
  for (std::size_t i : p.order) planned.insert(job.entries[i].name);
  // A missing input is the user's slip in the job: said where it was written, before any hashing
  // (every one of them).
  ErrorList missing;
  std::set<std::string> unplanned;  // with `errors`: entries whose inputs are missing, and their users
  // A file another entry writes is that entry's result: read as a file it would be read before
  // that entry is rebaked, and stay stale after. The entry is named instead (exit 1).
  std::map<std::filesystem::path, std::string> written_by;
  for (const auto& other : job.entries)
    for (const auto& f : job::entry_files(job, other, bakers::output_parts(other)).all())
      written_by.emplace(std::filesystem::absolute(f).lexically_normal(), other.name);
  for (std::size_t i : p.order) {
    const job::Entry& e = job.entries[i];
    for (const auto& in : e.inputs)
      if (unplanned.count(in)) unplanned.insert(e.name);
    for (const auto& [key, files] : job.file_inputs(e)) {
      std::error_code ec;
      for (const auto& path : files) {
        const auto writer = written_by.find(std::filesystem::absolute(path).lexically_normal());
        if (writer != written_by.end() && !missing.attempt([&, &key = key] {
              throw job_error(e.where(key), concat("bake.", e.name, ".", key, " names ", path.string(), ", which bake.",
                                                   writer->second, " writes: write ", key, " = \"", writer->second,
                                                   "\" to use that entry (baked first, and rebaked with it)"))
                  .with_code(ExitCode::BadUsage);
            })) {
          unplanned.insert(e.name);
          continue;
        }
        if (!std::filesystem::is_regular_file(path, ec) && !missing.attempt([&, &key = key] {
              std::string what = std::filesystem::is_directory(path, ec)
                                     ? concat(path.string(), " is a folder, not an image file")
                                     : concat("no such file ", path.string());
              if (job.file.empty())  // a one-shot command: the flag
                throw Error(ExitCode::IoError, concat("--", key, ": ", what));
              throw job_error(e.where(key), concat("bake.", e.name, ".", key, ": ", what)).with_code(ExitCode::IoError);
            }))
          unplanned.insert(e.name);
      }
    }
  }
  if (!errors) missing.throw_if_any();
  for (const Error& e : missing.all()) errors->attempt([&] { throw e; });
  for (const auto& name : unplanned) planned.erase(name);
  std::set<std::string> wanted(targets.begin(), targets.end());
  if (targets.empty())
    for (std::size_t i : p.order)
      if (job.entries[i].writes_files()) wanted.insert(job.entries[i].name);
  // Recipes hash every file input: all at once, on every core.
  std::map<std::string, std::future<std::string>> recipes;
  for (const auto& e : job.entries)
    if (planned.count(e.name) && e.writes_files())
      recipes[e.name] = std::async(std::launch::async, [&job, &e, &device] { return stamped_recipe(job, e, device); });
  std::vector<PlannedTask> tasks;
  std::map<std::string, std::size_t> index;
  OutputLogs logs;
  int with_output = 0;
  for (const auto& e : job.entries) {
    PlannedTask t;
    t.name = e.name;
    t.kind = e.kind;
    t.inputs = e.inputs;
    for (const auto& [key, files] : job.file_inputs(e))
      for (const auto& f : files) t.files.push_back(f.string());
    if (e.writes_files()) {
      t.shard = with_output++ % options.shards;
      for (const auto& f : job::entry_files(job, e, bakers::output_parts(e)).all()) t.outputs.push_back(f.string());
    }
    index[e.name] = tasks.size();
    if (!planned.count(e.name)) {
      for (const auto& why : p.skipped)
        if (why.rfind(e.name + ":", 0) == 0) t.reason = why.substr(e.name.size() + 2);
    } else if (!recipes.count(e.name)) {
      if (wanted.count(e.name)) {  // a target without an output: baked for the caller, nothing written
        t.action = Action::Bake;
        t.reason = kTargetWithoutOutputs;
      } else {
        t.reason = "the entries that use it are not baked";  // until one is, below
      }
    } else {
      t.recipe = recipes.at(e.name).get();
      t.hash = hash_hex(t.recipe);
      if (!wanted.count(e.name)) {
        t.reason = "the entries that use it are not baked";  // until one is, below
      } else if (t.shard != options.shard) {
        t.action = Action::OtherShard;
        t.reason = concat("shard ", t.shard, " of ", options.shards, " writes it");
      } else if (options.force) {
        t.action = Action::Bake;
        t.reason = "forced";
      } else {
        t.reason = staleness(t, logs, options.refresh_records);
        t.action = t.reason.empty() ? Action::UpToDate : Action::Bake;
        if (t.reason.empty()) t.reason = "its outputs carry the recipe a bake would write";
      }
    }
    tasks.push_back(t);
  }
  return tasks;
}

std::vector<PlannedTask> settle_tasks(const job::Job& job, const std::vector<std::string>& targets,
                                      std::vector<PlannedTask> tasks, const std::set<std::string>& from_cache) {
  const job::Plan p = job::plan(job, targets);
  std::map<std::string, std::size_t> index;
  for (std::size_t i = 0; i < tasks.size(); ++i) index[tasks[i].name] = i;
  for (auto& t : tasks)
    if (from_cache.count(t.name)) {  // its files are in place now: current, as an up-to-date entry's
      t.action = Action::UpToDate;
      t.from_cache = true;
    }
  // What the tasks to bake need, consumers first (the plan's order puts inputs before them): an
  // input is baked in memory for them, unless each one that needs it evaluates it itself.
  for (std::size_t k = p.order.size(); k-- > 0;) {
    const PlannedTask& t = tasks[index[job.entries[p.order[k]].name]];
    if (t.action != Action::Bake) continue;
    const bakers::Baker* consumer = bakers::find_baker(t.kind);
    for (const auto& in : t.inputs) {
      PlannedTask& dep = tasks[index[in]];
      if (dep.action == Action::Bake) continue;
      if (consumer->fuses && consumer->fuses(job.entries[p.order[k]], *job.find(in))) {
        if (dep.action == Action::NotNeeded || dep.action == Action::Fused) {
          dep.reason = concat("bake.", t.name, " evaluates it in its own pass");
          dep.action = Action::Fused;
        }
        continue;
      }
      dep.reason =
          concat(dep.action == Action::UpToDate ? "up to date on disk; " : "", "baked in memory for bake.", t.name);
      dep.action = Action::Bake;
      dep.for_others = true;
    }
  }
  for (auto& t : tasks)
    if (t.action == Action::Bake && !t.for_others && !t.outputs.empty())
      t.stale = stale_files(job, *job.find(t.name), t.recipe);
  return tasks;
}

std::vector<PlannedTask> plan_tasks(const job::Job& job, const std::vector<std::string>& targets,
                                    const PlanOptions& options, const std::string& device, ErrorList* errors) {
  return settle_tasks(job, targets, assess_tasks(job, targets, options, device, errors), {});
}

}  // namespace kiln::plan
