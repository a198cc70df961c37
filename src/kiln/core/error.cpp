#include "kiln/core/error.h"

namespace kiln {

const std::vector<ExitCodeInfo>& exit_codes() {
  static const std::vector<ExitCodeInfo> table = {
      {ExitCode::BadUsage, "BadUsage", "bad command line or job file"},
      {ExitCode::IoError, "IoError", "I/O error: a file could not be read or written"},
      {ExitCode::InvalidInput, "InvalidInput", "invalid input data (NaN, wrong shape, a run that blew up)"},
      {ExitCode::DeviceFailure, "DeviceFailure", "runtime or device failure, or no usable Vulkan device"},
      {ExitCode::Unsupported, "Unsupported", "unsupported request (over budget or a device limit)"}};
  return table;
}

std::string SourcePos::str() const {
  if (line == 0) return file;
  return file + ":" + std::to_string(line) + ":" + std::to_string(column);
}

Error job_error(const SourcePos& pos, const std::string& what) {
  const std::string where = pos.str();
  Error e(ExitCode::BadUsage, where.empty() ? what : where + ": error: " + what);
  e.located_ = !where.empty();
  e.pos_ = pos;
  e.message_ = what;
  return e;
}

}  // namespace kiln
