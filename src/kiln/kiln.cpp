// The library's free functions: loading jobs, checking them, listing devices. Session is in
// session/session.cpp.
#include "kiln/kiln.h"

#include "kiln/bakers/baker.h"
#include "kiln/core/text.h"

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

std::vector<gpu::DeviceInfo> list_devices(bool validation) {
  gpu::Instance instance(validation);
  return instance.devices();
}

}  // namespace kiln
