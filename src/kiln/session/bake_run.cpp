#include "kiln/session/bake_run.h"

#include <algorithm>
#include <atomic>
#include <chrono>

#include "kiln/core/json.h"
#include "kiln/core/parallel.h"
#include "kiln/core/temporary.h"
#include "kiln/core/text.h"
#include "kiln/plan/depfile.h"
#include "kiln/plan/output_log.h"
#include "kiln/session/thumbnails.h"

namespace kiln {

namespace {

using plan::Action;

double ms_since(std::chrono::steady_clock::time_point t) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t).count();
}

// Whether the bake writes a task's files (not an input baked in memory for others): the tasks
// the cache looks up and stores, and whose recipes the written files carry.
bool writes_files(const PlannedTask& t) { return t.action == Action::Bake && !t.for_others && !t.outputs.empty(); }

// Lookups at once where there is a server: its latency, not this machine, sets their pace.
constexpr std::size_t kRemoteLookups = 8;

}  // namespace

BakeRun::BakeRun(Session& session, const job::Job& job, const std::vector<std::string>& targets,
                 const BakeOptions& options)
    : session_(session),
      job_(job),
      targets_(targets),
      options_(options),
      cache_log_(session.options_.log),
      encoder_(options.overlap ? 2 : 0) {
  cache_log_.on_warning = [this](const std::string& m) {
    {
      std::lock_guard lock(lock_);
      report_.cache_warnings.push_back(m);
    }
    session_.options_.log.warn(m);
  };
}

BakeRun::~BakeRun() = default;

BakeReport BakeRun::bake() {
  plan();
  try {
    look_up();  // a stop while a server is asked (Ctrl-C) is the bake's failure, with its report
  } catch (const Error& e) {
    fail(e);
  }
  open_reports();
  prepare_and_run();
  finish();
  return std::move(report_);
}

const PlannedTask& BakeRun::task(const std::string& name) const {
  return *std::find_if(tasks_.begin(), tasks_.end(), [&](const PlannedTask& p) { return p.name == name; });
}

// Each entry on its own: its recipe, whether its outputs are current and intact (a bake records
// again the outputs it finds intact under a new stat: a copy, a touch).
void BakeRun::plan() {
  report_.device = session_.device().name;
  report_.dry_run = options_.dry_run;
  assessed_ = plan::assess_tasks(job_, targets_, {options_.force, options_.shard, options_.shards, !options_.dry_run},
                                 report_.device);
  tasks_ = plan::settle_tasks(job_, targets_, assessed_, {});
}

// The shared cache: what it holds lands now, and the plan is settled with it (those entries are
// current, as up-to-date ones are: an entry still to bake that reads one bakes it in memory).
void BakeRun::look_up() {
  if (options_.cache.empty()) return;
  report_.cached = true;
  store_.emplace(options_.cache, options_.cache_max_bytes, cache_log_, options_.cache_remote,
                 cache::HttpOptions{options_.cache_timeout, options_.cache_ca, session_.options_.device.stop});
  // What the bake would refuse is refused before anything lands: a refused bake takes nothing
  // from the cache, and prepare_and_run() refuses it, with its report. Where the cache holds every
  // entry to bake, nothing is baked, so their plans are not made (that reads every input's header,
  // and a PNG's loads OpenImageIO): only their files' places are checked.
  if (!options_.dry_run) try {
      if (all_cached()) {
        for (const auto& t : tasks_)
          if (t.action == Action::Bake)
            for (const auto& o : t.outputs) require_writable_path(o);
      } else {
        std::string failed;
        session_.prepare(job_, targets_, tasks_, failed, false);  // its warnings are the bake's to say
      }
    } catch (const Error&) {
      return;
    }
  take_from_cache();
  std::set<std::string> hits;
  for (const auto& [name, key] : cached_.hits) hits.insert(name);
  if (!hits.empty() && !options_.dry_run) tasks_ = plan::settle_tasks(job_, targets_, assessed_, hits);
}

