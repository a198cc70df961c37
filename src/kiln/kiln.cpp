#include "kiln/kiln.h"
#include "kiln/thumbnails.h"

#include <chrono>
#include <condition_variable>
#include <deque>
#include <fstream>
#include <future>
#include <map>
#include <mutex>
#include <optional>
#include <set>
#include <thread>

#include "kiln/bakers/baker.h"
#include "kiln/core/hash.h"
#include "kiln/core/text.h"
#include "kiln/core/version.h"
#include "kiln/io/exr_writer.h"
#include "kiln/io/oiio_images.h"
#include "kiln/io/temporary.h"
#include "kiln/job/graph.h"

namespace kiln {

namespace {

double ms_since(std::chrono::steady_clock::time_point t) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t).count();
}

std::string json_number(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.3f", v);
  return buf;
}

// What made an entry's output: its own recipe, then those of the entries it uses, and the content
// hash of each file it reads, so the header (and its hash) changes whenever the output would.
std::string full_recipe(const job::Job& job, const job::Entry& e) {
  std::string s = e.recipe();
  for (const auto& in : e.inputs) s += full_recipe(job, *job.find(in));
  // Paths relative to the job file's folder: the same job checked out elsewhere has the same recipe.
  for (const auto& [key, files] : job.file_inputs(e))
    for (const auto& path : files)
      s += cat("# bake.", e.name, ".", key, " ", path.lexically_relative(job.input_dir).generic_string(), ": fnv1a64 ",
               hash_file(path.string()), "\n");
  return s;
}

// Every file an entry writes: its output and export paths, with a placeholder ({face}, {frame})
// replaced by each value its baker lists.
std::vector<std::string> output_files(const job::Job& job, const job::Entry& e) {
  const bakers::Baker* baker = bakers::find_baker(e.kind);
  const std::vector<std::string> parts = baker->parts ? baker->parts(e) : std::vector<std::string>{};
  std::vector<std::string> files;
  for (const char* key : {"output", "export"}) {
    const auto path = job.output_path(e, key);
    if (path.empty()) continue;
    const std::string pattern = path.string();
    std::string placeholder;
    for (const char* p : {"{face}", "{frame}"})
      if (pattern.find(p) != std::string::npos) placeholder = p;
    if (placeholder.empty() || parts.empty()) {
      files.push_back(pattern);
      continue;
    }
    for (const auto& v : parts)
      files.push_back(std::string(pattern).replace(pattern.find(placeholder), placeholder.size(), v));
  }
  return files;
}

// Why an output made from `old_recipe` is stale for `new_recipe`: the first line that differs,
// named by what it is (a key of this entry, another entry used, an input file, kiln itself).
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
      return cat("input ", line.substr(space + 1, colon - space - 1), " changed");
    }
    const std::string entry = section.rfind("bake.", 0) == 0 ? section.substr(5) : section;
    if (entry != name) return cat("entry ", entry, " changed");
    const auto eq = line.find(" = ");
    return eq == std::string::npos ? "its recipe changed" : cat("key ", line.substr(0, eq), " changed");
  }
  return "its recipe hash differs";
}

// Make's syntax: spaces and # escaped.
std::string make_escaped(const std::string& path) {
  std::string out;
  for (char c : path) {
    if (c == ' ' || c == '#') out += '\\';
    if (c == '$') out += '$';
    out += c;
  }
  return out;
}

