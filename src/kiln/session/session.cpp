// Session: a bake from its plan to its files. The planner (plan/) decides what to bake; each
// baker's prepare() plans its entry, and the whole job is checked against the memory budget;
// the bakers run inputs first, and each result's files are written on the encoder's thread while
// the next task computes.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <map>
#include <mutex>
#include <optional>
#include <set>

#include "kiln/bakers/baker.h"
#include "kiln/cache/store.h"
#include "kiln/core/parallel.h"
#include "kiln/core/temporary.h"
#include "kiln/core/text.h"
#include "kiln/io/exr.h"
#include "kiln/io/images.h"
#include "kiln/job/graph.h"
#include "kiln/kiln.h"
#include "kiln/plan/depfile.h"
#include "kiln/plan/output_log.h"
#include "kiln/session/encode_queue.h"
#include "kiln/session/entry_writer.h"
#include "kiln/session/thumbnails.h"

namespace kiln {

namespace {

double ms_since(std::chrono::steady_clock::time_point t) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t).count();
}

// Whether the bake writes a task's files (not an input baked in memory for others): the tasks
// the cache looks up and stores, and whose recipes the written files carry.
bool writes_files(const PlannedTask& t) {
  return t.action == plan::Action::Bake && !t.for_others && !t.outputs.empty();
}

// What the shared cache did for a bake: the key of each entry looked up, and for a hit the time
// its files took to land.
struct CacheLookups {
  std::map<std::string, std::string> hits, misses;  // entry -> cache key
  std::map<std::string, double> fetch_ms;
  std::map<std::string, std::string> reasons;  // why a hit was to be baked (planned again, it is up to date)
  std::set<std::string> remote;                // the hits the remote level had
};

// Lookups at once where there is a server: its latency, not this machine, sets their pace.
constexpr std::size_t kRemoteLookups = 8;

// Milliseconds to the microsecond, for --progress json.
std::string fixed3(double ms) {
  char text[32];
  std::snprintf(text, sizeof text, "%.3f", ms);
  return text;
}