bool BakeRun::all_cached() {
  std::vector<const PlannedTask*> to_write;
  for (const auto& t : tasks_)
    if (writes_files(t)) to_write.push_back(&t);
  std::atomic<bool> all = !options_.force;
  if (all)  // the server's entries asked at once (fetch uses what is learnt)
    concurrently(to_write.size(), store_->remote().empty() ? 1 : kRemoteLookups, [&](std::size_t i) {
      const PlannedTask& t = *to_write[i];
      if (all && !store_->available(cache::entry_key(t.recipe, session_.device().driver), t.outputs.size()))
        all = false;
    });
  return all;
}

// Every entry the bake would write is looked up (-f: none; they are baked, and stored), in
// parallel: a server's latency is paid once for all of them, not once per entry. A hit's files
// land now (a dry run only looks), said as they land, as a bake's are.
void BakeRun::take_from_cache() {
  std::vector<const PlannedTask*> asked;
  const std::string driver = session_.device().driver;
  for (const auto& t : tasks_) {
    if (!writes_files(t)) continue;
    if (options_.force)
      cached_.misses[t.name] = cache::entry_key(t.recipe, driver);
    else
      asked.push_back(&t);
  }
  const Log& log = cache_log_;
  const std::atomic<bool>* stop = session_.options_.device.stop;
  std::mutex lock;  // cached_, and the order of one hit's lines
  concurrently(asked.size(), store_->remote().empty() ? 2 : kRemoteLookups, [&](std::size_t i) {
    const PlannedTask& t = *asked[i];
    if (stop && *stop) throw Error(ExitCode::DeviceFailure, gpu::kStopped);  // Ctrl-C, between lookups
    const std::string key = cache::entry_key(t.recipe, driver);
    const auto start = std::chrono::steady_clock::now();
    cache::Found found = cache::Found::Nowhere;
    try {
      found = options_.dry_run ? store_->holds(key, t.outputs.size())
                               : store_->fetch(key, {t.outputs.begin(), t.outputs.end()});
    } catch (const Error& e) {  // a destination that cannot be written: baked, and the bake says why
      log.warn(concat("cache ", store_->dir().string(), ": ", t.name, " not taken from it: ", e.what()));
    }
    const double ms = ms_since(start);
    const bool hit = found != cache::Found::Nowhere;
    std::lock_guard hold(lock);
    cached_.fetch_ms[t.name] = ms;
    (hit ? cached_.hits : cached_.misses)[t.name] = key;
    if (found == cache::Found::Remote) cached_.remote.insert(t.name);
    if (!hit || options_.dry_run) return;
    for (const auto& o : t.outputs) {
      std::error_code ec;
      plan::record_output_or_warn(o, log);
      log.wrote(concat("wrote ", o, " (", human_bytes(double(std::filesystem::file_size(o, ec))), ", from the cache)"));
    }
    log.verbose(concat(t.name, ": from the cache (entry ", key.substr(0, 12), "...",
                       found == cache::Found::Remote ? concat(", fetched from ", store_->remote()) : "", ")"));
    // A start and an end, as a bake has (a parser pairs them), once the files are in place.
    log.event(json_line(Json{{"event", "start"}, {"task", t.name}, {"kind", t.kind}, {"from", "cache"}}));
    log.event(json_line(Json{{"event", "end"}, {"task", t.name}, {"status", "from the cache"}, {"wall_ms", ms3(ms)}}));
  });
}