// Writes outputs on a thread of its own while the next task computes. At most `depth` results
// wait for it (each holds its image): push() then blocks, and says for how long.
class EncodeQueue {
 public:
  explicit EncodeQueue(std::size_t depth) : depth_(depth), worker_([this] { loop(); }) {}
  ~EncodeQueue() {
    try {
      close();
    } catch (...) {  // an error is already on its way out; the earlier writes are whole
    }
  }
  double push(std::function<void()> job) {
    const auto start = std::chrono::steady_clock::now();
    if (depth_ == 0) {  // no overlap: encode here and now
      job();
      return 0;
    }
    std::unique_lock<std::mutex> lock(mutex_);
    room_.wait(lock, [&] { return jobs_.size() < depth_ || failure_; });
    if (failure_) std::rethrow_exception(std::exchange(failure_, nullptr));
    jobs_.push_back(std::move(job));
    ready_.notify_one();
    return ms_since(start);
  }
  // Waits until every job is done; rethrows the first that failed.
  double close() {
    const auto start = std::chrono::steady_clock::now();
    {
      std::lock_guard<std::mutex> lock(mutex_);
      closing_ = true;
      ready_.notify_one();
    }
    if (worker_.joinable()) worker_.join();
    if (failure_) std::rethrow_exception(std::exchange(failure_, nullptr));
    return ms_since(start);
  }

 private:
  void loop() {
    for (;;) {
      std::function<void()> job;
      {
        std::unique_lock<std::mutex> lock(mutex_);
        ready_.wait(lock, [&] { return !jobs_.empty() || closing_; });
        if (jobs_.empty()) return;
        job = std::move(jobs_.front());
      }
      try {
        job();
      } catch (...) {
        std::lock_guard<std::mutex> lock(mutex_);
        if (!failure_) failure_ = std::current_exception();
      }
      std::lock_guard<std::mutex> lock(mutex_);
      jobs_.pop_front();  // only now: a waiting result's memory counts until it is written
      room_.notify_all();
    }
  }
  std::size_t depth_;
  std::mutex mutex_;
  std::condition_variable ready_, room_;
  std::deque<std::function<void()>> jobs_;
  bool closing_ = false;
  std::exception_ptr failure_;
  std::thread worker_;
};

// The recipe an entry's outputs carry: what made them, and the kiln and device that did.
std::string stamped_recipe(const job::Job& job, const job::Entry& e, const std::string& device) {
  return cat(full_recipe(job, e), "# kiln ", kVersion, " on ", device, "\n");
}

}  // namespace

job::Job load_job(const std::filesystem::path& file, const job::ParseOptions& options) {
  return job::parse_job_file(file, bakers::all_schemas(), options);
}

job::Job oneshot_job(const std::string& kind, const std::vector<std::pair<std::string, std::string>>& flags,
                     const std::filesystem::path& output) {
  const bakers::Baker* b = bakers::find_baker(kind);
  if (!b) throw Error(ExitCode::BadUsage, cat("unknown kind '", kind, "'"));
  return job::make_oneshot_job(b->schema, flags, output);
}

std::vector<std::string> check_job(const job::Job& job, const std::vector<std::string>& targets) {
  std::vector<std::string> names;
  for (std::size_t i : job::plan(job, targets).order) {
    const job::Entry& e = job.entries[i];
    names.push_back(e.name);
    // File inputs must exist: a bake would fail on them (exit 2) before writing anything.
    for (const auto& [key, files] : job.file_inputs(e)) {
      std::error_code ec;
      for (const auto& path : files)
        if (!std::filesystem::is_regular_file(path, ec))
          throw Error(ExitCode::IoError,
                      job_error(e.where(key), cat("bake.", e.name, ".", key, ": no such file ", path.string())).what());
    }
  }
  return names;
}

std::vector<gpu::DeviceInfo> list_devices(bool validation) {
  gpu::Instance instance(validation);
  return instance.devices();
}

Session::Session(SessionOptions options) : options_(std::move(options)) { io::set_exr_threads(options_.threads); }

Session::~Session() = default;

gpu::Context& Session::gpu() {
  if (!context_) {
    context_ = std::make_unique<gpu::Context>(options_.device);
    options_.log.verbose(cat("device: ", context_->info().name, " (", context_->info().type, ", ",
                             context_->info().driver, "); memory budget ",
                             human_bytes(double(context_->memory_budget()))));
  }
  return *context_;
}

