#pragma once
// The one entry point of the kiln library, called by the CLI and the tests alike.
#include <atomic>
#include <chrono>
#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "kiln/core/error.h"
#include "kiln/core/log.h"
#include "kiln/gpu/context.h"
#include "kiln/io/image.h"
#include "kiln/job/job.h"
#include "kiln/plan/output_log.h"
#include "kiln/plan/planner.h"
#include "kiln/plan/shard.h"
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

// Loads a job file with every kind's schema; `check` is this plus planning.
job::Job load_job(const std::filesystem::path& file, const job::ParseOptions& options);
// A one-shot command's job (kiln noise ...): flag name -> value text.
job::Job oneshot_job(const std::string& kind, const std::vector<std::pair<std::string, std::string>>& flags,
                     const std::filesystem::path& output, job::Spelling style = job::Spelling::Flags,
                     const job::HeldImages& held = {});

// The device options as given (a flag, a keyword argument; empty or false where not given), each
// over its environment variable: KILN_DEVICE, KILN_VALIDATION=1, KILN_MEMORY_BUDGET.
struct DeviceRequest {
  std::string device, device_spelled;  // spelled: how messages name it ("--device 1")
  bool validation = false;
  std::string memory_budget, memory_budget_spelled;  // "512MiB", "8GiB", bytes
};
gpu::ContextOptions device_options(const DeviceRequest& request);

// The shared cache as given (a flag, a keyword argument; empty where not given): a folder, a URL
// or both, and KILN_CACHE (a folder or a URL) where they give none of its kind; its bound, else
// KILN_CACHE_MAX_SIZE, else 10 GiB. A URL alone has the folder default_cache_folder() as its first level.
struct CacheRequest {
  std::vector<std::string> locations, locations_spelled;  // spelled: how messages name each ("--cache DIR")
  std::string max_size, max_size_spelled;
  bool disabled = false;  // --no-cache: none, whatever KILN_CACHE says (and refused beside a location)
  std::string disabled_spelled = "--no-cache";
  std::string folder_advice = "--cache DIR";  // how to give a folder beside a URL
  bool with_bound = true;                     // false: the bound is not read (kiln cache stats needs none)
  // The remote level's longest wait (seconds, or with a unit: 500ms, 2.5s), else
  // KILN_CACHE_TIMEOUT, else 10 s; its certificates for https:// (a PEM file), else SSL_CERT_FILE.
  std::string timeout, timeout_spelled = "--cache-timeout";
  std::string ca, ca_spelled = "--cache-ca";
};
inline constexpr std::uint64_t kDefaultCacheBytes = std::uint64_t(10) << 30;
void apply_cache(const CacheRequest& request, BakeOptions& options);
std::uint64_t cache_max_bytes(const CacheRequest& request);
// $XDG_CACHE_HOME/kiln, else ~/.cache/kiln; "" where neither variable is set.
std::filesystem::path default_cache_folder();

// `kiln verify`: outputs re-hashed against the records their folders' logs keep of them
// (plan/output_log.h), so that a truncated, edited or replaced output is named.
struct VerifiedOutput {
  std::string path;
  std::string entry;  // the entry that writes it (verify_outputs), else ""
  plan::OutputState state = plan::OutputState::Missing;
  std::string reason;  // empty when intact
};
// Every output of the targets (all entries with outputs when there are none), in file order.
std::vector<VerifiedOutput> verify_outputs(const job::Job& job, const std::vector<std::string>& targets);
// Files, and folders: every file a folder's log records (kiln's outputs there).
std::vector<VerifiedOutput> verify_files(const std::vector<std::filesystem::path>& paths);
// The JSON of a verification: each output's path, entry, status and reason, then the counts.
std::string verify_json(const std::vector<VerifiedOutput>& outputs);

// Every Vulkan device, with why any is unusable. Needs no device to be usable.
std::vector<gpu::DeviceInfo> list_devices(bool validation);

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
