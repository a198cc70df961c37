#pragma once
// The one error type of kiln: every failure carries the exit code that the CLI returns for it.
#include <stdexcept>
#include <string>
#include <vector>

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

// Each failing exit code's name (the Python module's exception class, kiln.NAME) and meaning
// (--help, the man page, the exceptions' help), in code order.
struct ExitCodeInfo {
  ExitCode code;
  const char* name;
  const char* meaning;
};
const std::vector<ExitCodeInfo>& exit_codes();

struct SourcePos;

class Error : public std::runtime_error {
 public:
  Error(ExitCode code, const std::string& message) : std::runtime_error(message), code_(code) {}
  ExitCode code() const { return code_; }
  // The message starts with its position, `file:line:col: error: ` (job_error): printed as it is,
  // as compilers print theirs, for editors and CI problem matchers.
  bool located() const { return located_; }
  // The same error with another exit code (a job-file error that is an I/O error, say).
  Error with_code(ExitCode code) const {
    Error e = *this;
    e.code_ = code;
    return e;
  }

 private:
  friend Error job_error(const SourcePos& pos, const std::string& what);
  ExitCode code_;
  bool located_ = false;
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