void Session::check_validation() {
  if (!context_ || !options_.device.validation) return;
  auto messages = context_->validation_messages();
  if (!messages.empty())
    throw Error(ExitCode::DeviceFailure, cat("the Vulkan validation layer reported ", messages.size(),
                                             " message(s); the first: ", messages.front()));
}

std::vector<std::pair<std::string, std::string>> Session::run(
    const job::Job& job, const std::vector<std::size_t>& order, const std::set<std::string>& wanted,
    const std::function<void(const job::Entry&, const std::shared_ptr<bakers::TaskResult>&, double)>& sink,
    const std::function<void(const job::Entry&, bakers::BakeInputs&)>& prepare) {
  gpu::Context& ctx = gpu();
  // How many planned entries need each result; a result is dropped when none still do. An input
  // that its consumer fuses (evaluates itself) needs no result, and is not baked for it.
  std::map<std::string, int> consumers;
  std::map<std::string, std::string> fused_into;
  for (std::size_t i : order) {
    const job::Entry& consumer = job.entries[i];
    const bakers::Baker* baker = bakers::find_baker(consumer.kind);
    for (const auto& in : consumer.inputs) {
      if (baker->fuses && baker->fuses(*job.find(in)))
        fused_into[in] = consumer.name;
      else
        ++consumers[in];
    }
  }
  auto needed = [&](const job::Entry& e) { return wanted.count(e.name) || consumers[e.name] > 0; };
  std::vector<std::pair<std::string, std::string>> skipped;
  for (std::size_t i : order) {
    const job::Entry& entry = job.entries[i];
    if (!needed(entry)) continue;
    ctx.require_budget(bakers::find_baker(entry.kind)->device_bytes(entry, job),
                       job.file.empty() ? cat("kiln ", entry.kind) : cat("bake.", entry.name));
  }
  std::map<std::string, std::shared_ptr<bakers::TaskResult>> results;
  int step = 0;
  for (std::size_t i : order) {
    const job::Entry& entry = job.entries[i];
    if (!needed(entry)) {
      skipped.emplace_back(entry.name, cat("fused into bake.", fused_into[entry.name], ", which evaluates it itself"));
      continue;
    }
    const auto start = std::chrono::steady_clock::now();
    options_.log.status(cat("[", ++step, "/", order.size(), "] baking ", entry.name));
    const bakers::Baker* baker = bakers::find_baker(entry.kind);
    bakers::BakeInputs inputs;
    inputs.job = &job;
    for (const auto& in : entry.inputs) {
      if (baker->fuses && baker->fuses(*job.find(in)))
        inputs.fused[in] = job.find(in);
      else
        inputs.entries[in] = results.at(in).get();
    }
    if (prepare) prepare(entry, inputs);
    auto result = std::make_shared<bakers::TaskResult>(baker->bake(ctx, entry, inputs, options_.log));
    sink(entry, result, ms_since(start));
    for (const auto& [name, r] : inputs.entries)
      if (--consumers[name] == 0) results.erase(name);
    if (consumers[entry.name] > 0) results.emplace(entry.name, std::move(result));
  }
  options_.log.end_status();
  return skipped;
}

io::Image Session::compute(const job::Job& job, const std::string& name) {
  io::Image image;
  run(job, job::plan(job, {name}).order, {name},
      [&](const job::Entry& e, const std::shared_ptr<bakers::TaskResult>& r, double) {
        if (e.name == name) image = std::move(r->image);
      });
  check_validation();
  return image;
}

