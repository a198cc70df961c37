// The library's free functions: loading jobs, checking them, listing devices. Session is in
// session/session.cpp.
#include "kiln/kiln.h"

#include <algorithm>
#include <cctype>
#include <cstdlib>

#include "kiln/bakers/baker.h"
#include "kiln/core/text.h"

namespace kiln {

job::Job load_job(const std::filesystem::path& file, const job::ParseOptions& options) {
  return job::parse_job_file(file, bakers::all_schemas(), options);
}

job::Job oneshot_job(const std::string& kind, const std::vector<std::pair<std::string, std::string>>& flags,
                     const std::filesystem::path& output, job::Spelling style) {
  const bakers::Baker* b = bakers::find_baker(kind);
  if (!b) throw Error(ExitCode::BadUsage, concat("unknown kind '", kind, "'"));
  return job::make_oneshot_job(b->schema, flags, output, style);
}

gpu::ContextOptions device_options(const DeviceRequest& request) {
  gpu::ContextOptions o;
  auto env = [](const char* name) -> std::string {
    const char* v = std::getenv(name);
    return v ? v : "";
  };
  o.device = !request.device.empty() ? request.device : env("KILN_DEVICE");
  o.device_spelled = !request.device.empty() ? request.device_spelled : concat("KILN_DEVICE=", o.device);
  const std::string v = env("KILN_VALIDATION");
  o.validation = request.validation || (!v.empty() && v != "0" && v != "false");
  if (!request.memory_budget.empty())
    o.memory_budget = parse_bytes(request.memory_budget_spelled, request.memory_budget);
  else if (!env("KILN_MEMORY_BUDGET").empty())
    o.memory_budget = parse_bytes("KILN_MEMORY_BUDGET", env("KILN_MEMORY_BUDGET"));
  return o;
}

void apply_cache(const CacheRequest& request, BakeOptions& options) {
  if (request.disabled) return;
  const char* env = std::getenv("KILN_CACHE");
  const std::string folder = !request.folder.empty() ? request.folder : env ? env : "";
  const std::string spelled = !request.folder.empty() ? request.folder_spelled : concat("KILN_CACHE=", folder);
  if (const auto scheme = folder.find("://");
      scheme != std::string::npos && scheme > 0 &&
      std::all_of(folder.begin(), folder.begin() + scheme, [](char c) { return std::isalnum((unsigned char)c); }))
    throw Error(ExitCode::Unsupported,
                concat(spelled, ": this kiln has no remote cache yet; give a folder (a shared one, NFS included)"));
  std::error_code ec;
  if (!folder.empty() && std::filesystem::exists(folder, ec) && !std::filesystem::is_directory(folder, ec))
    throw Error(ExitCode::BadUsage, concat(spelled, ": not a folder"));
  options.cache = folder;
  if (!folder.empty()) options.cache_max_bytes = cache_max_bytes(request);
}

std::uint64_t cache_max_bytes(const CacheRequest& request) {
  if (!request.max_size.empty()) return parse_bytes(request.max_size_spelled, request.max_size);
  if (const char* env = std::getenv("KILN_CACHE_MAX_SIZE"); env && *env) return parse_bytes("KILN_CACHE_MAX_SIZE", env);
  return kDefaultCacheBytes;
}

std::vector<gpu::DeviceInfo> list_devices(bool validation) {
  gpu::Instance instance(validation);
  return instance.devices();
}

}  // namespace kiln
