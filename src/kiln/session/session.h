#pragma once
// A session: the device, opened on first use, and the bakes, plans and checks run on it. What a
// bake does step by step is session/bake_run.h's.
#include <atomic>
#include <chrono>
#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "kiln/core/error.h"
#include "kiln/core/log.h"
#include "kiln/gpu/context.h"
#include "kiln/io/image.h"
#include "kiln/job/job.h"
#include "kiln/plan/planner.h"
#include "kiln/session/report.h"

namespace kiln {

namespace bakers {
struct BakePlan;
struct TaskResult;
class OutputSink;
}  // namespace bakers

using plan::PlannedTask;

struct SessionOptions {
  gpu::ContextOptions device;
  Log log;
  int threads = 0;  // OpenEXR encoding threads; 0 = all cores
};

struct BakeOptions {
  bool force = false;             // rebake outputs that are up to date
  bool dry_run = false;           // plan only: each entry's status and reason, nothing baked or written
  int shard = 0, shards = 1;      // bake and write only the tasks of this shard (and bake what they need)
  std::filesystem::path depfile;  // write a Make-format depfile: outputs, then the job file and inputs
  std::string depfile_target;     // the depfile's target instead of the outputs (a stamp file, for Make)
  bool overlap = true;            // encode outputs on a thread of their own while the next task computes
  int thumbnails = 0;  // > 0: a PNG thumbnail of at most this many texels a side beside each EXR, and a contact sheet
  // A shared cache folder (cache/store.h): an entry whose outputs are there (baked anywhere, under
  // any name) is taken from it, not baked; what is baked is stored.
  std::filesystem::path cache;
  std::uint64_t cache_max_bytes = 0;  // the cache's bound: least recently used entries go (0: none)
  // A remote level (http[s]://HOST:PORT/PREFIX, Bazel's HTTP cache protocol): asked where `cache`
  // misses, and given what is baked. Needs `cache`, its first level.
  std::string cache_remote;
  std::chrono::milliseconds cache_timeout{10000};  // the longest wait for the server (connect, each piece)
  std::string cache_ca;                            // certificates to trust for https:// ("": the system's)
};

// A bake that stopped at an error: the error itself (its exit code and message), and the report
// of what it did until then: the entries that finished are complete and up to date, the one that
// failed (report.failed) wrote nothing, the rest were not reached.
class BakeFailed : public Error {
 public:
  BakeFailed(const Error& error, BakeReport report) : Error(error), report_(std::move(report)) {}
  const BakeReport& report() const { return report_; }

 private:
  BakeReport report_;
};

// A session owns the device; it is opened on first use and closed with the session.
class Session {
 public:
  explicit Session(SessionOptions options);
  ~Session();

  gpu::Context& gpu();  // opens the device on first use
  // The device a bake uses, found without opening it (its name is in every recipe).
  const gpu::DeviceInfo& device();
  const Log& log() const { return options_.log; }

  // Throws BakeFailed (an Error) when an entry fails, with the report of what was done.
  BakeReport bake(const job::Job& job, const std::vector<std::string>& targets, const BakeOptions& options = {});

  // What bake() would do for each entry, in file order; hashes every file input, reads the
  // headers of existing outputs, and writes nothing.
  std::vector<PlannedTask> plan(const job::Job& job, const std::vector<std::string>& targets,
                                const BakeOptions& options = {});

  // Validates a job as far as it can be without baking, and without opening a device: schema,
  // paths, graph, every input's header, every plan against the device's limits and the memory
  // budget. Returns what a bake would do (throws what a bake would refuse, before baking).
  std::vector<PlannedTask> check(const job::Job& job, const std::vector<std::string>& targets,
                                 const BakeOptions& options = {});

  // Bakes what entry `name` needs and returns its result in memory, writing no file.
  io::Image compute(const job::Job& job, const std::string& name);

  // With validation on: throws (exit 4) if the validation layer reported anything.
  void check_validation();

 private:
  friend class BakeRun;  // a bake's steps: prepare, run
  // What run() hands over for each entry it bakes.
  using ResultHandler = std::function<void(const job::Entry&, const bakers::BakePlan&,
                                           const std::shared_ptr<bakers::TaskResult>&, double compute_ms)>;
  // Where an entry's streamed parts go (null: nowhere).
  using SinkFor = std::function<bakers::OutputSink*(const job::Entry&)>;

  struct Prepared;  // the entries of a bake, each with its plan
  // Plans the `tasks` to bake, inputs first (only those that are wanted, or needed by another entry
  // that does not fuse them), and checks each plan against the memory budget; opens no device.
  // When an entry's plan throws, `failed` names it. say_warnings: the entries' warnings (retired
  // keys), which a check before the bake leaves to the bake.
  // errors: where set, an entry's error is kept there and the rest are planned (but for the
  // entries that use it), so that a check says them all.
  Prepared prepare(const job::Job& job, const std::vector<std::string>& targets, const std::vector<PlannedTask>& tasks,
                   std::string& failed, bool say_warnings = true, ErrorList* errors = nullptr);
  // Runs the prepared entries in order (opening the device if there are any); `on_result` gets
  // each result (and may keep it). When an entry's run throws, `failed` names it.
  void run(const job::Job& job, Prepared& prepared, const ResultHandler& on_result, const SinkFor& sink_for,
           std::string& failed);

  SessionOptions options_;
  std::optional<gpu::DeviceInfo> device_;  // the device chosen, before (or without) opening it
  std::unique_ptr<gpu::Context> context_;
};

}  // namespace kiln
