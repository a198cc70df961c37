#pragma once
// One bake, as named steps over the state they share: plan (what each entry needs, and why), look
// up (what the shared cache holds lands, and the plan is settled with it, once), prepare (every
// entry's plan against the device and the budget: a job that cannot finish writes nothing), run
// (the entries in order, each result's files written on the encoder's thread), finish (stale
// files, the depfile, thumbnails, the cache's puts) and report. Session::bake is this, in order.
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "kiln/cache/store.h"
#include "kiln/session/encode_queue.h"
#include "kiln/session/entry_writer.h"
#include "kiln/session/prepared.h"
#include "kiln/session/session.h"

namespace kiln {

class BakeRun {
 public:
  BakeRun(Session& session, const job::Job& job, const std::vector<std::string>& targets, const BakeOptions& options);
  ~BakeRun();
  BakeRun(const BakeRun&) = delete;
  BakeRun& operator=(const BakeRun&) = delete;

  // Every step; throws BakeFailed (with the report of what was done) at the first failure.
  BakeReport bake();

 private:
  // What the shared cache did: the key of each entry looked up, and for a hit where it came from
  // and how long its files took to land.
  struct Lookups {
    std::map<std::string, std::string> hits, misses;  // entry -> cache key
    std::map<std::string, double> fetch_ms;
    std::set<std::string> remote;  // the hits the remote level had
  };

  void plan();
  void look_up();
  void open_reports();
  void prepare_and_run();
  void finish();
  [[noreturn]] void fail(const Error& e);

  // The cache's part of look_up(): whether every entry to write is held (then nothing is prepared),
  // and what lands.
  bool all_cached();
  void take_from_cache();
  // What run() gives for each entry it bakes: its report, and its files queued on the encoder.
  void on_result(const job::Entry& entry, const bakers::BakePlan& plan, const std::shared_ptr<bakers::TaskResult>& done,
                 double compute_ms);
  void store_baked(const std::string& name);  // into the cache, once its files are whole
  const PlannedTask& task(const std::string& name) const;

  Session& session_;
  const job::Job& job_;
  const std::vector<std::string>& targets_;
  const BakeOptions& options_;
  const std::chrono::steady_clock::time_point start_ = std::chrono::steady_clock::now();
  std::vector<PlannedTask> assessed_, tasks_;  // each entry on its own; then settled with the cache's hits
  BakeReport report_;
  // The cache's warnings are said as any are, and kept for the report (a CI parser sees a server
  // that is down); stores say theirs on the encoder's thread. Declared before the store, which
  // holds it.
  std::mutex lock_;  // report_, by_name_ and failed_write_, shared with the encoder's thread and the lookups
  Log cache_log_;
  std::optional<cache::Store> store_;
  Lookups cached_;
  std::map<std::string, TaskReport> by_name_;
  std::map<std::string, std::unique_ptr<EntryWriter>> writers_;  // the entries whose files this bake writes
  std::string failed_;                                           // the entry whose plan or bake threw
  std::string failed_write_;                                     // the entry whose files could not be written
  EncodeQueue encoder_;  // last: its thread runs jobs that use the members above
};

}  // namespace kiln
