#pragma once
// What a bake did, task by task: the `--json` report and the CLI's "wrote" lines.
#include <cstdint>
#include <string>
#include <vector>

#include "kiln/core/enum_table.h"
#include "kiln/plan/planner.h"

namespace kiln {

enum class TaskStatus {
  Baked,      // baked (and its outputs written, where it has any)
  WouldBake,  // a dry run's bake
  Skipped,    // not baked: `reason` says why (up to date, another shard, not needed, fused)
};
// "baked", "would bake", "skipped"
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

}  // namespace kiln