std::pair<int, int> shard_from_environment(int count) {
  auto env = [](const char* name) -> std::optional<long long> {
    const char* v = std::getenv(name);
    if (!v || !*v) return std::nullopt;
    char* end = nullptr;
    const long long n = std::strtoll(v, &end, 10);
    if (*end) throw Error(ExitCode::BadUsage, cat("--shard auto: ", name, " = '", v, "' is not an integer"));
    return n;
  };
  auto checked = [](long long index, long long n, const char* from) {
    if (n < 1 || index < 0 || index >= n)
      throw Error(ExitCode::BadUsage, cat("--shard auto: ", from, " gives shard ", index, " of ", n));
    return std::pair<int, int>{int(index), int(n)};
  };
  if (auto i = env("JOB_COMPLETION_INDEX")) {
    if (count < 1)
      throw Error(ExitCode::BadUsage,
                  "--shard auto: a Kubernetes Indexed Job (JOB_COMPLETION_INDEX) needs the count "
                  "as --shard-count N (the Job's completions)");
    return checked(*i, count, "JOB_COMPLETION_INDEX");
  }
  if (auto i = env("SLURM_ARRAY_TASK_ID")) {
    auto n = env("SLURM_ARRAY_TASK_COUNT");
    auto first = env("SLURM_ARRAY_TASK_MIN");
    if (!n)
      throw Error(ExitCode::BadUsage, "--shard auto: SLURM_ARRAY_TASK_ID is set but SLURM_ARRAY_TASK_COUNT is not");
    return checked(*i - first.value_or(0), *n, "SLURM_ARRAY_TASK_ID");
  }
  if (auto i = env("CI_NODE_INDEX")) {
    auto n = env("CI_NODE_TOTAL");
    if (!n) throw Error(ExitCode::BadUsage, "--shard auto: CI_NODE_INDEX is set but CI_NODE_TOTAL is not");
    return checked(*i - 1, *n, "CI_NODE_INDEX (counting from 1)");
  }
  throw Error(ExitCode::BadUsage,
              "--shard auto: none of JOB_COMPLETION_INDEX (Kubernetes), SLURM_ARRAY_TASK_ID "
              "(Slurm), CI_NODE_INDEX (GitLab) is set; use --shard I/N");
}

std::vector<PlannedTask> Session::plan(const job::Job& job, const std::vector<std::string>& targets,
                                       const BakeOptions& options) {
  const job::Plan p = job::plan(job, targets);
  const std::string device = gpu().info().name;
  std::set<std::string> planned;
  for (std::size_t i : p.order) planned.insert(job.entries[i].name);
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
      t.outputs = output_files(job, e);
    }
    index[e.name] = tasks.size();
    t.action = "not needed";
    if (!planned.count(e.name)) {
      for (const auto& why : p.skipped)
        if (why.rfind(e.name + ":", 0) == 0) t.reason = why.substr(e.name.size() + 2);
    } else if (!recipes.count(e.name)) {
      if (wanted.count(e.name)) {  // a target without an output: baked for the caller, nothing written
        t.action = "bake";
        t.reason = "a target";
      }
    } else {
      t.recipe = recipes.at(e.name).get();
      const std::string& recipe = t.recipe;
      t.hash = hash_hex(recipe);
      if (!wanted.count(e.name)) {
        // decided below, once its consumers are known
      } else if (t.shard != options.shard) {
        t.action = "other shard";
        t.reason = cat("shard ", t.shard, " of ", options.shards, " writes it");
      } else if (options.force) {
        t.action = "bake";
        t.reason = "forced";
      } else {
        t.action = "up to date";
        std::error_code ec;
        for (const auto& file : t.outputs) {
          if (!std::filesystem::is_regular_file(file, ec)) {
            t.action = "bake";
            t.reason = cat("missing ", file);
            break;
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
          if (!exr && old_recipe.empty()) continue;  // an export in a format without free text: its EXR decides
          if (old_hash != t.hash) {
            t.action = "bake";
            t.reason =
                old_recipe.empty() ? cat(file, " carries no kiln recipe") : change_reason(old_recipe, recipe, e.name);
            break;
          }
        }
      }
    }
    tasks.push_back(t);
  }
  // What the tasks to bake need, consumers first (the plan's order puts inputs before them).
  for (std::size_t k = p.order.size(); k-- > 0;) {
    const PlannedTask& t = tasks[index[job.entries[p.order[k]].name]];
    if (t.action != "bake") continue;
    for (const auto& in : t.inputs) {
      PlannedTask& dep = tasks[index[in]];
      if (dep.action == "bake") continue;
      dep.reason = cat(dep.action == "up to date" ? "up to date on disk; " : "", "baked in memory for bake.", t.name);
      dep.action = "bake";
      dep.for_others = true;
    }
  }
  return tasks;
}