// Each entry's report as the plan has it, until it is baked; the writers of the entries whose
// files this bake writes; the temporaries killed kilns left where it writes.
void BakeRun::open_reports() {
  for (const auto& t : tasks_) {
    TaskReport r;
    r.name = t.name;
    r.kind = t.kind;
    r.action = t.action;
    r.reason = t.reason;
    r.status = t.action != Action::Bake ? TaskStatus::Skipped
               : options_.dry_run       ? TaskStatus::WouldBake
                                        : TaskStatus::NotReached;  // until it is baked
    if (t.action == Action::UpToDate || t.from_cache)        // the outputs there, current
      for (const auto& o : t.outputs) {
        std::error_code ec;
        r.outputs.push_back({o, std::filesystem::file_size(o, ec), 0});
      }
    if (const auto hit = cached_.hits.find(t.name); hit != cached_.hits.end()) {
      r.cache = "hit";
      r.cache_level = cached_.remote.count(t.name) ? "remote" : "folder";
      if (options_.dry_run) {
        r.reason += cached_.remote.count(t.name) ? concat("; the remote cache ", store_->remote(), " holds it")
                                                 : "; the cache holds it";
      } else {
        r.status = TaskStatus::FromCache;  // baked in memory too, where an entry to bake reads it
        r.action = Action::Bake;
        for (const auto& a : assessed_)  // why it was to be baked, not what settling it made of it
          if (a.name == t.name) r.reason = a.reason;
        r.wall_ms = cached_.fetch_ms[t.name];  // the copy out of the cache, checked against its hash
      }
    }
    if (cached_.misses.count(t.name)) r.cache = "miss";
    if (writes_files(t))
      writers_[t.name] =
          std::make_unique<EntryWriter>(job_, *job_.find(t.name), t.recipe, report_.device, session_.options_.log);
    by_name_[t.name] = r;
  }
  if (options_.dry_run) return;
  std::set<std::filesystem::path> folders;  // whether or not it writes there now
  for (const auto& t : tasks_)
    for (const auto& o : t.outputs) folders.insert(std::filesystem::path(o).parent_path());
  for (const auto& folder : folders) sweep_temporaries(folder);
}

// What was baked goes into the cache as soon as its files are whole (on the encoder's thread), so
// that a bake stopped later, by a failure or a signal, keeps what it finished.
void BakeRun::store_baked(const std::string& name) {
  const auto miss = cached_.misses.find(name);
  if (!store_ || miss == cached_.misses.end()) return;
  const PlannedTask& planned =
      task(name);  // its files in the plan's order (EXRs, then exports), as fetch() puts them back
  if (store_->store(miss->second, {planned.outputs.begin(), planned.outputs.end()}, name))
    session_.options_.log.verbose(
        concat(name, ": stored in ", store_->dir().string(), " (entry ", miss->second.substr(0, 12), "...)"));
}

void BakeRun::on_result(const job::Entry& entry, const bakers::BakePlan& plan,
                        const std::shared_ptr<bakers::TaskResult>& done, double compute_ms) {
  EntryWriter* writer = writers_.count(entry.name) ? writers_.at(entry.name).get() : nullptr;
  {
    std::lock_guard lock(lock_);
    TaskReport& t = by_name_[entry.name];
    t.status = writer ? TaskStatus::Baked : TaskStatus::InMemory;
    t.gpu_ms = done->gpu_ms;
    t.compute_ms = compute_ms;
    if (writer) t.outputs = writer->take_streamed();  // written during the bake: not compute time
    for (const auto& o : t.outputs) t.compute_ms -= o.encode_ms;
    report_.gpu_ms += t.gpu_ms;
  }
  if (!writer) return;
  // Encoding runs on the queue's thread while the next task computes; the result stays alive
  // (shared) until its files are written.
  const auto queued = std::chrono::steady_clock::now();
  const double waited_for_room = encoder_.push([this, done, queued, writer, parts = plan.parts, name = entry.name] {
    const double waited = ms_since(queued);
    std::vector<OutputReport> outputs;
    try {
      outputs = writer->write_result(parts, *done);
    } catch (...) {
      std::lock_guard lock(lock_);
      failed_write_ = name;
      throw;
    }
    {
      std::lock_guard lock(lock_);
      TaskReport& r = by_name_[name];
      r.wait_ms = waited;
      for (auto& o : outputs) {
        r.encode_ms += o.encode_ms;
        r.outputs.push_back(std::move(o));
      }
      r.wall_ms = r.compute_ms + r.encode_ms;
      session_.options_.log.verbose(concat(name, ": ", format_fixed(r.wall_ms), " ms (device ", format_fixed(r.gpu_ms),
                                           " ms, encode ", format_fixed(r.encode_ms), " ms, waited ",
                                           format_fixed(r.wait_ms), " ms for the encoder)"));
    }
    store_baked(name);  // outside the lock: the next entry's report need not wait for it
  });
  std::lock_guard lock(lock_);
  report_.encode_wait_ms += waited_for_room;
}

