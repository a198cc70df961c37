#pragma once
// The one error type of kiln: every failure carries the exit code that the CLI returns for it.
#include <stdexcept>
#include <string>

namespace kiln {

// Exit codes, fixed: scripts depend on them (docs/CONVENTIONS.md, Fixed names).
enum class ExitCode : int {
  Success = 0,
  BadUsage = 1,       // bad command line or job file
  IoError = 2,        // a file could not be read or written
  InvalidInput = 3,   // input data that cannot be baked (NaN, wrong shape, a run that blew up)
  DeviceFailure = 4,  // Vulkan or runtime failure, or no usable device
  Unsupported = 5,    // a valid request that kiln cannot do (over budget, over a device limit)
};

class Error : public std::runtime_error {
 public:
  Error(ExitCode code, const std::string& message) : std::runtime_error(message), code_(code) {}
  ExitCode code() const { return code_; }

 private:
  ExitCode code_;
};

// A position in a job file, for `file:line:col: error: ...` messages. line == 0 means "no position".
struct SourcePos {
  std::string file;
  int line = 0;
  int column = 0;
  std::string str() const;  // "file:line:col" (or "file" without a position)
};

// A job-file error at a position: the message reads `file:line:col: error: what`.
Error job_error(const SourcePos& pos, const std::string& what);

}  // namespace kiln
