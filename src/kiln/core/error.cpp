#include "kiln/core/error.h"

namespace kiln {

std::string SourcePos::str() const {
  if (line == 0) return file;
  return file + ":" + std::to_string(line) + ":" + std::to_string(column);
}

Error job_error(const SourcePos& pos, const std::string& what) {
  const std::string where = pos.str();
  Error e(ExitCode::BadUsage, where.empty() ? what : where + ": error: " + what);
  e.located_ = !where.empty();
  return e;
}

}  // namespace kiln
