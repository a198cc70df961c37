#pragma once
// What a bake would do with each entry of a job, worked out without a device: which entries are
// baked and why (missing, a key changed, an input changed), which are up to date, which belong to
// another shard. `kiln bake -n`, `kiln plan` and the bake itself all read this one plan.
#include <set>
#include <string>
#include <vector>

#include "kiln/core/enum_table.h"
#include "kiln/job/job.h"

namespace kiln::plan {

enum class Action {
  Bake,        // baked and written (or, with for_others, baked in memory for the entries that use it)
  UpToDate,    // its outputs carry the recipe a bake would write
  OtherShard,  // another shard writes it
  Fused,       // not baked: the entry that uses it evaluates it in its own pass (a bump map of noise)
  NotNeeded,   // not needed by the targets, or an intermediate nothing uses
};
// "bake", "up to date", "other shard", "fused", "not needed": the words of -n, plan, check, --json
const EnumTable<Action>& actions();
// The reason of a target that has no output or export: it is baked, and nothing is written.
inline constexpr const char* kTargetWithoutOutputs = "a target without output or export: nothing is written";

struct PlanOptions {
  bool force = false;            // bake outputs that are up to date
  int shard = 0, shards = 1;     // bake and write only the tasks of this shard (and bake what they need)
  bool refresh_records = false;  // a bake: an intact output with a new stat is recorded again (output_log.h)
};

// One entry of a job as a bake would treat it.
struct PlannedTask {
  std::string name, kind;
  Action action = Action::NotNeeded;
  std::string reason;                // never empty: "missing F", "key size changed", "input a.png changed", ...
  std::vector<std::string> inputs;   // entries it uses
  std::vector<std::string> files;    // files it reads
  std::vector<std::string> outputs;  // files it writes (EXRs, then exports)
  std::string recipe, hash;          // the kiln:recipe its outputs carry, and its kiln:recipeHash
  int shard = -1;                    // its shard, for entries with outputs
  bool for_others = false;           // baked only in memory, for the entries that use it: not written
  bool from_cache = false;           // its files came from the shared cache (settle_tasks): not baked
  std::vector<std::string> stale;    // files an earlier bake of it made that it makes no more: a bake removes them
};

// Every entry of `job`, in file order. Hashes every file input (on every core), reads the headers
// of existing outputs, and writes nothing. `device` names the device whose outputs are current.
// `errors`: where set, an entry whose input file is missing has its error kept there, and it
// (with the entries that use it) is left unplanned ("not needed"), the rest planned; else it throws.
std::vector<PlannedTask> plan_tasks(const job::Job& job, const std::vector<std::string>& targets,
                                    const PlanOptions& options, const std::string& device, ErrorList* errors = nullptr);

// plan_tasks in its two steps, for a bake with a shared cache, which looks up between them what
// the first step would bake: each entry on its own (recipes hashed, outputs checked; the
// expensive step), then what the entries to bake need of the others (baked in memory for them,
// fused) and the stale files, with the entries `from_cache` names taken from the cache (their
// files in place: current, as up-to-date ones).
std::vector<PlannedTask> assess_tasks(const job::Job& job, const std::vector<std::string>& targets,
                                      const PlanOptions& options, const std::string& device,
                                      ErrorList* errors = nullptr);
std::vector<PlannedTask> settle_tasks(const job::Job& job, const std::vector<std::string>& targets,
                                      std::vector<PlannedTask> assessed, const std::set<std::string>& from_cache);

}  // namespace kiln::plan