// Looks up every entry the bake would write (-f: none; they are baked, and stored): a hit's files
// land now (a dry run only looks). The caller then plans again, so that what came from the cache
// is up to date and the planner alone decides what is baked, and in memory for whom.
CacheLookups take_from_cache(const std::vector<PlannedTask>& tasks, cache::Store& store, const std::string& driver,
                             const BakeOptions& options, const std::atomic<bool>* stop, const Log& log) {
  CacheLookups c;
  std::vector<const PlannedTask*> asked;
  for (const auto& t : tasks) {
    if (!writes_files(t)) continue;
    if (options.force)
      c.misses[t.name] = cache::entry_key(t.recipe, driver);
    else
      asked.push_back(&t);
  }
  // In parallel: a server's latency is paid once for all of them, not once per entry.
  std::mutex lock;  // c, and the order of one hit's lines
  concurrently(asked.size(), store.remote().empty() ? 2 : kRemoteLookups, [&](std::size_t i) {
    const PlannedTask& t = *asked[i];
    if (stop && *stop) throw Error(ExitCode::DeviceFailure, gpu::kStopped);  // Ctrl-C, between lookups
    const std::string key = cache::entry_key(t.recipe, driver);
    const auto start = std::chrono::steady_clock::now();
    cache::Found found = cache::Found::Nowhere;
    try {
      found =
          options.dry_run ? store.holds(key, t.outputs.size()) : store.fetch(key, {t.outputs.begin(), t.outputs.end()});
    } catch (const Error& e) {  // a destination that cannot be written: baked, and the bake says why
      log.warn(concat("cache ", store.dir().string(), ": ", t.name, " not taken from it: ", e.what()));
    }
    const double ms = ms_since(start);
    const bool hit = found != cache::Found::Nowhere;
    std::lock_guard hold(lock);
    c.fetch_ms[t.name] = ms;
    (hit ? c.hits : c.misses)[t.name] = key;
    if (hit) c.reasons[t.name] = t.reason;
    if (found == cache::Found::Remote) c.remote.insert(t.name);
    if (!hit || options.dry_run) return;
    // Said as the files land, as a bake's are: a bake stopped later still leaves its record.
    for (const auto& o : t.outputs) {
      std::error_code ec;
      try {
        plan::record_output(o);
      } catch (const Error& e) {
        log.warn(concat(e.what(), "; the next bake cannot tell it is intact and bakes it again"));
      }
      log.wrote(concat("wrote ", o, " (", human_bytes(double(std::filesystem::file_size(o, ec))), ", from the cache)"));
    }
    log.verbose(concat(t.name, ": from the cache (entry ", key.substr(0, 12), "...",
                       found == cache::Found::Remote ? concat(", fetched from ", store.remote()) : "", ")"));
    // A start and an end, as a bake has (a parser pairs them), once the files are in place.
    log.event(concat("{\"event\": \"start\", \"task\": \"", json_escape(t.name), "\", \"kind\": \"", t.kind,
                     "\", \"from\": \"cache\"}"));
    log.event(concat("{\"event\": \"end\", \"task\": \"", json_escape(t.name),
                     "\", \"status\": \"from the cache\", \"wall_ms\": ", fixed3(ms), "}"));
  });
  return c;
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

// The entries of a bake, planned: which run (inputs first), each one's plan, and what each needs.
struct Session::Prepared {
  std::vector<std::size_t> order;  // the entries that run
  std::map<std::string, bakers::BakePlan> plans;
  std::map<std::string, int> consumers;                                   // entries still to run that use each result
  std::map<std::string, std::map<std::string, const job::Entry*>> fused;  // the inputs each evaluates itself
};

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
      for (const auto& path : files.all()) require_writable_path(path);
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
    const std::string task = concat("\"task\": \"", json_escape(entry.name), "\"");
    options_.log.event(concat("{\"event\": \"start\", ", task, ", \"kind\": \"", entry.kind, "\", \"step\": ", step,
                              ", \"steps\": ", prepared.order.size(), "}"));
    const bakers::BakePlan& plan = prepared.plans.at(entry.name);
    bakers::BakeInputs inputs;
    inputs.job = &job;
    inputs.fused = prepared.fused[entry.name];
    for (const auto& in : entry.inputs)
      if (!inputs.fused.count(in)) inputs.entries[in] = results.at(in).get();
    inputs.sink = sink_for ? sink_for(entry) : nullptr;
    std::shared_ptr<bakers::TaskResult> result;
    try {
      result = std::make_shared<bakers::TaskResult>(
          bakers::find_baker(entry.kind)->run(ctx, entry, plan, inputs, options_.log));
    } catch (const Error& e) {
      const Error located = at_entry(job, entry, e);
      options_.log.event(concat(
          "{\"event\": \"end\", ", task, ", \"status\": \"failed\", \"exit_code\": ", static_cast<int>(located.code()),
          ", \"error\": \"", json_escape(located.what()), "\", \"wall_ms\": ", fixed3(ms_since(start)), "}"));
      throw located;
    }
    if (result->image.width != plan.result.width || result->image.height != plan.result.height ||
        result->image.channels != plan.result.channels)
      throw Error(ExitCode::DeviceFailure,
                  concat("internal: bake.", entry.name, " planned a ", plan.result.width, "x", plan.result.height,
                         " result and made a ", result->image.width, "x", result->image.height, " one"));
    const double wall_ms = ms_since(start);
    on_result(entry, plan, result, wall_ms);
    options_.log.event(concat("{\"event\": \"end\", ", task, ", \"status\": \"done\", \"wall_ms\": ", fixed3(wall_ms),
                              ", \"device_ms\": ", fixed3(result->gpu_ms), "}"));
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
  std::string failed;
  prepare(job, targets, tasks, failed, true, &errors);
  errors.sort_by_position();
  errors.throw_if_any();
  return tasks;
}

