// Session: the device, and the steps a bake (bake_run.cpp), a check and Python's compute share:
// prepare (each baker's prepare() plans its entry, and the whole job is checked against the
// memory budget) and run (the bakers, inputs first, each result handed over as it is made).
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <map>
#include <mutex>
#include <optional>
#include <set>

#include "kiln/bakers/baker.h"
#include "kiln/core/json.h"
#include "kiln/core/temporary.h"
#include "kiln/core/text.h"
#include "kiln/io/exr.h"
#include "kiln/io/images.h"
#include "kiln/job/graph.h"
#include "kiln/session/bake_run.h"
#include "kiln/session/prepared.h"
#include "kiln/session/session.h"

namespace kiln {

namespace {

double ms_since(std::chrono::steady_clock::time_point t) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t).count();
}

// An entry's error, said where the entry is written (`job.toml:7:1: error: bake.a: ...`), so that
// editors and CI problem matchers find it; one-shot commands and located errors stay as they are.

Error at_entry(const job::Job& job, const job::Entry& entry, const Error& e) {
  if (job.file.empty() || e.located()) return e;
  const std::string name = concat("bake.", entry.name), what = e.what();
  const bool named = what.rfind(name + " ", 0) == 0 || what.rfind(name + ".", 0) == 0 || what.rfind(name + ":", 0) == 0;
  return job_error(entry.pos, named ? what : concat(name, ": ", what)).with_code(e.code());
}

}  // namespace

Session::Session(SessionOptions options) : options_(std::move(options)) { io::set_exr_threads(options_.threads); }

Session::~Session() = default;

gpu::Context& Session::gpu() {
  if (!context_) {
    context_ = std::make_unique<gpu::Context>(options_.device);
    options_.log.verbose(concat("device: ", context_->info().name, " (", context_->info().type, ", ",
                                context_->info().driver, "); memory budget ",
                                human_bytes(double(context_->memory_budget()))));
  }
  return *context_;
}

void Session::check_validation() {
  if (!context_ || !options_.device.validation) return;
  auto messages = context_->validation_messages();
  if (!messages.empty())
    throw Error(ExitCode::DeviceFailure, concat("the Vulkan validation layer reported ", messages.size(),
                                                " message(s); the first: ", messages.front()));
}

const gpu::DeviceInfo& Session::device() {
  if (context_) return context_->info();
  if (!device_) device_ = gpu::chosen_device(options_.device);
  return *device_;
}

