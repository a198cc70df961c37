// Session: a bake from its plan to its files. The planner (plan/) decides what to bake; each
// baker's prepare() plans its entry, and the whole job is checked against the memory budget;
// the bakers run inputs first, and each result's files are written on the encoder's thread while
// the next task computes.
#include <chrono>
#include <map>
#include <mutex>
#include <set>

#include "kiln/bakers/baker.h"
#include "kiln/core/temporary.h"
#include "kiln/core/text.h"
#include "kiln/io/exr_writer.h"
#include "kiln/job/graph.h"
#include "kiln/kiln.h"
#include "kiln/plan/depfile.h"
#include "kiln/session/encode_queue.h"
#include "kiln/session/entry_writer.h"
#include "kiln/session/thumbnails.h"

namespace kiln {

namespace {

double ms_since(std::chrono::steady_clock::time_point t) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t).count();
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

void Session::run(const job::Job& job, const std::vector<std::size_t>& order, const std::set<std::string>& wanted,
                  const ResultHandler& on_result, const SinkFor& sink_for, std::string& failed) {
  gpu::Context& ctx = gpu();
  // How many planned entries need each result; a result is dropped when none still do. An input
  // that its consumer fuses (evaluates itself) needs no result, and is not baked for it.
  std::map<std::string, int> consumers;
  auto fused_inputs = [&](const job::Entry& e) {
    std::map<std::string, const job::Entry*> fused;
    const bakers::Baker* baker = bakers::find_baker(e.kind);
    for (const auto& in : e.inputs)
      if (baker->fuses && baker->fuses(*job.find(in))) fused[in] = job.find(in);
    return fused;
  };
  for (std::size_t i : order) {
    const job::Entry& consumer = job.entries[i];
    const auto fused = fused_inputs(consumer);
    for (const auto& in : consumer.inputs)
      if (!fused.count(in)) ++consumers[in];
  }
  auto needed = [&](const job::Entry& e) { return wanted.count(e.name) || consumers[e.name] > 0; };
  // Every plan before the first bake, each from its inputs' planned results: a job that cannot
  // finish within the memory budget writes nothing.
  std::map<std::string, bakers::BakePlan> plans;
  for (std::size_t i : order) {
    const job::Entry& entry = job.entries[i];
    if (!needed(entry)) continue;
    failed = entry.name;
    bakers::PlanInputs in{&job, ctx.profile(), {}, fused_inputs(entry), options_.log};
    for (const auto& name : entry.inputs)
      if (auto p = plans.find(name); p != plans.end()) in.results[name] = p->second.result;
    bakers::BakePlan plan = bakers::find_baker(entry.kind)->prepare(entry, in);
    ctx.require_budget(plan.device_bytes(),
                       job.file.empty() ? concat("kiln ", entry.kind) : concat("bake.", entry.name));
    plans.emplace(entry.name, std::move(plan));
  }
  std::map<std::string, std::shared_ptr<bakers::TaskResult>> results;
  int step = 0;
  for (std::size_t i : order) {
    const job::Entry& entry = job.entries[i];
    if (!needed(entry)) continue;
    failed = entry.name;
    const auto start = std::chrono::steady_clock::now();
    options_.log.status(concat("[", ++step, "/", order.size(), "] baking ", entry.name));
    const bakers::BakePlan& plan = plans.at(entry.name);
    bakers::BakeInputs inputs;
    inputs.job = &job;
    inputs.fused = fused_inputs(entry);
    for (const auto& in : entry.inputs)
      if (!inputs.fused.count(in)) inputs.entries[in] = results.at(in).get();
    inputs.sink = sink_for ? sink_for(entry) : nullptr;
    auto result = std::make_shared<bakers::TaskResult>(
        bakers::find_baker(entry.kind)->run(ctx, entry, plan, inputs, options_.log));
    if (result->image.width != plan.result.width || result->image.height != plan.result.height ||
        result->image.channels != plan.result.channels)
      throw Error(ExitCode::DeviceFailure,
                  concat("internal: bake.", entry.name, " planned a ", plan.result.width, "x", plan.result.height,
                         " result and made a ", result->image.width, "x", result->image.height, " one"));
    on_result(entry, plan, result, ms_since(start));
    for (const auto& [name, r] : inputs.entries)
      if (--consumers[name] == 0) results.erase(name);
    if (consumers[entry.name] > 0) results.emplace(entry.name, std::move(result));
  }
  failed.clear();
  options_.log.end_status();
}

io::Image Session::compute(const job::Job& job, const std::string& name) {
  io::Image image;
  std::string failed;
  run(
      job, job::plan(job, {name}).order, {name},
      [&](const job::Entry& e, const bakers::BakePlan&, const std::shared_ptr<bakers::TaskResult>& r, double) {
        if (e.name == name) image = std::move(r->image);
      },
      {}, failed);
  check_validation();
  return image;
}

std::vector<PlannedTask> Session::plan(const job::Job& job, const std::vector<std::string>& targets,
                                       const BakeOptions& options) {
  return plan::plan_tasks(job, targets, {options.force, options.shard, options.shards}, gpu().info().name);
}

BakeReport Session::bake(const job::Job& job, const std::vector<std::string>& targets, const BakeOptions& options) {
  using plan::Action;
  const auto start = std::chrono::steady_clock::now();
  const std::vector<PlannedTask> tasks = plan(job, targets, options);
  BakeReport report;
  report.device = gpu().info().name;
  report.dry_run = options.dry_run;
  std::map<std::string, TaskReport> by_name;
  std::map<std::string, std::string> recipes;  // of the entries whose outputs this bake writes
  std::set<std::string> wanted;                // and the targets without outputs, baked for the report
  for (const auto& t : tasks) {
    TaskReport r;
    r.name = t.name;
    r.kind = t.kind;
    r.action = t.action;
    r.reason = t.reason;
    r.status = t.action != Action::Bake ? TaskStatus::Skipped
               : options.dry_run        ? TaskStatus::WouldBake
                                        : TaskStatus::NotReached;  // until it is baked
    if (t.action == Action::UpToDate)                       // the outputs that are there, and current
      for (const auto& o : t.outputs) {
        std::error_code ec;
        r.outputs.push_back({o, std::filesystem::file_size(o, ec), 0});
      }
    if (t.action == Action::Bake && !t.for_others && !t.outputs.empty()) recipes[t.name] = t.recipe;
    if (t.action == Action::Bake && !t.for_others) wanted.insert(t.name);
    by_name[t.name] = r;
  }
  std::vector<std::size_t> order;  // what is baked, inputs first
  for (std::size_t i : job::plan(job, targets).order)
    if (by_name[job.entries[i].name].status == TaskStatus::NotReached) order.push_back(i);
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
    t.status = TaskStatus::Baked;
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
    });
  };
  auto sink_for = [&](const job::Entry& entry) -> bakers::OutputSink* {
    auto w = writers.find(entry.name);
    return w == writers.end() ? nullptr : w->second.get();
  };
  std::string failed;  // the entry whose plan or bake threw
  try {
    if (!options.dry_run) run(job, order, wanted, on_result, sink_for, failed);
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
    if (TaskReport* t = report.failed.empty() ? nullptr : &by_name[report.failed]) {
      t->status = TaskStatus::Failed;
      t->error = e.what();
      t->exit_code = static_cast<int>(e.code());
      if (writers.count(t->name)) {  // a sequence's frames made before the failure are kept
        auto streamed = writers.at(t->name)->take_streamed();
        t->outputs.insert(t->outputs.end(), streamed.begin(), streamed.end());
      }
    }
    for (const auto& entry : job.entries) report.tasks.push_back(by_name.at(entry.name));
    report.wall_ms = ms_since(start);
    throw BakeFailed(e, std::move(report));
  }
  // Parts an earlier bake made that this one no longer does (frames of another `every`): they would
  // look current, so a bake removes them (a dry run says it would).
  for (auto& [name, t] : by_name) {
    if (t.status != TaskStatus::Baked && t.status != TaskStatus::WouldBake) continue;
    if (!recipes.count(name)) continue;
    for (const auto& path : stale_parts(job, *job.find(name))) {
      std::error_code ec;
      if (!options.dry_run && !std::filesystem::remove(path, ec)) continue;
      t.removed.push_back(path.string());
    }
  }
  for (const auto& e : job.entries) report.tasks.push_back(by_name.at(e.name));
  if (!options.depfile.empty() && !options.dry_run)
    write_text_file(options.depfile, plan::depfile_text(job, tasks, options.shard, std::filesystem::current_path()),
                    "--depfile");
  if (options.thumbnails > 0 && !options.dry_run)
    report.previews = write_thumbnails(job, tasks, options.thumbnails, options.shards == 1, options_.log);
  report.wall_ms = ms_since(start);
  check_validation();
  return report;
}

}  // namespace kiln