std::vector<PlannedTask> Session::plan(const job::Job& job, const std::vector<std::string>& targets,
                                       const BakeOptions& options) {
  return plan::plan_tasks(job, targets, {options.force, options.shard, options.shards}, device().name);
}

BakeReport Session::bake(const job::Job& job, const std::vector<std::string>& targets, const BakeOptions& options) {
  using plan::Action;
  const auto start = std::chrono::steady_clock::now();
  // A bake records again the outputs it finds intact under a new stat (a copy, a touch).
  auto plan_bake = [&] {
    return plan::plan_tasks(job, targets, {options.force, options.shard, options.shards, !options.dry_run},
                            device().name);
  };
  std::vector<PlannedTask> tasks = plan_bake();
  BakeReport report;
  report.device = device().name;
  report.dry_run = options.dry_run;
  // The shared cache first: what it holds lands now, and is then current like any up-to-date file.
  // The cache's warnings are said as any are, and kept for the report (a CI parser sees a server
  // that is down); stores say theirs on the encoder's thread.
  std::mutex cache_warnings_lock;
  Log cache_log = options_.log;
  cache_log.on_warning = [&](const std::string& m) {
    {
      std::lock_guard lock(cache_warnings_lock);
      report.cache_warnings.push_back(m);
    }
    options_.log.warn(m);
  };
  std::optional<cache::Store> store;  // after its log: it holds it
  CacheLookups cached;
  if (!options.cache.empty()) {
    report.cached = true;
    store.emplace(options.cache, options.cache_max_bytes, cache_log, options.cache_remote,
                  cache::HttpOptions{options.cache_timeout, options.cache_ca, options_.device.stop});
    // What the bake would refuse is refused before anything lands: a refused bake takes nothing
    // from the cache, and the bake below refuses it, with its report. Where the cache (the folder,
    // or the server's entries, asked at once) holds every entry to bake, nothing is baked, so their
    // plans are not made (that reads every input's header, and a PNG's loads OpenImageIO): only
    // their files' places are checked.
    std::vector<const PlannedTask*> to_write;
    for (const auto& t : tasks)
      if (writes_files(t)) to_write.push_back(&t);
    std::atomic<bool> all_cached = !options.force && !options.dry_run;
    if (all_cached)
      concurrently(to_write.size(), store->remote().empty() ? 1 : kRemoteLookups, [&](std::size_t i) {
        const PlannedTask& t = *to_write[i];
        if (all_cached && !store->available(cache::entry_key(t.recipe, device().driver), t.outputs.size()))
          all_cached = false;
      });
    bool refused = false;
    if (!options.dry_run) try {
        if (all_cached) {
          for (const auto& t : tasks)
            for (const auto& o : t.outputs)
              if (t.action == Action::Bake) require_writable_path(o);
        } else {
          std::string failed;
          prepare(job, targets, tasks, failed, false);  // its warnings are the bake's to say
        }
      } catch (const Error&) {
        refused = true;
      }
    if (!refused) cached = take_from_cache(tasks, *store, device().driver, options, options_.device.stop, cache_log);
    if (!cached.hits.empty() && !options.dry_run) tasks = plan_bake();
  }
  std::map<std::string, TaskReport> by_name;
  std::map<std::string, std::string> recipes;  // of the entries whose outputs this bake writes
  for (const auto& t : tasks) {
    TaskReport r;
    r.name = t.name;
    r.kind = t.kind;
    r.action = t.action;
    r.reason = t.reason;
    r.status = t.action != Action::Bake ? TaskStatus::Skipped
               : options.dry_run        ? TaskStatus::WouldBake
                                        : TaskStatus::NotReached;  // until it is baked
    const auto hit = cached.hits.find(t.name);
    if (t.action == Action::UpToDate || (hit != cached.hits.end() && !options.dry_run))  // the outputs there, current
      for (const auto& o : t.outputs) {
        std::error_code ec;
        r.outputs.push_back({o, std::filesystem::file_size(o, ec), 0});
      }
    if (writes_files(t)) recipes[t.name] = t.recipe;
    if (hit != cached.hits.end()) {
      r.cache = "hit";
      r.cache_level = cached.remote.count(t.name) ? "remote" : "folder";
      if (options.dry_run) {
        r.reason += cached.remote.count(t.name) ? concat("; the remote cache ", store->remote(), " holds it")
                                                : "; the cache holds it";
      } else {
        r.status = TaskStatus::FromCache;
        r.action = Action::Bake;
        r.reason = cached.reasons[t.name];
        r.wall_ms = cached.fetch_ms[t.name];  // the copy out of the cache, checked against its hash
      }
    }
    if (cached.misses.count(t.name)) r.cache = "miss";
    by_name[t.name] = r;
  }
  // What was baked goes into the cache as soon as its files are whole (on the encoder's thread),
  // so that a bake stopped later, by a failure or a signal, keeps what it finished.
  auto store_baked = [&](const std::string& name) {
    auto miss = cached.misses.find(name);
    if (!store || miss == cached.misses.end()) return;
    // In the plan's order (EXRs, then exports), as fetch() puts them back.
    const auto planned = std::find_if(tasks.begin(), tasks.end(), [&](const PlannedTask& p) { return p.name == name; });
    if (store->store(miss->second, {planned->outputs.begin(), planned->outputs.end()}, name))
      options_.log.verbose(
          concat(name, ": stored in ", store->dir().string(), " (entry ", miss->second.substr(0, 12), "...)"));
  };
  if (!options.dry_run) {
    // Temporaries that killed kilns left where this bake writes, whether or not it writes there now.
    std::set<std::filesystem::path> folders;
    for (const auto& t : tasks)
      for (const auto& o : t.outputs) folders.insert(std::filesystem::path(o).parent_path());
    for (const auto& folder : folders) sweep_temporaries(folder);
  }
  std::map<std::string, std::unique_ptr<EntryWriter>> writers;
  for (const auto& [name, recipe] : recipes)
    writers[name] = std::make_unique<EntryWriter>(job, *job.find(name), recipe, report.device, options_.log);
  std::mutex reports;        // by_name and failed_write, shared with the encoder's thread
  std::string failed_write;  // the entry whose files could not be written
  EncodeQueue encoder(options.overlap ? 2 : 0);
  auto on_result = [&](const job::Entry& entry, const bakers::BakePlan& plan,
                       const std::shared_ptr<bakers::TaskResult>& done, double compute_ms) {
    TaskReport t = by_name[entry.name];
    t.status = writers.count(entry.name) ? TaskStatus::Baked : TaskStatus::InMemory;
    t.gpu_ms = done->gpu_ms;
    t.compute_ms = compute_ms;
    EntryWriter* writer = writers.count(entry.name) ? writers.at(entry.name).get() : nullptr;
    if (writer) t.outputs = writer->take_streamed();  // written during the bake: not compute time
    for (const auto& o : t.outputs) t.compute_ms -= o.encode_ms;
    report.gpu_ms += t.gpu_ms;
    {
      std::lock_guard<std::mutex> lock(reports);
      by_name[t.name] = t;
    }
    if (!writer) return;
    // Encoding runs on the queue's thread while the next task computes; the result stays alive
    // (shared) until its files are written.
    const auto queued = std::chrono::steady_clock::now();
    report.encode_wait_ms += encoder.push([&, done, queued, writer, parts = plan.parts, name = entry.name] {
      const double waited = ms_since(queued);
      std::vector<OutputReport> outputs;
      try {
        outputs = writer->write_result(parts, *done);
      } catch (...) {
        std::lock_guard<std::mutex> lock(reports);
        failed_write = name;
        throw;
      }
      {
        std::lock_guard<std::mutex> lock(reports);
        TaskReport& r = by_name[name];
        r.wait_ms = waited;
        for (auto& o : outputs) {
          r.encode_ms += o.encode_ms;
          r.outputs.push_back(std::move(o));
        }
        r.wall_ms = r.compute_ms + r.encode_ms;
        options_.log.verbose(concat(name, ": ", format_fixed(r.wall_ms), " ms (device ", format_fixed(r.gpu_ms),
                                    " ms, encode ", format_fixed(r.encode_ms), " ms, waited ", format_fixed(r.wait_ms),
                                    " ms for the encoder)"));
      }
      store_baked(name);  // outside the lock: the next entry's report need not wait for it
    });
  };
  auto sink_for = [&](const job::Entry& entry) -> bakers::OutputSink* {
    auto w = writers.find(entry.name);
    return w == writers.end() ? nullptr : w->second.get();
  };
  std::string failed;  // the entry whose plan or bake threw
  try {
    Prepared prepared = prepare(job, targets, tasks, failed);  // a dry run too: it finds what a bake would refuse
    if (!options.dry_run) run(job, prepared, on_result, sink_for, failed);
    report.encode_wait_ms += encoder.close();  // every output written; rethrows a failed write
  } catch (const Error& e) {
    // Make's rule: what finished is written (the encoder finishes the entries before the failure),
    // the failed entry is reported with its error, the rest were not reached.
    try {
      encoder.close();
    } catch (const Error&) {
    }
    std::lock_guard<std::mutex> lock(reports);
    report.failed = failed_write.empty() ? failed : failed_write;
    // Computed, but its files never reached the encoder before the failure: nothing of it was written.
    for (auto& [name, t] : by_name)
      if (t.status == TaskStatus::Baked && writers.count(name) && t.outputs.empty() && name != report.failed) {
        t.status = TaskStatus::NotReached;
        t.gpu_ms = t.compute_ms = 0;
      }
    // A stop that was asked for (Ctrl-C, the Python caller): the entry it stopped was interrupted.
    report.interrupted = options_.device.stop && *options_.device.stop;
    if (TaskReport* t = report.failed.empty() ? nullptr : &by_name[report.failed]) {
      t->status = report.interrupted && failed_write.empty() ? TaskStatus::Interrupted : TaskStatus::Failed;
      t->error = e.what();
      t->exit_code = static_cast<int>(e.code());
      if (writers.count(t->name)) {  // a sequence's frames made before the failure are kept
        auto streamed = writers.at(t->name)->take_streamed();
        t->outputs.insert(t->outputs.end(), streamed.begin(), streamed.end());
      }
    }
    for (const auto& entry : job.entries) report.tasks.push_back(by_name.at(entry.name));
    if (store) store->finish();  // what finished is on the server too
    report.wall_ms = ms_since(start);
    throw BakeFailed(e, std::move(report));
  }
  // Parts an earlier bake made that this one no longer does (frames of another `every`): they would
  // look current, so a bake removes them (a dry run says it would).
  for (const auto& planned : tasks) {
    TaskReport& t = by_name[planned.name];
    if (t.status != TaskStatus::Baked && t.status != TaskStatus::FromCache && t.status != TaskStatus::WouldBake)
      continue;
    for (const auto& path : planned.stale) {
      std::error_code ec;
      if (!options.dry_run && !std::filesystem::remove(path, ec)) continue;
      if (!options.dry_run) try {
          plan::forget_output(path);
        } catch (const Error&) {
          // its record outlives it: kiln verify of the folder calls it missing
        }
      t.removed.push_back(path);
    }
  }
  for (const auto& e : job.entries) report.tasks.push_back(by_name.at(e.name));
  if (!options.depfile.empty() && !options.dry_run)
    write_text_file(
        options.depfile,
        plan::depfile_text(job, tasks, options.shard, std::filesystem::current_path(), options.depfile_target),
        "--depfile");
  if (options.thumbnails > 0 && !options.dry_run)
    report.previews = write_thumbnails(job, tasks, options.thumbnails, options.shards == 1, options_.log);
  if (store) store->finish();  // the puts to the server, which ran beside the bake
  report.wall_ms = ms_since(start);
  check_validation();
  return report;
}

}  // namespace kiln