BakeReport Session::bake(const job::Job& job, const std::vector<std::string>& targets, const BakeOptions& options) {
  const auto start = std::chrono::steady_clock::now();
  const std::vector<PlannedTask> tasks = plan(job, targets, options);
  BakeReport report;
  report.device = gpu().info().name;
  report.dry_run = options.dry_run;
  std::map<std::string, TaskReport> by_name;
  std::set<std::string> write;   // entries whose outputs this bake writes
  std::set<std::string> wanted;  // and the targets without outputs, baked for the report
  for (const auto& t : tasks) {
    TaskReport r;
    r.name = t.name;
    r.kind = t.kind;
    r.reason = t.action == "up to date" ? "up to date" : t.reason;
    r.status = t.action == "bake" ? (options.dry_run ? "would bake" : "baked") : "skipped";
    if (t.action == "bake" && !t.for_others && !t.outputs.empty()) write.insert(t.name);
    if (t.action == "bake" && !t.for_others) wanted.insert(t.name);
    by_name[t.name] = r;
  }
  std::vector<std::size_t> order;  // what is baked, inputs first
  for (std::size_t i : job::plan(job, targets).order)
    if (by_name[job.entries[i].name].status == "baked") order.push_back(i);
  std::map<std::string, std::string> recipes;  // hashed once, by the plan
  for (const auto& t : tasks)
    if (write.count(t.name)) recipes[t.name] = t.recipe;
  // Writes (a band of rows of) a result as an EXR with the entry's recipe in its header.
  std::map<std::string, std::vector<OutputReport>> frames_written;
  std::mutex reports;  // by_name, shared with the encoder's thread
  EncodeQueue encoder(options.overlap ? 2 : 0);
  // Every file a bake writes carries the recipe that made it, so the next plan knows if it is current.
  auto recipe_attributes = [&](const job::Entry& entry) -> std::vector<std::pair<std::string, std::string>> {
    const std::string& recipe = recipes.at(entry.name);
    return {{"kiln:version", kVersion},
            {"kiln:recipe", recipe},
            {"kiln:recipeHash", hash_hex(recipe)},
            {"kiln:device", report.device}};
  };
  auto write_output = [&](const job::Entry& entry, const std::filesystem::path& file, const bakers::TaskResult& result,
                          int first_row, int rows) {
    io::ExrOptions exr;
    exr.pixel_type = entry.text("format") == "half" ? io::PixelType::Half : io::PixelType::Float;
    exr.compression = entry.text("compression");
    if (exr.compression == "auto") exr.compression = exr.pixel_type == io::PixelType::Half ? "piz" : "none";
    exr.attributes = recipe_attributes(entry);
    exr.attributes.insert(exr.attributes.end(), result.header.begin(), result.header.end());
    exr.envmap = result.envmap;
    exr.first_row = first_row;
    exr.rows = rows;
    io::ExrWriteReport w = io::write_exr(file, result.image, exr);
    if (w.half_overflows)
      options_.log.warn(cat(file.string(), ": ", w.half_overflows,
                            " values exceed half's largest finite value 65504 and were stored as infinity; use "
                            "format = \"float\""));
    return OutputReport{file.string(), w.bytes, w.seconds * 1e3};
  };
  // Frames of a sequence are written as the bake makes them.
  auto prepare = [&](const job::Entry& entry, bakers::BakeInputs& inputs) {
    const auto path = job.output_path(entry);
    if (!write.count(entry.name) || path.empty() || path.string().find("{frame}") == std::string::npos) return;
    inputs.write_frame = [&, path, &entry = entry](const std::string& value, const io::Image& image,
                                                   const std::vector<std::pair<std::string, std::string>>& header,
                                                   const io::Image* exported) {
      bakers::TaskResult frame;
      frame.image = image;
      frame.header = header;
      std::string file = path.string();
      file.replace(file.find("{frame}"), 7, value);
      frames_written[entry.name].push_back(write_output(entry, file, frame, 0, -1));
      if (const auto preview = job.output_path(entry, "export"); exported && !preview.empty()) {
        std::string name = preview.string();
        if (auto at = name.find("{frame}"); at != std::string::npos) name.replace(at, 7, value);
        const auto start = std::chrono::steady_clock::now();
        const std::uint64_t bytes =
            io::write_integer_image(name, *exported, int(entry.integer("export_bits")), recipe_attributes(entry));
        frames_written[entry.name].push_back({name, bytes, ms_since(start)});
      }
    };
  };
  std::vector<std::pair<std::string, std::string>> fused;
  if (!options.dry_run)
    fused = run(
        job, order, wanted,
        [&](const job::Entry& entry, const std::shared_ptr<bakers::TaskResult>& done, double compute_ms) {
          TaskReport t = by_name[entry.name];
          t.status = "baked";
          t.gpu_ms = done->gpu_ms;
          t.compute_ms = compute_ms;
          t.outputs = std::move(frames_written[entry.name]);  // written during the bake: not compute time
          for (const auto& o : t.outputs) t.compute_ms -= o.encode_ms;
          report.gpu_ms += t.gpu_ms;
          {
            std::lock_guard<std::mutex> lock(reports);
            by_name[t.name] = t;
          }
          if (!write.count(entry.name)) return;
          // Encoding runs on the queue's thread while the next task computes; the result stays alive
          // (shared) until its files are written.
          const auto queued = std::chrono::steady_clock::now();
          report.encode_wait_ms += encoder.push([&, done, queued, entry_ptr = &entry] {
            const job::Entry& e = *entry_ptr;
            const bakers::TaskResult& result = *done;
            std::vector<OutputReport> outputs;
            const double waited = ms_since(queued);
            if (auto path = job.output_path(e); !path.empty()) {
              // One file, or one per part where the path holds the result's placeholder ({face}, {frame}).
              const std::string pattern = path.string();
              if (result.parts.empty()) outputs.push_back(write_output(e, path, result, 0, -1));
              for (const auto& part : result.parts) {
                std::string file = pattern;
                file.replace(pattern.find(result.placeholder), result.placeholder.size(), part.value);
                outputs.push_back(write_output(e, file, result, part.first_row, part.rows));
              }
            }
            if (auto path = job.output_path(e, "export"); !path.empty() && result.export_image) {
              if (auto at = path.string().find(result.placeholder);
                  !result.placeholder.empty() && at != std::string::npos)
                path = std::string(path.string()).replace(at, result.placeholder.size(), result.parts.back().value);
              const auto start = std::chrono::steady_clock::now();
              std::uint64_t bytes = io::write_integer_image(path, *result.export_image, int(e.integer("export_bits")),
                                                            recipe_attributes(e));
              outputs.push_back({path.string(), bytes, ms_since(start)});
            }
            std::lock_guard<std::mutex> lock(reports);
            TaskReport& r = by_name[e.name];
            r.wait_ms = waited;
            for (auto& o : outputs) {
              r.encode_ms += o.encode_ms;
              r.outputs.push_back(std::move(o));
            }
            r.wall_ms = r.compute_ms + r.encode_ms;
            options_.log.verbose(cat(e.name, ": ", json_number(r.wall_ms), " ms (device ", json_number(r.gpu_ms),
                                     " ms, encode ", json_number(r.encode_ms), " ms, waited ", json_number(r.wait_ms),
                                     " ms for the encoder)"));
          });
        },
        prepare);
  report.encode_wait_ms += encoder.close();  // every output written; rethrows a failed write
  for (const auto& [name, reason] : fused) {
    TaskReport& t = by_name[name];
    t.status = "skipped";
    t.reason = reason;
  }
  for (const auto& e : job.entries) report.tasks.push_back(by_name.at(e.name));
  if (!options.depfile.empty() && !options.dry_run) {
    // Make's form: this shard's outputs, then the job file and every file input of what they need.
    std::string outs, deps = make_escaped(std::filesystem::absolute(job.file).lexically_normal().string());
    std::set<std::string> seen;
    for (const auto& t : tasks) {
      if (t.shard == options.shard && !t.for_others && (t.action == "bake" || t.action == "up to date"))
        for (const auto& o : t.outputs) outs += (outs.empty() ? "" : " ") + make_escaped(o);
      if (t.action == "bake" || t.action == "up to date")
        for (const auto& f : t.files)
          if (seen.insert(f).second) deps += " " + make_escaped(f);
    }
    const auto tmp = io::temporary_path(options.depfile);
    {
      std::ofstream f(tmp);
      f << outs << ": " << deps << "\n";
      if (!f) throw Error(ExitCode::IoError, cat("--depfile ", options.depfile.string(), ": cannot write"));
    }
    std::error_code ec;
    std::filesystem::rename(tmp, options.depfile, ec);
    if (ec) throw Error(ExitCode::IoError, cat("--depfile ", options.depfile.string(), ": ", ec.message()));
  }
  if (options.thumbnails > 0 && !options.dry_run)
    report.previews = write_thumbnails(job, tasks, options.thumbnails, options.shards == 1, options_.log);
  report.wall_ms = ms_since(start);
  check_validation();
  return report;
}

