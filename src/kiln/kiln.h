#pragma once
// The one entry point of the kiln library, called by the CLI, the Python module and the tests
// alike: jobs, devices, the cache's options, verification; Session (session/session.h) bakes.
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
#include "kiln/session/session.h"

namespace kiln {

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

}  // namespace kiln
