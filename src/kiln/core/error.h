#pragma once
// The one error type of kiln: every failure carries the exit code that the CLI returns for it.
#include <algorithm>
#include <stdexcept>
#include <string>
#include <tuple>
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

// A position in a job file, for `file:line:col: error: ...` messages. line == 0 means "no position".
struct SourcePos {
  std::string file;
  int line = 0;
  int column = 0;
  std::string str() const;  // "file:line:col" (or "file" without a position)
};

class Error : public std::runtime_error {
 public:
  Error(ExitCode code, const std::string& message) : std::runtime_error(message), code_(code), message_(message) {}
  ExitCode code() const { return code_; }
  // The message starts with its position, `file:line:col: error: ` (job_error): printed as it is,
  // as compilers print theirs, for editors and CI problem matchers.
  bool located() const { return located_; }
  const SourcePos& pos() const { return pos_; }            // a located error's position
  const std::string& message() const { return message_; }  // without its position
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
  SourcePos pos_;
  std::string message_;
};

// A job error at a position: the message reads `file:line:col: error: what`.
Error job_error(const SourcePos& pos, const std::string& what);

// Every error found in one pass over a job (kiln check reports them all), in file order; as an
// Error it is the first of them (its code, its message).
class Errors : public Error {
 public:
  explicit Errors(std::vector<Error> all) : Error(all.at(0)), all_(std::move(all)) {}
  const std::vector<Error>& all() const { return all_; }

 private:
  std::vector<Error> all_;
};

// Gathers the errors of a pass that goes on past each one.
class ErrorList {
 public:
  // Runs `step`; an Error it throws is kept (an Errors, each of its own). Returns whether it ran through.
  template <typename Step>
  bool attempt(Step&& step) {
    try {
      step();
      return true;
    } catch (const Errors& e) {
      errors_.insert(errors_.end(), e.all().begin(), e.all().end());
    } catch (const Error& e) {
      errors_.push_back(e);
    }
    return false;
  }
  bool empty() const { return errors_.empty(); }
  const std::vector<Error>& all() const { return errors_; }
  // In the order of their positions in the job file (errors without one last), as a compiler lists them.
  void sort_by_position() {
    std::stable_sort(errors_.begin(), errors_.end(), [](const Error& a, const Error& b) {
      if (a.located() != b.located()) return a.located();
      return std::tie(a.pos().file, a.pos().line, a.pos().column) <
             std::tie(b.pos().file, b.pos().line, b.pos().column);
    });
  }
  // Throws what was kept: the one error as it is, several as Errors.
  void throw_if_any() const {
    if (errors_.size() == 1) throw errors_.front();
    if (!errors_.empty()) throw Errors(errors_);
  }

 private:
  std::vector<Error> errors_;
};

}  // namespace kiln