std::string BakeReport::to_json() const {
  std::string s = cat("{\n  \"device\": \"", json_escape(device), "\",\n  \"dry_run\": ", dry_run ? "true" : "false",
                      ",\n  \"wall_ms\": ", json_number(wall_ms), ",\n  \"gpu_ms\": ", json_number(gpu_ms),
                      ",\n  \"encode_wait_ms\": ", json_number(encode_wait_ms), ",\n  \"tasks\": [");
  for (std::size_t i = 0; i < tasks.size(); ++i) {
    const auto& t = tasks[i];
    s += cat(i ? "," : "", "\n    {\"name\": \"", json_escape(t.name), "\", \"kind\": \"", t.kind, "\", \"status\": \"",
             t.status, "\"");
    if (!t.reason.empty()) s += cat(", \"reason\": \"", json_escape(t.reason), "\"");
    if (t.status == "baked") {
      s += cat(", \"wall_ms\": ", json_number(t.wall_ms), ", \"gpu_ms\": ", json_number(t.gpu_ms),
               ", \"compute_ms\": ", json_number(t.compute_ms), ", \"encode_ms\": ", json_number(t.encode_ms),
               ", \"wait_ms\": ", json_number(t.wait_ms));
    }
    s += ", \"outputs\": [";
    for (std::size_t o = 0; o < t.outputs.size(); ++o)
      s += cat(o ? ", " : "", "{\"path\": \"", json_escape(t.outputs[o].path), "\", \"bytes\": ", t.outputs[o].bytes,
               "}");
    s += "]}";
  }
  s += "\n  ],\n  \"previews\": [";
  for (std::size_t o = 0; o < previews.size(); ++o)
    s += cat(o ? ", " : "", "{\"path\": \"", json_escape(previews[o].path), "\", \"bytes\": ", previews[o].bytes, "}");
  return s + "]\n}\n";
}

}  // namespace kiln
