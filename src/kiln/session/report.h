#pragma once
// What a bake did, task by task: the `--json` report and the CLI's "wrote" lines; and the JSON of
// `kiln plan` and `kiln devices`, which the Python module returns too.
#include <cstdint>
#include <string>
#include <vector>

#include "kiln/core/enum_table.h"
#include "kiln/gpu/context.h"
#include "kiln/plan/planner.h"

namespace kiln {

enum class TaskStatus {
  Baked,        // baked (and its outputs written, where it has any)
  WouldBake,    // a dry run's bake
  Skipped,      // not baked: `action` and `reason` say why (up to date, another shard, fused, not needed)
  Failed,       // its bake or its write failed: `error`; it wrote nothing (a sequence keeps its earlier frames)
  NotReached,   // to be baked, but the bake stopped at a failure first
  FromCache,    // its files came from the shared cache: not baked
  InMemory,     // baked in memory only: for the entries that use it, or a target without outputs
  Interrupted,  // stopped by a signal (Ctrl-C) or the Python caller while it baked; it wrote nothing
};
// "baked", "would bake", "skipped", "failed", "not reached", "from the cache", "baked in memory", "interrupted"
const EnumTable<TaskStatus>& task_statuses();

struct OutputReport {
  std::string path;
  std::uint64_t bytes = 0;
  double encode_ms = 0;
};

struct TaskReport {
  std::string name, kind;
  TaskStatus status = TaskStatus::Skipped;
  plan::Action action = plan::Action::NotNeeded;  // what the plan decided
  std::string reason;                             // why it was skipped, or why it is baked
  std::string error;                              // Failed: the message
  int exit_code = 0;                              // Failed: the exit code of that error
  std::vector<OutputReport> outputs;              // written, or (up to date) already there
  std::vector<std::string> removed;               // stale parts removed (a dry run: that it would remove)
  std::string cache;                              // with a cache: "hit" (its files came from it) or "miss"
  std::string cache_level;                        // a hit's: "folder", or "remote" (fetched from the server)
  double wall_ms = 0, gpu_ms = 0, compute_ms = 0, encode_ms = 0;
  double wait_ms = 0;  // from the end of its compute to the start of its encoding (queued behind others)
};

struct BakeReport {
  std::string device;
  double wall_ms = 0, gpu_ms = 0;
  double encode_wait_ms = 0;  // time the bakes waited for the encoder (a full queue, and at the end)
  bool dry_run = false;
  std::vector<TaskReport> tasks;            // every entry of the job, baked or skipped
  std::vector<OutputReport> previews;       // thumbnails and the contact sheet written (BakeOptions::thumbnails)
  std::string failed;                       // the entry whose bake or write failed, or ""
  bool interrupted = false;                 // a signal (or the Python caller) stopped it
  bool cached = false;                      // a cache was used: cache_warnings is reported, empty or not
  std::vector<std::string> cache_warnings;  // what the cache said (a server down, a file not stored)
  std::string to_json() const;
};

// `kiln plan --json`: each task's name, kind, action, reason, recipe hash, shard, inputs, files, outputs.
std::string plan_json(const std::vector<plan::PlannedTask>& tasks);

// The JSON of a run that stopped at an error before baking: the error (the first, where there
// are several), its exit code, no tasks, and every error with its position ("errors").
std::string error_json(const Error& error);

// `kiln check --json`: "ok", then the errors (each located, as error_json's), the warnings, and
// what a bake would do (the tasks of plan_json, where the check got that far).
std::string check_json(const std::string& job, const std::vector<plan::PlannedTask>& tasks, const Error* error,
                       const std::vector<std::string>& warnings);

// `kiln devices --json`: every device, the limits kiln relies on, why any is unusable, the default.
std::string devices_json(const std::vector<gpu::DeviceInfo>& devices);

}  // namespace kiln