Session::Prepared Session::prepare(const job::Job& job, const std::vector<std::string>& targets,
                                   const std::vector<PlannedTask>& tasks, std::string& failed, bool say_warnings,
                                   ErrorList* errors) {
  std::set<std::string> to_bake, wanted;  // wanted: for its outputs, or as a target (not only for others)
  for (const auto& t : tasks)
    if (t.action == plan::Action::Bake) {
      to_bake.insert(t.name);
      if (!t.for_others) wanted.insert(t.name);
    }
  std::vector<std::size_t> order;
  for (std::size_t i : job::plan(job, targets).order)
    if (to_bake.count(job.entries[i].name)) order.push_back(i);
  Prepared p;
  // An input that its consumer fuses (evaluates itself) needs no result, and is not baked for it.
  for (std::size_t i : order) {
    const job::Entry& consumer = job.entries[i];
    const bakers::Baker* baker = bakers::find_baker(consumer.kind);
    for (const auto& in : consumer.inputs) {
      if (baker->fuses && baker->fuses(consumer, *job.find(in)))
        p.fused[consumer.name][in] = job.find(in);
      else
        ++p.consumers[in];
    }
  }
  for (std::size_t i : order)
    if (wanted.count(job.entries[i].name) || p.consumers[job.entries[i].name] > 0) p.order.push_back(i);
  // Every plan before the first bake, each from its inputs' planned results and the device's
  // limits (no device is opened for this): a job that cannot finish within the memory budget
  // writes nothing, and `kiln check` finds what a bake would refuse.
  const gpu::DeviceInfo& info = device();
  const gpu::DeviceProfile profile = gpu::device_profile(info, options_.device);
  const std::uint64_t budget = gpu::memory_budget(info, options_.device);
  std::set<std::string> refused;  // with `errors`: the entries whose plans threw (their users are not planned)
  for (std::size_t i : p.order) {
    const job::Entry& entry = job.entries[i];
    failed = entry.name;
    if (say_warnings)
      for (const auto& w : entry.warnings) options_.log.warn(w);
    if (std::any_of(entry.inputs.begin(), entry.inputs.end(),
                    [&](const std::string& in) { return refused.count(in); })) {
      refused.insert(entry.name);
      continue;
    }
    bakers::PlanInputs in{&job, profile, {}, p.fused[entry.name], options_.log};
    for (const auto& name : entry.inputs)
      if (auto plan = p.plans.find(name); plan != p.plans.end()) in.results[name] = plan->second.result;
    try {
      bakers::BakePlan plan = bakers::find_baker(entry.kind)->prepare(entry, in);
      // Every file the entry writes can be: a multi-file entry (mip levels, faces) that failed
      // on its third file would leave the first two behind.
      const job::EntryFiles files = job::entry_files(job, entry, bakers::output_parts(entry));
      for (const auto& path : files.exports) io::require_writer_for(path);
      for (const auto& path : files.all()) try {
          require_writable_path(path);
        } catch (const Error& e) {  // said at the key that names it
          const bool exported = std::find(files.exports.begin(), files.exports.end(), path) != files.exports.end();
          throw entry.key_error(exported ? "export" : "output", e.message()).with_code(e.code());
        }
      gpu::require_budget(plan.device_bytes(), 0, budget,
                          job.file.empty() ? concat("kiln ", entry.kind) : concat("bake.", entry.name));
      p.plans.emplace(entry.name, std::move(plan));
    } catch (const Error& e) {
      if (!errors) throw at_entry(job, entry, e);
      errors->attempt([&] { throw at_entry(job, entry, e); });
      refused.insert(entry.name);
    }
  }
  failed.clear();
  return p;
}

void Session::run(const job::Job& job, Prepared& prepared, const ResultHandler& on_result, const SinkFor& sink_for,
                  std::string& failed) {
  if (prepared.order.empty()) return;
  gpu::Context& ctx = gpu();  // opened only when something is baked
  std::map<std::string, std::shared_ptr<bakers::TaskResult>> results;
  int step = 0;
  for (std::size_t i : prepared.order) {
    const job::Entry& entry = job.entries[i];
    failed = entry.name;
    if (ctx.stop_requested()) throw Error(ExitCode::DeviceFailure, gpu::kStopped);
    const auto start = std::chrono::steady_clock::now();
    options_.log.status(concat("[", ++step, "/", prepared.order.size(), "] baking ", entry.name));
    options_.log.event(json_line(Json{{"event", "start"},
                                      {"task", entry.name},
                                      {"kind", entry.kind},
                                      {"step", step},
                                      {"steps", prepared.order.size()}}));
    const bakers::BakePlan& plan = prepared.plans.at(entry.name);
    bakers::BakeInputs inputs;
    inputs.job = &job;
    inputs.fused = prepared.fused[entry.name];
    for (const auto& in : entry.inputs)
      if (!inputs.fused.count(in)) inputs.entries[in] = results.at(in).get();
    inputs.sink = sink_for ? sink_for(entry) : nullptr;
    std::shared_ptr<bakers::TaskResult> result;
    try {
      result = std::make_shared<bakers::TaskResult>(plan.run(ctx, inputs, options_.log));
    } catch (const Error& e) {
      const Error located = at_entry(job, entry, e);
      Json end = {{"event", "end"}, {"task", entry.name}};
      if (ctx.stop_requested()) {  // a stop that was asked for, not a failure of the device
        end["status"] = "interrupted";
      } else {
        end["status"] = "failed";
        end["exit_code"] = int(located.code());
        end["error"] = located.what();
      }
      end["wall_ms"] = ms3(ms_since(start));
      options_.log.event(json_line(end));
      throw located;
    }
    if (result->image.width != plan.result.width || result->image.height != plan.result.height ||
        result->image.channels != plan.result.channels)
      throw Error(ExitCode::DeviceFailure,
                  concat("internal: bake.", entry.name, " planned a ", plan.result.width, "x", plan.result.height,
                         " result and made a ", result->image.width, "x", result->image.height, " one"));
    const double wall_ms = ms_since(start);
    on_result(entry, plan, result, wall_ms);
    options_.log.event(json_line(Json{{"event", "end"},
                                      {"task", entry.name},
                                      {"status", "done"},
                                      {"wall_ms", ms3(wall_ms)},
                                      {"device_ms", ms3(result->gpu_ms)}}));
    // A result is dropped when no entry still to run needs it.
    for (const auto& [name, r] : inputs.entries)
      if (--prepared.consumers[name] == 0) results.erase(name);
    if (prepared.consumers[entry.name] > 0) results.emplace(entry.name, std::move(result));
  }
  failed.clear();
  options_.log.end_status();
}