void BakeRun::prepare_and_run() {
  try {
    // A dry run prepares too: it finds what a bake would refuse.
    Session::Prepared prepared = session_.prepare(job_, targets_, tasks_, failed_);
    if (!options_.dry_run)
      session_.run(
          job_, prepared,
          [this](const job::Entry& e, const bakers::BakePlan& p, const std::shared_ptr<bakers::TaskResult>& r,
                 double ms) { on_result(e, p, r, ms); },
          [this](const job::Entry& e) -> bakers::OutputSink* {
            const auto w = writers_.find(e.name);
            return w == writers_.end() ? nullptr : w->second.get();
          },
          failed_);
    const double waited = encoder_.close();  // every output written; rethrows a failed write
    std::lock_guard lock(lock_);
    report_.encode_wait_ms += waited;
  } catch (const Error& e) {
    fail(e);
  }
}

// Make's rule: what finished is written (the encoder finishes the entries before the failure),
// the failed entry is reported with its error, the rest were not reached.
void BakeRun::fail(const Error& e) {
  try {
    encoder_.close();
  } catch (const Error&) {
  }
  if (by_name_.empty()) open_reports();  // it stopped before they were opened (looking up)
  {
    std::lock_guard lock(lock_);
    report_.failed = failed_write_.empty() ? failed_ : failed_write_;
    // Computed, but its files never reached the encoder before the failure: nothing of it was written.
    for (auto& [name, t] : by_name_)
      if (t.status == TaskStatus::Baked && writers_.count(name) && t.outputs.empty() && name != report_.failed) {
        t.status = TaskStatus::NotReached;
        t.gpu_ms = t.compute_ms = 0;
      }
    // A stop that was asked for (Ctrl-C, the Python caller): the entry it stopped was interrupted.
    const std::atomic<bool>* stop = session_.options_.device.stop;
    report_.interrupted = stop && *stop;
    if (TaskReport* t = report_.failed.empty() ? nullptr : &by_name_[report_.failed]) {
      t->status = report_.interrupted && failed_write_.empty() ? TaskStatus::Interrupted : TaskStatus::Failed;
      t->error = e.what();
      t->exit_code = static_cast<int>(e.code());
      if (writers_.count(t->name)) {  // a sequence's frames made before the failure are kept
        auto streamed = writers_.at(t->name)->take_streamed();
        t->outputs.insert(t->outputs.end(), streamed.begin(), streamed.end());
      }
    }
    for (const auto& entry : job_.entries) report_.tasks.push_back(by_name_.at(entry.name));
  }
  if (store_) store_->finish();  // what finished is on the server too
  report_.wall_ms = ms_since(start_);
  throw BakeFailed(e, std::move(report_));
}

void BakeRun::finish() {
  // Parts an earlier bake made that this one no longer does (frames of another `every`): they would
  // look current, so a bake removes them (a dry run says it would).
  for (const auto& planned : tasks_) {
    TaskReport& t = by_name_[planned.name];
    if (t.status != TaskStatus::Baked && t.status != TaskStatus::WouldBake) continue;
    for (const auto& path : planned.stale) {
      std::error_code ec;
      if (!options_.dry_run && !std::filesystem::remove(path, ec)) continue;
      if (!options_.dry_run) try {
          plan::forget_output(path);
        } catch (const Error&) {
          // its record outlives it: kiln verify of the folder calls it missing
        }
      t.removed.push_back(path);
    }
  }
  for (const auto& e : job_.entries) report_.tasks.push_back(by_name_.at(e.name));
  if (!options_.depfile.empty() && !options_.dry_run)
    write_text_file(
        options_.depfile,
        plan::depfile_text(job_, tasks_, options_.shard, std::filesystem::current_path(), options_.depfile_target),
        "--depfile");
  if (options_.thumbnails > 0 && !options_.dry_run)
    report_.previews = write_thumbnails(job_, tasks_, options_.thumbnails, options_.shards == 1, session_.options_.log);
  if (store_) store_->finish();  // the puts to the server, which ran beside the bake
  // A signal after the last entry (while the puts ran, or the thumbnails): what was baked is
  // whole, and the report says the bake was interrupted all the same.
  const std::atomic<bool>* stop = session_.options_.device.stop;
  report_.interrupted = stop && *stop;
  report_.wall_ms = ms_since(start_);
  session_.check_validation();
}

}  // namespace kiln
