#pragma once
// Outputs are written under a temporary name in their destination folder and renamed into
// place, so no reader ever sees a partial file, and an interrupted kiln leaves nothing behind.
#include <atomic>
#include <filesystem>
#include <string>
#include <string_view>

namespace kiln {

// A file being written: ".NAME.kiln-tmp-SPACE-PID-N.EXT" beside `destination`, where SPACE names
// this machine and PID namespace (unique within and across processes and machines, keeping the
// extension by which image libraries pick the format). commit() renames
// it into place; otherwise the destructor removes it, and so does SIGINT or SIGTERM once
// remove_temporaries_on_signals() has run.
class TemporaryFile {
 public:
  explicit TemporaryFile(const std::filesystem::path& destination);
  ~TemporaryFile();
  TemporaryFile(const TemporaryFile&) = delete;
  TemporaryFile& operator=(const TemporaryFile&) = delete;

  const std::filesystem::path& path() const { return path_; }
  // A library's message about the temporary, naming the destination instead (users never named
  // the temporary).
  std::string named_as_destination(std::string message) const;
  // Renames the temporary into place (exit 2 naming the destination if that fails).
  void commit();

 private:
  std::filesystem::path destination_, path_;
  int slot_ = -1;  // in the registry the signal handler reads
  bool committed_ = false;
};

// On SIGINT, SIGTERM or SIGHUP (each unless ignored when kiln started): removes this process's
// temporaries, then ends it as the signal would.
void remove_temporaries_on_signals();
// ... and writes a JSON report of the interruption to stdout (`--json`: a report on every exit).
void report_signals_as_json();

// From now on the first SIGINT, SIGTERM or SIGHUP only sets the flag returned (give it to the
// device as ContextOptions::stop): the bake stops at its next band, writes what finished and
// reports it, and the caller then calls end_as_interrupted(). A second signal, or a wind-down
// longer than a few seconds, ends the process as remove_temporaries_on_signals() does.
const std::atomic<bool>* stop_cooperatively_on_signals();
// The signal that asked for the stop (0: none).
int interrupting_signal();
// "SIGINT", "SIGTERM", "SIGHUP"
const char* signal_name(int sig);
// After a stop a signal asked for: says so, and ends the process by that signal (128 + its number
// to the shell). Returns at once where no signal asked.
void end_as_interrupted();

// Removes the temporaries that kiln processes no longer running left in `folder` (a SIGKILL, a
// power loss): nothing will ever rename them. Another machine's or container's temporaries (a
// shared folder) are removed only when untouched for an hour. Returns how many.
int sweep_temporaries(const std::filesystem::path& folder);

// Before an output is written: creates its folder (exit 2 naming it if that fails) and sweeps
// the temporaries dead kilns left there and beside it.
void prepare_output_folder(const std::filesystem::path& destination);

// Refuses (exit 2), before anything is written, a destination that cannot become a file: a folder
// of that name, or a file where one of its folders should be. Writes nothing.
void require_writable_path(const std::filesystem::path& destination);

// Writes `text` to `path` through a temporary; `what` names the file in the error (exit 2).
void write_text_file(const std::filesystem::path& path, std::string_view text, std::string_view what);

}  // namespace kiln
