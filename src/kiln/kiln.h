#pragma once
// The one entry point of the kiln library, called by the CLI and the tests alike.
#include <filesystem>
#include <functional>
#include <memory>
#include <set>
#include <string>
#include <vector>

#include "kiln/core/error.h"
#include "kiln/core/log.h"
#include "kiln/gpu/context.h"
#include "kiln/io/image.h"
#include "kiln/job/job.h"

namespace kiln {

namespace bakers {
struct TaskResult;
struct BakeInputs;
}  // namespace bakers

struct SessionOptions {
  gpu::ContextOptions device;
  Log log;
  int threads = 0;  // OpenEXR encoding threads; 0 = all cores
};

struct OutputReport {
  std::string path;
  std::uint64_t bytes = 0;
  double encode_ms = 0;
};

struct TaskReport {
  std::string name, kind;
  std::string status;  // "baked" or "skipped"
  std::string reason;  // why it was skipped
  std::vector<OutputReport> outputs;
  double wall_ms = 0, gpu_ms = 0, compute_ms = 0, encode_ms = 0;
  double wait_ms = 0;  // from the end of its compute to the start of its encoding (queued behind others)
};

struct BakeReport {
  std::string device;
  double wall_ms = 0, gpu_ms = 0;
  double encode_wait_ms = 0;  // time the bakes waited for the encoder (a full queue, and at the end)
  bool dry_run = false;
  std::vector<TaskReport> tasks;       // every entry of the job, baked or skipped
  std::vector<OutputReport> previews;  // thumbnails and the contact sheet written (BakeOptions::thumbnails)
  std::string to_json() const;
};

struct BakeOptions {
  bool force = false;             // rebake outputs that are up to date
  bool dry_run = false;           // plan only: each entry's status and reason, nothing baked or written
  int shard = 0, shards = 1;      // bake and write only the tasks of this shard (and bake what they need)
  std::filesystem::path depfile;  // write a Make-format depfile: outputs, then the job file and inputs
  bool overlap = true;            // encode outputs on a thread of their own while the next task computes
  int thumbnails = 0;  // > 0: a PNG thumbnail of at most this many texels a side beside each EXR, and a contact sheet
};

// One entry of a job as a bake would treat it.
struct PlannedTask {
  std::string name, kind;
  std::string action;                // "bake", "up to date", "other shard", "not needed"
  std::string reason;                // "missing", "key size changed", "input a.png changed", ...
  std::vector<std::string> inputs;   // entries it uses
  std::vector<std::string> files;    // files it reads
  std::vector<std::string> outputs;  // files it writes (EXRs and exports)
  std::string recipe, hash;          // the kiln:recipe its outputs carry, and its kiln:recipeHash
  int shard = -1;                    // its shard, for entries with outputs
  bool for_others = false;           // baked only in memory, for the entries that use it: not written
};

// The shard index and count from the environment of a batch engine: Kubernetes Indexed Jobs
// (JOB_COMPLETION_INDEX; the count from `count`), Slurm arrays, GitLab parallel (CI_NODE_INDEX
// counts from 1). Throws (exit 1) when none is set.
std::pair<int, int> shard_from_environment(int count);

// Loads a job file with every kind's schema; `check` is this plus planning.
job::Job load_job(const std::filesystem::path& file, const job::ParseOptions& options);
// A one-shot command's job (kiln noise ...): flag name -> value text.
job::Job oneshot_job(const std::string& kind, const std::vector<std::pair<std::string, std::string>>& flags,
                     const std::filesystem::path& output);

// Validates a job without touching the device: schema, paths, graph. Returns the planned entries.
std::vector<std::string> check_job(const job::Job& job, const std::vector<std::string>& targets);

// Every Vulkan device, with why any is unusable. Needs no device to be usable.
std::vector<gpu::DeviceInfo> list_devices(bool validation);

// A session owns the device; it is opened on first use and closed with the session.
class Session {
 public:
  explicit Session(SessionOptions options);
  ~Session();

  gpu::Context& gpu();
  const Log& log() const { return options_.log; }

  BakeReport bake(const job::Job& job, const std::vector<std::string>& targets, const BakeOptions& options = {});

  // What bake() would do for each entry, in file order; hashes every file input, reads the
  // headers of existing outputs, and writes nothing.
  std::vector<PlannedTask> plan(const job::Job& job, const std::vector<std::string>& targets,
                                const BakeOptions& options = {});

  // Bakes what entry `name` needs and returns its result in memory, writing no file.
  io::Image compute(const job::Job& job, const std::string& name);

  // With validation on: throws (exit 4) if the validation layer reported anything.
  void check_validation();

 private:
  // Runs the planned entries in order; `sink` gets each result (and may keep it). Entries that
  // are neither `wanted` nor needed by another (their consumers fuse them) are not baked: the
  // returned list names them, each with the reason.
  std::vector<std::pair<std::string, std::string>> run(
      const job::Job& job, const std::vector<std::size_t>& order, const std::set<std::string>& wanted,
      const std::function<void(const job::Entry&, const std::shared_ptr<bakers::TaskResult>&, double compute_ms)>& sink,
      const std::function<void(const job::Entry&, bakers::BakeInputs&)>& prepare = {});

  SessionOptions options_;
  std::unique_ptr<gpu::Context> context_;
};

}  // namespace kiln
