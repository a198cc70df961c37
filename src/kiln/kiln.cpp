// The library's free functions: loading jobs, checking them, listing devices. Session is in
// session/session.cpp.
#include "kiln/kiln.h"

#include "kiln/bakers/baker.h"
#include "kiln/core/text.h"
#include "kiln/job/graph.h"

namespace kiln {

job::Job load_job(const std::filesystem::path& file, const job::ParseOptions& options) {
  return job::parse_job_file(file, bakers::all_schemas(), options);
}

job::Job oneshot_job(const std::string& kind, const std::vector<std::pair<std::string, std::string>>& flags,
                     const std::filesystem::path& output) {
  const bakers::Baker* b = bakers::find_baker(kind);
  if (!b) throw Error(ExitCode::BadUsage, concat("unknown kind '", kind, "'"));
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
          throw Error(
              ExitCode::IoError,
              job_error(e.where(key), concat("bake.", e.name, ".", key, ": no such file ", path.string())).what());
    }
  }
  return names;
}

std::vector<gpu::DeviceInfo> list_devices(bool validation) {
  gpu::Instance instance(validation);
  return instance.devices();
}

}  // namespace kiln