io::Image Session::compute(const job::Job& job, const std::string& name) {
  io::Image image;
  std::string failed;
  BakeOptions everything;
  everything.force = true;  // computed in memory, whatever is on disk
  Prepared prepared = prepare(job, {name}, plan(job, {name}, everything), failed);
  run(
      job, prepared,
      [&](const job::Entry& e, const bakers::BakePlan&, const std::shared_ptr<bakers::TaskResult>& r, double) {
        if (e.name == name) image = std::move(r->image);
      },
      {}, failed);
  check_validation();
  return image;
}

std::vector<PlannedTask> Session::check(const job::Job& job, const std::vector<std::string>& targets,
                                        const BakeOptions& options) {
  ErrorList errors;  // every entry's, not only the first: the parse's (keep_going), the plan's, the plans'
  for (const Error& e : job.errors) errors.attempt([&] { throw e; });
  std::vector<PlannedTask> tasks;
  if (!errors.attempt([&] {
        tasks = plan::plan_tasks(job, targets, {options.force, options.shard, options.shards}, device().name, &errors);
      })) {
    errors.sort_by_position();
    errors.throw_if_any();
  }
  for (const auto& t : tasks)  // surely a slip: an output key forgotten, or a misspelt input
    if (t.action == plan::Action::NotNeeded && !job.find(t.name)->writes_files() &&
        std::none_of(job.entries.begin(), job.entries.end(), [&](const job::Entry& e) {
          return std::find(e.inputs.begin(), e.inputs.end(), t.name) != e.inputs.end();
        }))
      options_.log.warn(concat(job.file.empty() ? "" : concat(job.find(t.name)->pos.str(), ": "), "bake.", t.name,
                               " has neither output nor export, and no entry uses it: nothing bakes it"));
  // Every entry is prepared as a forced bake would prepare it, so that the verdict (the budget,
  // the inputs' shapes) does not depend on which outputs happen to be up to date on this disk.
  std::vector<PlannedTask> forced = tasks;
  if (!options.force && std::any_of(tasks.begin(), tasks.end(),
                                    [](const PlannedTask& t) { return t.action == plan::Action::UpToDate; })) {
    ErrorList again;  // the same missing inputs as the plan above: said once
    again.attempt([&] {
      forced = plan::plan_tasks(job, targets, {true, options.shard, options.shards}, device().name, &again);
    });
  }
  std::string failed;
  prepare(job, targets, forced, failed, true, &errors);
  errors.sort_by_position();
  errors.throw_if_any();
  return tasks;
}

std::vector<PlannedTask> Session::plan(const job::Job& job, const std::vector<std::string>& targets,
                                       const BakeOptions& options) {
  return plan::plan_tasks(job, targets, {options.force, options.shard, options.shards}, device().name);
}

BakeReport Session::bake(const job::Job& job, const std::vector<std::string>& targets, const BakeOptions& options) {
  return BakeRun(*this, job, targets, options).bake();
}

}  // namespace kiln
